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
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive

__all__ = ["RecognitionResult", "OnlineRecognizer", "path_distances"]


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
    """

    action: str
    object: str
    decided: bool
    step: int
    fraction_observed: float
    confidence: float
    pairs: list
    errors: np.ndarray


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

    @staticmethod
    def _result(pairs, best, decided, k, n, conf, errors) -> RecognitionResult:
        a, o = pairs[best]
        return RecognitionResult(action=a, object=o, decided=decided, step=int(k), fraction_observed=(k + 1) / n,
                                 confidence=float(conf), pairs=list(pairs), errors=errors)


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
