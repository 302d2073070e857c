"""Online action recognition with learned motion models (seed 003 §3.3, §5.7).

"Starting from the first observed point of an action, the observer generates a
different trajectory in his mind by considering each action and object pair.
Then he compares the observed trajectory with the ones generated as the action
unfolds.  The action-object pair that gives the smallest error can be
recognized if the error is below a threshold."

For every (action, object) pair the model of the action is rolled out from the
first observed state towards the goal of the object (``model.goal_for(object)``
when the model has it, else the object position).  After each new sample k the
error of pair j is the mean distance between the observed path and the imagined
one over samples 0..k.  A decision is made at the first k (>= ``min_steps``)
where the best pair's error is below ``threshold`` and the runner-up's error is
at least ``(1 + margin)`` times larger; the confidence is ``1 - e_best / e_second``.
The modified DMP is closed-loop, so no phase or start time of the actor is
needed; the imagined path only depends on the observed first state.

Two refinements (options, measured in ``lfdkit bench recognition``):

* ``metric="path"`` -- the per-sample distance is to the *nearest point* of the imagined
  path instead of the imagined point at the same time, so a demonstrator who is faster or
  slower than the model is not penalised (no DTW needed);
* ``evidence=tau`` -- a sequential test instead of the ratio margin: the squared
  distances, divided by the scale ``L`` (median distance from the first observed point to
  the candidate goals, so the rule is unit-free), are summed over the observed samples, and
  the best pair is accepted once every other pair's sum exceeds its own by ``tau`` (Wald's
  sequential probability-ratio test for Gaussian path deviations).  Early samples, where all
  imagined paths still coincide, add almost no evidence, so easy motions are decided early
  and ambiguous ones wait.

The predictive rule (``predictive=H``, the default of ``lfdkit bench recognition``)
follows the seed more literally: "he compares the observed trajectory with the ones
generated *as the action unfolds*".  At every new sample s (every ``launch_every``-th)
the current state is estimated causally (:func:`causal_state_estimate`: position and
velocity of a local quadratic fit to the last ``window`` samples) and every pair is rolled
out "in the mind" from that state for H samples; each later observation i in
(s, s + H] is compared with the nearest point of that continuation.  The closed-loop DMP
needs no phase, so the continuation only depends on the observed state.  The squared
distances, averaged over the continuations that cover sample i, form a Gaussian
log-likelihood ``-d^2 / (2 sigma^2)`` per pair (``sigma`` from the training residuals,
:meth:`OnlineRecognizer.calibrate`), summed over the observed samples and divided by a
``temperature`` (successive errors are correlated and the observed demonstrator is not
the trained one).  The posterior over pairs (flat prior) is updated at every sample and
the best pair is accepted once its posterior reaches ``confidence``.  Re-launching from
the current state stops the error of one long imagined path from accumulating (the model
is only asked to predict the next H samples), and the goal enters every prediction through
``g - x``, which separates the same action towards different objects.

Two options of the predictive rule (added for the LASA part of the benchmark, where 30
shapes share one goal and differ by their start and early path):

* ``first_weight=w`` adds the evidence of the seed's original imagined path: the
  time-aligned squared distance of every observation to the rollout of each pair from the
  *first* observed state, ``w d_first^2 / (2 sigma_first^2)`` per sample (``sigma_first_``
  from :meth:`OnlineRecognizer.calibrate`).  It carries where a motion starts and how it
  unfolds from there, which the local continuations forget;
* ``log_margin=m`` decides once the best pair's (tempered) log-likelihood exceeds the
  runner-up's by ``m`` (Wald's test between the two best pairs) instead of a posterior
  ``confidence`` over all pairs, whose value depends on how many pairs there are;
* ``shrinkage=lam`` < 1 gives every action its own noise scales, calibrated on its own
  training residuals and shrunk towards the pooled value in log space,
  ``log sigma_a^2 = (1 - lam) log s_a^2 + lam log s_pooled^2`` (:func:`shrink_variances`);
  the per-sample negative log-likelihood then carries the Gaussian normaliser,
  ``d^2 / sigma_a^2 + D log sigma_a^2``, so that an action with a loose model does not win
  merely because its errors are divided by a larger scale.  ``lam = 1`` (default) is the
  single pooled scale;
* ``first_library={action: model}`` imagines the first-state path with other models than the
  continuations, e.g. open-loop DMPs, which reproduce a whole motion from its start more closely
  (on LASA the leave-one-out accuracy rose from 0.900 to 0.967).

A recognizer calibrated by :meth:`OnlineRecognizer.calibrate` warns when it observes at another
sampling period than the calibration data (the continuations then span another time).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive

__all__ = ["RecognitionResult", "OnlineRecognizer", "path_distances", "causal_state_estimate", "continuation_distances",
           "first_state_distances", "shrink_variances"]


@dataclass(frozen=True, eq=False)
class RecognitionResult:
    """Outcome of recognising one observed motion.

    Attributes
    ----------
    action, object : the recognised pair (the best one at the end when no decision was made).
    decided : whether the margin and threshold rule fired before the observation ended.
    step : sample index of the decision (the last sample when not decided).
    fraction_observed : ``(step + 1) / n_samples``.
    confidence : ``1 - e_best / e_second`` at the decision.
    pairs : list of (action, object) in the order of the columns of ``errors``.
    errors : (n_samples, n_pairs) running mean path error of every pair.
    posterior : (n_samples, n_pairs) posterior probability of every pair after each sample
        (predictive rule only, else None).
    """

    action: str
    object: str
    decided: bool
    step: int
    fraction_observed: float
    confidence: float
    pairs: list
    errors: np.ndarray
    posterior: np.ndarray | None = None


class OnlineRecognizer:
    """Recognise (action, object) pairs sample by sample from a library of learned actions.

    Parameters
    ----------
    library : mapping action name -> fitted model
        Models with ``rollout(x0, goal, xdot0=..., dt=..., n_steps=...)`` returning
        an object with ``x`` (n, T, D) (:class:`~lfdkit.dmp.ClosedLoopDMP`, :class:`~lfdkit.dmp.DMP`).
    objects : mapping object name -> position (D,)
        Candidate objects (goals).
    threshold : float, default inf
        Largest accepted mean path error (data units).
    margin : float, default 0.5
        The runner-up's error must exceed the best's by this fraction.
    min_steps : int, default 3
        Samples to observe before any decision.
    metric : {"time", "path"}, default "time"
        Per-sample distance to the imagined point at the same time, or to the nearest
        imagined point.
    evidence : float, optional
        Use the accumulated-evidence rule with this threshold (unit-free) instead of the
        ratio ``margin``.
    relative : bool, default False
        Express ``threshold`` in units of the scale ``L`` (see the module docstring).
    horizon : float, default 1.5
        The imagined paths are ``horizon`` times as long as the observation (at least).
    predictive : int, optional
        Use the predictive rule (module docstring): continuations of this many samples
        launched from the current observed state.  Needs ``sigma`` or :meth:`calibrate`.
    launch_every : int, default 1
        Launch a continuation at every n-th sample (predictive rule).
    sigma : float, optional
        Standard deviation per coordinate of the continuation errors (data units);
        :meth:`calibrate` sets ``sigma_`` from training demonstrations.
    temperature : float, default 10.0
        Divides the log-likelihoods (predictive rule).
    confidence : float, default 0.999
        Posterior probability at which the predictive rule decides.
    window : int, default 7
        Samples of the causal state estimate (:func:`causal_state_estimate`).
    first_weight : float, default 0.0
        Weight of the first-state rollout evidence in the predictive rule (module docstring);
        needs ``sigma_first`` or :meth:`calibrate`.
    sigma_first : float, optional
        Standard deviation per coordinate of the time-aligned distances to the rollout from the
        first observed state (data units); :meth:`calibrate` sets ``sigma_first_``.
    log_margin : float, optional
        Predictive rule: decide when the best log-likelihood exceeds the runner-up's by this
        much (instead of the posterior ``confidence``).
    first_library : mapping action name -> fitted model, optional
        Models that imagine the first-state path of ``first_weight`` (default: ``library``).  An
        open-loop :class:`~lfdkit.dmp.DMP` reproduces a whole motion from its start more
        closely than the closed-loop one, which is better at continuing from any state.
    shrinkage : float in [0, 1], default 1.0
        Predictive rule: 1 uses one pooled ``sigma`` / ``sigma_first`` for every action; below 1
        each action gets its own scales from :meth:`calibrate`, shrunk towards the pooled ones
        (:func:`shrink_variances`), with the Gaussian normaliser in the log-likelihood.
    """

    def __init__(
        self,
        library: Mapping[str, Any],
        objects: Mapping[str, Any],
        threshold: float = np.inf,
        margin: float = 0.5,
        min_steps: int = 3,
        metric: str = "time",
        evidence: float | None = None,
        relative: bool = False,
        horizon: float = 1.5,
        predictive: int | None = None,
        launch_every: int = 1,
        sigma: float | None = None,
        temperature: float = 10.0,
        confidence: float = 0.999,
        window: int = 7,
        first_weight: float = 0.0,
        sigma_first: float | None = None,
        log_margin: float | None = None,
        shrinkage: float = 1.0,
        first_library: Mapping[str, Any] | None = None,
    ) -> None:
        if not library:
            raise ValueError("library must hold at least one action model, got none")
        if not objects:
            raise ValueError("objects must hold at least one object position, got none")
        self.library = dict(library)
        self.objects = {k: np.asarray(v, dtype=float) for k, v in objects.items()}
        self.threshold = float(threshold)
        self.margin = check_positive(margin, "margin", strict=False)
        if int(min_steps) != min_steps or min_steps < 1:
            raise ValueError(f"min_steps must be an integer >= 1, got {min_steps!r}")
        self.min_steps = int(min_steps)
        if metric not in ("time", "path"):
            raise ValueError(f"metric must be 'time' or 'path', got {metric!r}")
        self.metric = metric
        self.evidence = None if evidence is None else check_positive(evidence, "evidence")
        self.relative = bool(relative)
        self.horizon = check_positive(horizon, "horizon")
        if self.horizon < 1.0:
            raise ValueError(f"horizon must be >= 1, got {horizon!r}")
        for name, val, lo in (("predictive", predictive, 1), ("launch_every", launch_every, 1), ("window", window, 2)):
            if val is not None and (int(val) != val or val < lo):
                raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")
        self.predictive = None if predictive is None else int(predictive)
        self.launch_every = int(launch_every)
        self.window = int(window)
        self.sigma = None if sigma is None else check_positive(sigma, "sigma")
        self.temperature = check_positive(temperature, "temperature")
        if not 0.0 < float(confidence) < 1.0:
            raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
        self.confidence = float(confidence)
        self.first_weight = check_positive(first_weight, "first_weight", strict=False)
        self.sigma_first = None if sigma_first is None else check_positive(sigma_first, "sigma_first")
        self.log_margin = None if log_margin is None else check_positive(log_margin, "log_margin")
        if not 0.0 <= float(shrinkage) <= 1.0:
            raise ValueError(f"shrinkage must be in [0, 1], got {shrinkage!r}")
        self.shrinkage = float(shrinkage)
        self.first_library = dict(self.library if first_library is None else first_library)
        missing = sorted(set(self.library) - set(self.first_library))
        if missing:
            raise ValueError(f"first_library must hold a model for every action of the library; missing {missing}")

    def _pairs(self, actions: Iterable[str] | None) -> list[tuple[str, str]]:
        names = list(self.library) if actions is None else list(actions)
        unknown = [a for a in names if a not in self.library]
        if unknown:
            raise ValueError(f"unknown action name(s) {unknown}; the library has {sorted(self.library)}")
        return [(a, o) for a in names for o in self.objects]

    def imagine(self, x0: Any, xdot0: Any, dt: float, n_steps: int, actions: Iterable[str] | None = None) -> tuple[list, np.ndarray]:
        """Roll every (action, object) pair out "in the mind" from the observed first state.

        Returns
        -------
        pairs : list of (action, object); paths : ndarray (n_pairs, n_steps + 1, D)
        """
        pairs = self._pairs(actions)
        paths = []
        for action, obj in pairs:
            model = self.library[action]
            pos = self.objects[obj]
            goal = model.goal_for(pos) if hasattr(model, "goal_for") else pos
            res = model.rollout(x0=x0, goal=goal, xdot0=xdot0, dt=dt, n_steps=n_steps)
            paths.append(res.x[0])
        return pairs, np.stack(paths)

    def calibrate(self, training: Mapping[str, Any], goals: Mapping[str, Any] | None = None, max_demos: int = 30) -> OnlineRecognizer:
        """Set ``sigma_`` from the continuation errors of each action's model on its own training data.

        Parameters
        ----------
        training : mapping action name -> DemoSet
            Demonstrations of (a subset of) the actions in the library.
        goals : mapping action name -> (n_demos, D) array, optional
            Goal of every demonstration (default: each one's last position).
        max_demos : int, default 30
            Use at most this many (evenly spaced) demonstrations per action.

        Returns
        -------
        self, with ``sigma_`` = RMS per coordinate of the distances of
        :func:`continuation_distances` over every action (one pooled value, so that
        no action is favoured by a smaller noise model), and ``sigma_first_`` = RMS per
        coordinate of the time-aligned distances of each demonstration to its own model's
        rollout from its first state (:func:`first_state_distances`), pooled likewise;
        ``sigma_by_action_`` and ``sigma_first_by_action_`` (dicts action -> float) hold the
        per-action RMS values shrunk towards the pooled ones by ``shrinkage``
        (:func:`shrink_variances`; equal to the pooled values when ``shrinkage = 1``).
        """
        if self.predictive is None:
            raise ValueError("calibrate needs the predictive rule: construct the recognizer with predictive=H")
        total, count, total_f, count_f = 0.0, 0.0, 0.0, 0.0
        per_action = {}
        for action, demos in training.items():
            if action not in self.library:
                raise ValueError(f"unknown action name {action!r}; the library has {sorted(self.library)}")
            model = self.library[action]
            idx = np.unique(np.linspace(0, len(demos) - 1, min(int(max_demos), len(demos))).astype(int))
            start = (total, count, total_f, count_f)
            for i in idx:
                demo = demos[int(i)]
                g = demo.x[-1] if goals is None else np.asarray(goals[action], dtype=float)[int(i)]
                X, V = causal_state_estimate(demo.x, float(demos.dt), self.window,
                                             xdot0=None if demo.xdot is None else demo.xdot[0])
                sq, cov = continuation_distances(model, g, demo.x, X, V, float(demos.dt), self.predictive, self.launch_every)
                total += float(sq.sum())
                count += float(cov.sum())
                x0dot = None if demo.xdot is None else demo.xdot[0]
                df = first_state_distances(self.first_library[action], g, demo.x, float(demos.dt), x0dot)
                total_f += float(np.sum(df[1:] ** 2))
                count_f += float(df.shape[0] - 1)
            per_action[action] = (total - start[0], count - start[1], total_f - start[2], count_f - start[3])
        dts = sorted({float(demos.dt) for demos in training.values()})
        self.calibration_dt_ = dts[0] if dts[-1] <= 1.05 * dts[0] else None  # None: mixed rates, no check
        if count == 0:
            raise ValueError("calibrate got no training samples: pass DemoSets with at least 2 samples per demo")
        d = next(iter(training.values())).n_dims
        self.sigma_ = float(np.sqrt(total / count / d))
        self.sigma_first_ = float(np.sqrt(total_f / count_f / d))
        names = [a for a in per_action if per_action[a][1] > 0 and per_action[a][3] > 0]
        own = np.array([per_action[a][0] / per_action[a][1] / d for a in names])
        own_f = np.array([per_action[a][2] / per_action[a][3] / d for a in names])
        var = shrink_variances(own, self.sigma_**2, self.shrinkage)
        var_f = shrink_variances(own_f, self.sigma_first_**2, self.shrinkage)
        self.sigma_by_action_ = {a: float(np.sqrt(v)) for a, v in zip(names, var)}
        self.sigma_first_by_action_ = {a: float(np.sqrt(v)) for a, v in zip(names, var_f)}
        return self

    def recognize(self, observed: Any, dt: float, xdot0: Any = None, actions: Iterable[str] | None = None) -> RecognitionResult:
        """Recognise an observed motion, deciding as early as the rule allows.

        Parameters
        ----------
        observed : array_like (N, D)
            The observed positions, sample by sample.
        dt : float
            Sampling period of the observation.
        xdot0 : array_like (D,), optional
            Velocity at the first sample (default: zero, a motion starting at rest).
        actions : iterable of str, optional
            Restrict the candidates to these actions.
        """
        dt = check_positive(dt, "dt")
        first = next(iter(self.library.values()))
        d = getattr(first, "n_dims_", None)
        obs = check_array(observed, "observed", shape=(None, d), min_rows=2)
        n = obs.shape[0]
        if self.predictive is not None:
            return self._recognize_predictive(obs, dt, xdot0, actions)
        n_img = max(n - 1, int(np.ceil(self.horizon * (n - 1))))
        pairs, paths = self.imagine(obs[0], xdot0, dt, n_img, actions)
        dist = path_distances(obs, paths, self.metric)  # (N, n_pairs)
        errors = np.cumsum(dist, axis=0) / np.arange(1, n + 1)[:, None]
        scale = float(np.median(np.linalg.norm(paths[:, -1] - obs[0], axis=1)))
        scale = scale if scale > 1e-12 else 1.0
        thr = self.threshold * scale if self.relative else self.threshold
        if self.evidence is not None:
            ev = np.cumsum((dist / scale) ** 2, axis=0)
            for k in range(self.min_steps - 1, n):
                best, second, conf = _best_two(ev[k])
                gap = np.inf if len(pairs) == 1 else ev[k, second] - ev[k, best]
                if errors[k, best] < thr and gap >= self.evidence:
                    return self._result(pairs, best, True, k, n, conf, errors)
            best, second, conf = _best_two(ev[-1])
            return self._result(pairs, best, False, n - 1, n, conf, errors)
        # the decision is taken online: scan the samples in order
        for k in range(self.min_steps - 1, n):
            best, second, conf = _best_two(errors[k])
            if len(pairs) == 1:
                if errors[k, best] < thr:
                    return self._result(pairs, best, True, k, n, 1.0, errors)
                continue
            if errors[k, best] < thr and errors[k, second] >= (1.0 + self.margin) * errors[k, best]:
                return self._result(pairs, best, True, k, n, conf, errors)
        best, second, conf = _best_two(errors[-1])
        return self._result(pairs, best, False, n - 1, n, conf, errors)

    def _recognize_predictive(self, obs: np.ndarray, dt: float, xdot0: Any, actions) -> RecognitionResult:
        sigma = self.sigma if self.sigma is not None else getattr(self, "sigma_", None)
        if sigma is None:
            raise ValueError("the predictive rule needs the error scale: pass sigma=... or call calibrate(training) first")
        n, d = obs.shape
        pairs = self._pairs(actions)
        dt_cal = getattr(self, "calibration_dt_", None) if self.sigma is None else None
        if dt_cal is not None and abs(dt / dt_cal - 1.0) > 0.05:
            warnings.warn(f"observed with dt = {dt:.4g} s but calibrated at dt = {dt_cal:.4g} s: a continuation of "
                          f"{self.predictive} samples then spans another time, so the error scales do not fit; "
                          "calibrate on demonstrations sampled like the observation", UserWarning, stacklevel=3)
        X, V = causal_state_estimate(obs, dt, self.window, xdot0=xdot0)
        sq = np.zeros((n, len(pairs)))
        cov = np.ones(n)
        for j, (action, obj) in enumerate(pairs):
            model = self.library[action]
            pos = self.objects[obj]
            goal = model.goal_for(pos) if hasattr(model, "goal_for") else pos
            sq[:, j], cov = continuation_distances(model, goal, obs, X, V, dt, self.predictive, self.launch_every)
        per_sample = sq / np.maximum(cov, 1.0)[:, None]  # mean squared distance of the continuations covering i
        errors = np.cumsum(np.sqrt(per_sample), axis=0) / np.arange(1, n + 1)[:, None]
        per_class = self.shrinkage < 1.0
        if per_class and getattr(self, "sigma_by_action_", None) is None:
            raise ValueError("shrinkage < 1 needs per-action scales: call calibrate(training) first")
        if per_class:
            missing = sorted({a for a, _ in pairs} - set(self.sigma_by_action_))
            if missing:
                raise ValueError(f"shrinkage < 1 needs calibrated scales for every action; missing {missing}")
        later = (np.arange(n) > 0).astype(float)  # sample 0 is the launch point: no error, no normaliser
        var = np.array([self.sigma_by_action_[a] ** 2 if per_class else sigma * sigma for a, _ in pairs])
        nll = per_sample / var[None]
        if per_class:
            nll += d * np.log(var)[None] * later[:, None]
        if self.first_weight > 0:
            sigma_f = self.sigma_first if self.sigma_first is not None else getattr(self, "sigma_first_", None)
            if sigma_f is None:
                raise ValueError("first_weight > 0 needs the first-rollout scale: pass sigma_first=... or call calibrate(training)")
            for j, (action, obj) in enumerate(pairs):
                model = self.library[action]
                pos = self.objects[obj]
                goal = model.goal_for(pos) if hasattr(model, "goal_for") else pos
                var_f = self.sigma_first_by_action_[action] ** 2 if per_class else sigma_f * sigma_f
                nll[:, j] += self.first_weight * first_state_distances(self.first_library[action], goal, obs, dt, xdot0) ** 2 / var_f
                if per_class:
                    nll[:, j] += self.first_weight * d * np.log(var_f) * later
        loglik = -0.5 * np.cumsum(nll, axis=0) / self.temperature
        post = np.exp(loglik - loglik.max(axis=1, keepdims=True))
        post /= post.sum(axis=1, keepdims=True)
        thr = self.threshold * sigma if self.relative else self.threshold
        for k in range(self.min_steps - 1, n):
            best = int(np.argmax(post[k]))
            if self.log_margin is not None:
                gap = np.inf if len(pairs) == 1 else loglik[k, best] - np.partition(loglik[k], -2)[-2]
                accept = gap >= self.log_margin
            else:
                accept = post[k, best] >= self.confidence
            if accept and errors[k, best] < thr:
                return self._result(pairs, best, True, k, n, post[k, best], errors, post)
        best = int(np.argmax(post[-1]))
        return self._result(pairs, best, False, n - 1, n, post[-1, best], errors, post)

    @staticmethod
    def _result(pairs, best, decided, k, n, conf, errors, posterior=None) -> RecognitionResult:
        a, o = pairs[best]
        return RecognitionResult(action=a, object=o, decided=decided, step=int(k), fraction_observed=(k + 1) / n,
                                 confidence=float(conf), pairs=list(pairs), errors=errors, posterior=posterior)


def path_distances(observed: np.ndarray, paths: np.ndarray, metric: str = "time") -> np.ndarray:
    """Per-sample distance of an observation to each imagined path.

    Parameters
    ----------
    observed : (N, D); paths : (P, T, D) with T >= N; metric : "time" (same sample) or
        "path" (nearest point of the whole imagined path).

    Returns
    -------
    ndarray (N, P)
    """
    n = observed.shape[0]
    if metric == "time":
        return np.linalg.norm(paths[:, :n] - observed[None], axis=2).T
    out = np.empty((n, paths.shape[0]))
    for p in range(paths.shape[0]):
        d2 = (np.sum(observed**2, axis=1)[:, None] + np.sum(paths[p] ** 2, axis=1)[None, :]
              - 2.0 * observed @ paths[p].T)
        out[:, p] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def _best_two(e: np.ndarray) -> tuple[int, int, float]:
    order = np.argsort(e)
    best = int(order[0])
    if e.size == 1:
        return best, best, 1.0
    second = int(order[1])
    conf = 1.0 - e[best] / e[second] if e[second] > 0 else 0.0
    return best, second, float(conf)


def causal_state_estimate(observed: np.ndarray, dt: float, window: int = 7, degree: int = 2,
                          xdot0: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at every sample from the samples seen so far (no look-ahead).

    A polynomial of ``degree`` is fitted by least squares to the last ``window`` samples
    (fewer at the start) and evaluated with its derivative at the newest one (the end-point
    Savitzky-Golay filter); it averages out measurement noise that a finite difference
    would amplify by ``1/dt``.

    Parameters
    ----------
    observed : (N, D); dt : float; window : int >= 2; degree : int >= 1.
    xdot0 : (D,), optional
        Velocity at the first sample (default 0: a motion observed from rest).

    Returns
    -------
    X, V : ndarray (N, D) each.
    """
    n = observed.shape[0]
    X = np.array(observed, dtype=float)
    V = np.zeros_like(X)
    if xdot0 is not None:
        V[0] = np.asarray(xdot0, dtype=float).reshape(-1)
    coeffs = {}
    for k in range(1, n):
        w = min(int(window), k + 1)
        if w not in coeffs:
            tt = np.arange(-w + 1, 1, dtype=float)
            pinv = np.linalg.pinv(np.vander(tt, min(int(degree), w - 1) + 1, increasing=True))
            coeffs[w] = (pinv[0], pinv[1] / dt)
        cp, cv = coeffs[w]
        if w == int(window):  # the rest has the full window: one vectorised pass
            win = np.lib.stride_tricks.sliding_window_view(observed[k - w + 1:], w, axis=0)  # (n-k, D, w)
            X[k:] = win @ cp
            V[k:] = win @ cv
            break
        seg = observed[k - w + 1 : k + 1]
        X[k], V[k] = cp @ seg, cv @ seg
    return X, V


def continuation_distances(model: Any, goal: np.ndarray, observed: np.ndarray, X: np.ndarray, V: np.ndarray,
                           dt: float, horizon: int, launch_every: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Squared distances of the observations to continuations imagined from the observed states.

    From every ``launch_every``-th sample s the model is rolled out from the estimated state
    ``(X[s], V[s])`` (the first observed point itself at s = 0) towards ``goal`` for
    ``1.5 horizon`` samples; observation i in (s, s + horizon] is compared with the
    nearest point of that continuation (integration steps no longer than the model's
    training period, ``model.dt_``).

    Returns
    -------
    sq : (N,) sum over the continuations covering sample i of the squared distance;
    cov : (N,) how many continuations cover sample i.
    """
    n = observed.shape[0]
    S = np.arange(0, n - 1, int(launch_every))
    x0, v0 = X[S].copy(), V[S].copy()
    x0[0] = observed[0]
    sub = max(1, int(np.ceil(dt / float(getattr(model, "dt_", dt)) - 1e-9)))
    n_img = int(np.ceil(1.5 * horizon))
    paths = model.rollout(x0=x0, goal=np.broadcast_to(goal, x0.shape), xdot0=v0, dt=dt / sub, n_steps=n_img * sub).x[:, ::sub]
    sq, cov = np.zeros(n), np.zeros(n)
    for li, s in enumerate(S):
        hi = min(n, s + int(horizon) + 1)
        seg = observed[s + 1 : hi]
        d2 = (np.sum(seg**2, axis=1)[:, None] + np.sum(paths[li] ** 2, axis=1)[None, :] - 2.0 * seg @ paths[li].T)
        sq[s + 1 : hi] += np.maximum(d2.min(axis=1), 0.0)
        cov[s + 1 : hi] += 1.0
    return sq, cov


def first_state_distances(model: Any, goal: np.ndarray, observed: np.ndarray, dt: float, xdot0: Any = None) -> np.ndarray:
    """Time-aligned distances of the observations to the model's rollout from the first observed state.

    The seed's imagined trajectory (§5.7): ``model`` is rolled out from ``observed[0]`` with
    velocity ``xdot0`` (default 0) towards ``goal`` for ``N - 1`` samples of ``dt``
    (integration steps no longer than the model's training period ``model.dt_``).

    Parameters
    ----------
    model : fitted model with ``rollout``; goal : (D,); observed : (N, D); dt : float;
    xdot0 : (D,), optional.

    Returns
    -------
    ndarray (N,), ``|x_obs(t_i) - x_imagined(t_i)|`` (0 at i = 0).
    """
    n = observed.shape[0]
    sub = max(1, int(np.ceil(dt / float(getattr(model, "dt_", dt)) - 1e-9)))
    path = model.rollout(x0=observed[0], goal=goal, xdot0=xdot0, dt=dt / sub, n_steps=max(1, (n - 1) * sub)).x[0, ::sub]
    return np.linalg.norm(path[:n] - observed, axis=1)


def shrink_variances(own: Any, pooled: float, shrinkage: float) -> np.ndarray:
    """Shrink per-class variances towards a pooled one in log space.

    ``log v_a = (1 - lam) log own_a + lam log pooled``: a geometric interpolation, so a class
    calibrated on a few demonstrations cannot get an arbitrarily small or large scale.

    Parameters
    ----------
    own : array_like (n_classes,), positive; pooled : float > 0; shrinkage : float in [0, 1].

    Returns
    -------
    ndarray (n_classes,)
    """
    own = np.asarray(own, dtype=float)
    if np.any(own <= 0) or not pooled > 0:
        raise ValueError(f"variances must be positive, got own min {own.min() if own.size else None!r}, pooled {pooled!r}")
    if not 0.0 <= float(shrinkage) <= 1.0:
        raise ValueError(f"shrinkage must be in [0, 1], got {shrinkage!r}")
    return np.exp((1.0 - shrinkage) * np.log(own) + shrinkage * np.log(float(pooled)))
