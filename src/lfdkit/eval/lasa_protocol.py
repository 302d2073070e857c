"""The LASA benchmark protocol "dsopt": the evaluation scripts of ds-opt (Figueroa & Billard 2018).

The LASA handwriting dataset (Khansari-Zadeh & Billard 2011; Lemme et al. 2015) holds
30 shapes of 7 demonstrations each.  Per shape:

* :func:`dsopt_split`: training set = demonstrations 1-4, test set =
  demonstrations 5-7, both keeping every 2nd sample (positions and the
  dataset's velocities);
* RMSE and e_dot (:func:`lfdkit.eval.metrics.dsopt_rmse`,
  :func:`~lfdkit.eval.metrics.dsopt_edot`) between the model's velocities at
  every sample and the dataset's velocities, over the stacked samples of a set;
* DTWD: the DS is rolled out by explicit Euler with ``dt = 0.01`` from the
  20th sample of each (sub-sampled) demonstration, the rollouts of a set
  integrated together for at most 3000 steps and stopped, all at once, when
  every velocity component of every rollout has stayed below 0.1 for the last
  4 steps (:class:`~lfdkit.core.rollout.StopRule` with ``all_together=True``);
  then the DTW distance (sum of Euclidean point distances along the optimal
  path, no window, no normalisation) between each rollout, trimmed where it
  stopped, and its demonstration, averaged over the set.

Reference trajectory of the DTWD.  The protocol says "the DTW distance between
each rollout and that demo", and ds-opt's ``evaluate_SEDS.m`` compares the
simulated trajectory with *all* samples of the sub-sampled demonstration
(``Xi_ref_test(:, 1+(n-1)L : nL)``), including the 19 samples before the
rollout's start.  We follow the code and the text: the reference is the whole
sub-sampled demonstration.  The trimmed rollout holds the states at which the
velocity was evaluated, from the start up to the one where the stop criterion
held (ds-opt deletes the state after the last velocity evaluation).  The only
departure from ds-opt: we allow up to 3000 Euler steps (ds-opt's loop stops at
``i_max - 1``), which matters only for rollouts that never come to rest.

Units are the dataset's (mm and mm/s for LASA), so the thresholds 0.1 (mm/s)
and the figures are comparable with the published table.

:func:`converged_fraction` is a separate convergence test: random starts in
the demonstrations' bounding box enlarged by 50 %, the fraction of rollouts
that reach the attractor.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.rollout import RolloutResult, StopRule, rollout
from lfdkit.core.validation import check_array, check_positive, check_rng

__all__ = [
    "evaluate_dsopt_rollouts",
    "DSOPT_DT",
    "DSOPT_MAX_STEPS",
    "DSOPT_VELOCITY_TOL",
    "DSOPT_PATIENCE",
    "DSOPT_START_SAMPLE",
    "dsopt_split",
    "dsopt_rollouts",
    "evaluate_dsopt",
    "converged_fraction",
]

DSOPT_DT = 0.01
"""Euler step of the DTWD rollouts (seconds)."""
DSOPT_MAX_STEPS = 3000
"""Largest number of Euler steps of a DTWD rollout."""
DSOPT_VELOCITY_TOL = 0.1
"""Velocity threshold of the stop rule (dataset units per second)."""
DSOPT_PATIENCE = 4
"""Number of consecutive samples the velocity threshold must hold."""
DSOPT_START_SAMPLE = 20
"""1-based index of the sub-sampled demonstration sample the rollouts start from."""


def dsopt_split(demoset: DemoSet, step: int = 2) -> tuple[DemoSet, DemoSet]:
    """Training (demos 1-4) and test (demos 5-7) sets of the dsopt protocol.

    Parameters
    ----------
    demoset : DemoSet
        At least 7 demonstrations with velocities (a LASA motion).
    step : int, default 2
        Keep every ``step``-th sample (the protocol's value is 2).

    Returns
    -------
    train, test : DemoSet
        4 and 3 demonstrations, each keeping every ``step``-th sample, first included.
    """
    if not isinstance(demoset, DemoSet):
        raise ValueError(f"demoset must be a DemoSet, got {type(demoset).__name__}")
    if len(demoset) < 7:
        raise ValueError(f"the dsopt split needs 7 demonstrations (train 1-4, test 5-7), got {len(demoset)}")
    if not demoset.has_velocities:
        raise ValueError("the dsopt protocol evaluates against the dataset's velocities: the set has none")
    return demoset.select(range(4)).subsample(step), demoset.select(range(4, 7)).subsample(step)


def _velocity_callable(velocity_fn: Any) -> Callable[[np.ndarray], np.ndarray]:
    """Accept a callable ``f(X) -> V`` or an object with a ``velocity`` method."""
    if hasattr(velocity_fn, "velocity") and callable(velocity_fn.velocity):
        return velocity_fn.velocity
    if callable(velocity_fn):
        return velocity_fn
    raise ValueError(
        f"velocity_fn must be callable as f(X (n, D)) -> (n, D) or have a velocity method, "
        f"got {type(velocity_fn).__name__}"
    )


def _predict(fn: Callable[[np.ndarray], np.ndarray], X: np.ndarray) -> np.ndarray:
    V = np.asarray(fn(X), dtype=np.float64)
    if V.shape != X.shape:
        raise ValueError(f"velocity_fn must return shape {X.shape} for states of shape {X.shape}, got {V.shape}")
    return V


def dsopt_rollouts(
    velocity_fn: Any,
    demos: DemoSet,
    start_sample: int = DSOPT_START_SAMPLE,
    dt: float = DSOPT_DT,
    max_steps: int = DSOPT_MAX_STEPS,
    velocity_tol: float = DSOPT_VELOCITY_TOL,
    patience: int = DSOPT_PATIENCE,
) -> RolloutResult:
    """Euler rollouts of the DTWD, one per demonstration, integrated together.

    Parameters
    ----------
    velocity_fn : callable or model
        ``f(X (n, D)) -> Xdot (n, D)`` in the data's frame, or an object with
        a ``velocity`` method (a fitted :class:`~lfdkit.ds.base.FirstOrderDS`).
    demos : DemoSet
        The (sub-sampled) demonstrations; rollout ``i`` starts at sample
        ``start_sample`` (1-based) of demonstration ``i``.
    start_sample, dt, max_steps, velocity_tol, patience
        The protocol's constants by default.

    Returns
    -------
    RolloutResult
        With ``StopRule(velocity_tol, patience, all_together=True)``.
    """
    fn = _velocity_callable(velocity_fn)
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    if isinstance(start_sample, bool) or int(start_sample) != start_sample or start_sample < 1:
        raise ValueError(f"start_sample must be a 1-based integer index, got {start_sample!r}")
    short = [i for i, d in enumerate(demos) if d.n_samples < start_sample]
    if short:
        raise ValueError(f"rollouts start at sample {start_sample}, but demos {short} have fewer samples")
    x0 = np.stack([d.x[int(start_sample) - 1] for d in demos])
    stop = StopRule(velocity_tol=velocity_tol, patience=patience, all_together=True)
    return rollout(lambda x, t: _predict(fn, x), x0, dt=dt, n_steps=max_steps, method="euler", stop=stop)


def _set_scores(fn: Callable[[np.ndarray], np.ndarray], demos: DemoSet) -> dict[str, Any]:
    from lfdkit.core.dtw import dtw_distance
    from lfdkit.eval.metrics import dsopt_edot, dsopt_rmse

    X, V = demos.stacked("x"), demos.stacked("xdot")
    V_pred = _predict(fn, X)
    result = dsopt_rollouts(fn, demos)
    dtwd = [dtw_distance(r, d.x) for r, d in zip(result.trajectories("x"), demos)]
    return {
        "rmse": dsopt_rmse(V_pred, V),
        "edot": dsopt_edot(V_pred, V),
        "dtwd": float(np.mean(dtwd)),
        "dtwd_per_demo": [float(v) for v in dtwd],
        "rollout_steps": int(result.n_steps_taken.max()),
        "rollouts_stopped": bool(result.converged.all()),
    }


def evaluate_dsopt(velocity_fn: Any, train: DemoSet, test: DemoSet) -> dict[str, Any]:
    """Score a first-order DS with the LASA dsopt protocol.

    Parameters
    ----------
    velocity_fn : callable or model
        ``f(X (n, D)) -> Xdot (n, D)`` in the data's frame, or an object with a
        ``velocity`` method.
    train, test : DemoSet
        The sets of :func:`dsopt_split` (already sub-sampled), with velocities.

    Returns
    -------
    dict
        ``rmse_test``, ``edot_test``, ``dtwd_test``, ``rmse_train``,
        ``edot_train``, ``dtwd_train`` (floats, the dataset's units), plus
        ``dtwd_{test,train}_per_demo`` (lists), ``rollout_steps_{test,train}``
        (Euler steps taken) and ``rollouts_stopped_{test,train}`` (whether the
        stop rule fired before the step limit).
    """
    fn = _velocity_callable(velocity_fn)
    for label, demos in (("train", train), ("test", test)):
        if not isinstance(demos, DemoSet):
            raise ValueError(f"{label} must be a DemoSet, got {type(demos).__name__}")
        if not demos.has_velocities:
            raise ValueError(f"the {label} set has no velocities: the protocol compares with the dataset's own")
    out: dict[str, Any] = {}
    for label, demos in (("test", test), ("train", train)):
        scores = _set_scores(fn, demos)
        for key in ("rmse", "edot", "dtwd"):
            out[f"{key}_{label}"] = scores[key]
        out[f"dtwd_{label}_per_demo"] = scores["dtwd_per_demo"]
        out[f"rollout_steps_{label}"] = scores["rollout_steps"]
        out[f"rollouts_stopped_{label}"] = scores["rollouts_stopped"]
    return out


def evaluate_dsopt_rollouts(rollout_fn: Callable, train: DemoSet, test: DemoSet) -> dict[str, Any]:
    """The DTWD part of the dsopt protocol for policies that are not a velocity field (DMPs).

    A second-order or phase-driven policy has no ``xdot = f(x)`` to compare with the
    dataset's velocities, so RMSE and e_dot are reported as NaN.  Its rollouts follow
    the protocol otherwise: from the 20th sample of each (sub-sampled) demonstration,
    with that sample's recorded velocity, ``dt = 0.01`` s, at most 3000 steps, cut once
    every velocity component of every rollout has stayed below 0.1 for the last 4 steps
    (the rule of :func:`dsopt_rollouts`, applied to the generated paths).

    Parameters
    ----------
    rollout_fn : callable
        ``rollout_fn(x0 (n, D), xdot0 (n, D), dt, n_steps) -> X (n, n_steps + 1, D)``.
    train, test : DemoSet
        The sets of :func:`dsopt_split`, with velocities.

    Returns
    -------
    dict
        The keys of :func:`evaluate_dsopt` (``rmse_*``, ``edot_*`` NaN).
    """
    from lfdkit.core.dtw import dtw_distance

    out: dict[str, Any] = {}
    for label, demos in (("test", test), ("train", train)):
        if not isinstance(demos, DemoSet) or not demos.has_velocities:
            raise ValueError(f"{label} must be a DemoSet with velocities (see dsopt_split)")
        i0 = DSOPT_START_SAMPLE - 1
        x0 = np.stack([d.x[i0] for d in demos])
        v0 = np.stack([d.xdot[i0] for d in demos])
        X = np.asarray(rollout_fn(x0, v0, DSOPT_DT, DSOPT_MAX_STEPS), dtype=float)
        if X.shape[:2] != (len(demos), DSOPT_MAX_STEPS + 1):
            raise ValueError(
                f"rollout_fn must return shape ({len(demos)}, {DSOPT_MAX_STEPS + 1}, D), got {X.shape}"
            )
        slow = np.all(np.abs(np.diff(X, axis=1)) / DSOPT_DT < DSOPT_VELOCITY_TOL, axis=(0, 2))  # (T-1,)
        run = np.convolve(slow.astype(int), np.ones(DSOPT_PATIENCE, dtype=int), mode="valid")
        hit = np.flatnonzero(run == DSOPT_PATIENCE)
        end = int(hit[0]) + DSOPT_PATIENCE if hit.size else X.shape[1]
        dtwd = [dtw_distance(X[i, :end], d.x) for i, d in enumerate(demos)]
        out[f"rmse_{label}"] = float("nan")
        out[f"edot_{label}"] = float("nan")
        out[f"dtwd_{label}"] = float(np.mean(dtwd))
        out[f"dtwd_{label}_per_demo"] = [float(v) for v in dtwd]
        out[f"rollout_steps_{label}"] = end - 1
        out[f"rollouts_stopped_{label}"] = bool(hit.size)
    return out


def converged_fraction(
    velocity_fn: Any,
    demoset: DemoSet,
    n_starts: int = 1000,
    rng: Any = None,
    enlarge: float = 0.5,
    goal: Any = None,
    goal_tol: float | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    stall_tol: float | None = None,
    batch_size: int = 200,
    progress: bool = True,
) -> float:
    """Fraction of random starts from which the DS reaches its attractor.

    Starts are drawn uniformly in the bounding box of all demonstrated
    positions, enlarged by ``enlarge`` of its extent along every axis (half of
    it on each side: with 0.5 each axis of the box is 1.5 times as long), and
    rolled out by explicit Euler.  A start *reaches the attractor* when its last position is within
    ``goal_tol`` of ``goal``.

    Parameters
    ----------
    velocity_fn : callable or model
        ``f(X (n, D)) -> Xdot (n, D)``, or an object with ``velocity``.
    demoset : DemoSet
        The demonstrations defining the box (and, by default, the goal).
    n_starts : int, default 1000
    rng : None, int or Generator
        Randomness of the starts.
    enlarge : float, default 0.5
        Relative growth of the box extent.
    goal : array_like, shape (D,), optional
        The attractor; default the model's ``attractor_`` when it has one,
        else ``demoset.attractor()``.
    goal_tol : float, optional
        Default 1 % of the box's largest extent.
    dt : float, optional
        Default ``demoset.dt``.
    max_steps : int, optional
        Default: 10 times the longest demonstration's duration.
    stall_tol : float, optional
        A rollout whose every velocity component stays below ``stall_tol`` for
        10 steps stops early (counted as reached only if within ``goal_tol``);
        default 1e-4 of the box's largest extent per second.
    batch_size : int, default 200
        Starts integrated together (bounds the memory of the stored paths).
    progress : bool, default True
        Show a progress bar over batches.

    Returns
    -------
    fraction : float in [0, 1]
    """
    fn = _velocity_callable(velocity_fn)
    if not isinstance(demoset, DemoSet):
        raise ValueError(f"demoset must be a DemoSet, got {type(demoset).__name__}")
    for name, value in (("n_starts", n_starts), ("batch_size", batch_size)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    enlarge = check_positive(enlarge, "enlarge", strict=False)
    rng = check_rng(rng)
    X = demoset.stacked("x")
    lo, hi = X.min(axis=0), X.max(axis=0)
    extent = hi - lo
    scale = float(extent.max())
    if scale <= 0:
        raise ValueError("the demonstrations span no volume (all positions are equal)")
    if goal is None:
        owner = velocity_fn if hasattr(velocity_fn, "attractor_") else getattr(velocity_fn, "__self__", None)
        goal = getattr(owner, "attractor_", None)
        if goal is None:
            goal = demoset.attractor()
    goal = check_array(goal, "goal", shape=(demoset.n_dims,))
    goal_tol = 0.01 * scale if goal_tol is None else check_positive(goal_tol, "goal_tol")
    dt = float(demoset.dt) if dt is None else check_positive(dt, "dt")
    if max_steps is None:
        max_steps = math.ceil(10 * max(d.duration for d in demoset) / dt)
    stall_tol = 1e-4 * scale if stall_tol is None else check_positive(stall_tol, "stall_tol")
    stop = StopRule(velocity_tol=stall_tol, patience=10, goal_tol=goal_tol)

    margin = 0.5 * enlarge * extent
    starts = rng.uniform(lo - margin, hi + margin, size=(int(n_starts), demoset.n_dims))
    batches = range(0, int(n_starts), int(batch_size))
    try:
        from tqdm.auto import tqdm

        batches = tqdm(batches, desc="convergence test", unit="batch", disable=not progress, leave=False)
    except ImportError:  # pragma: no cover - tqdm is a dependency
        pass
    reached = 0
    for s in batches:
        res = rollout(lambda x, t: _predict(fn, x), starts[s : s + int(batch_size)], dt=dt,
                      n_steps=int(max_steps), stop=stop, goal=goal)
        reached += int(np.sum(np.linalg.norm(res.final() - goal, axis=1) < goal_tol))
    return reached / int(n_starts)
