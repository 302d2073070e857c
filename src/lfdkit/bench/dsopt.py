"""Benchmark: every learning method, with its library defaults, on the ds-opt kinesthetic recordings.

``lfdkit bench dsopt [--method all|gmr|seds|lpvds|clfdm|dmp|cldmp] [--sets 3D_Cshape_top,...] [--json FILE]``

The recordings are the ``.mat`` files of the ds-opt toolbox (Figueroa & Billard 2018) in the
project's ``shared/data/dsopt`` folder (found like :func:`lfdkit.datasets.dsopt.find_shared_dsopt`,
or ``$LFDKIT_DSOPT_DIR``); lfdkit ships none of them.  Per recording and method the model is fitted
to all demonstrations (positions and the file's velocities) with the method's defaults:

* ``gmr``: :class:`~lfdkit.ds.GMRDS` (unconstrained GMR, Calinon et al. 2007);
* ``seds``: :class:`~lfdkit.ds.seds.SEDS` (Khansari-Zadeh & Billard 2011);
* ``lpvds``: :func:`~lfdkit.ds.lpvds.select_stable_ds`, the default of ``lfdkit fit lpvds``
  (CLF-DM or LPV-DS chosen on the demonstrations);
* ``clfdm``: :class:`~lfdkit.ds.clfdm.CLFDM` (Khansari-Zadeh & Billard 2014);
* ``dmp``: :class:`~lfdkit.dmp.DMP` (Ijspeert et al. 2013), goal = the attractor;
* ``cldmp``: :class:`~lfdkit.dmp.ClosedLoopDMP` (the closed-loop DMP thesis, METU 2010).

Each model is rolled out from every demonstration's first sample (at rest for the DMPs) by
explicit Euler at the recording's ``dt`` for ``--horizon`` times the longest demonstration's
duration (the DMPs by their own integrators).  Per demonstration:

* ``dtw``: DTW distance (sum of Euclidean point distances along the optimal warping path,
  no window; :func:`lfdkit.core.dtw.dtw_distance`) between the rollout, up to the sample where it
  first reaches the attractor, and the demonstration;
* ``final``: distance of the last rollout sample to the attractor;
* ``t_reach``: first time within 1 % of the demonstrations' largest bounding-box extent of the
  attractor (inf when never), also as a multiple of the demonstration's duration.

A recording's figures are means over its demonstrations (``t_reach`` the largest, ``reached`` the
fraction of demonstrations whose rollout reached the attractor).  Units: the files' (metres for the
3-D sets).
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

HELP = ("ds-opt kinesthetic recordings: every method with its defaults, DTW to each demo, final distance "
        "and time to reach the attractor")

REACH_TOL = 0.01
"""Reached = within this fraction of the demonstrations' largest bounding-box extent of the attractor."""


def _fit_gmr(demos, seed: int):
    from lfdkit.ds import GMRDS

    return GMRDS(rng=seed).fit(demos)


def _fit_seds(demos, seed: int):
    from lfdkit.ds.seds import SEDS

    return SEDS(rng=seed, progress=False).fit(demos)


def _fit_lpvds(demos, seed: int):
    from lfdkit.ds.lpvds import select_stable_ds

    return select_stable_ds(demos, rng=seed)


def _fit_clfdm(demos, seed: int):
    from lfdkit.ds.clfdm import CLFDM

    return CLFDM(rng=seed).fit(demos)


def _fit_dmp(demos, seed: int):
    from lfdkit.dmp import DMP

    return DMP().fit(demos)


def _fit_cldmp(demos, seed: int):
    from lfdkit.dmp import ClosedLoopDMP

    return ClosedLoopDMP(rng=seed).fit(demos)


METHODS: dict[str, Callable] = {"gmr": _fit_gmr, "seds": _fit_seds, "lpvds": _fit_lpvds, "clfdm": _fit_clfdm,
                                "dmp": _fit_dmp, "cldmp": _fit_cldmp}
"""Method name -> ``fit(demos, seed) -> model`` with the method's defaults."""

SECOND_ORDER = frozenset({"dmp", "cldmp"})
"""Methods rolled out by their own ``rollout(x0, goal, ...)`` from rest."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", default="all", choices=sorted(METHODS) + ["all"],
                        help="method (default all: every method, one table)")
    parser.add_argument("--sets", default=None,
                        help="comma-separated recording names without .mat (default: every .mat in the folder)")
    parser.add_argument("--dir", default=None,
                        help="folder of the .mat files (default: $LFDKIT_DSOPT_DIR or the project's shared/data/dsopt)")
    parser.add_argument("--horizon", type=float, default=3.0,
                        help="rollout length in units of the longest demonstration's duration (default 3)")
    parser.add_argument("--subsample", type=int, default=1,
                        help="fit on every N-th sample (default 1: all; the rollouts always use the file's dt)")
    parser.add_argument("--seed", type=int, default=0, help="randomness of the fits (default 0)")


def find_dsopt_dir(folder: str | None = None) -> Path | None:
    """The folder of the ds-opt recordings: ``folder``, else the one :func:`find_shared_dsopt` searches."""
    import os

    if folder is not None:
        return Path(folder) if Path(folder).is_dir() else None
    env = os.environ.get("LFDKIT_DSOPT_DIR")
    if env and Path(env).is_dir():
        return Path(env)
    for base in (Path.cwd(), Path(__file__).resolve()):
        for parent in (base, *base.parents):
            c = parent / "shared" / "data" / "dsopt"
            if c.is_dir() and any(c.glob("*.mat")):
                return c
    return None


def rollout_positions(model, method: str, demos, horizon: float) -> list[np.ndarray]:
    """Rollout (T, D) from each demonstration's first sample, ``horizon`` longest durations long."""
    dt = float(demos.dt)
    n_steps = int(np.ceil(horizon * max(d.duration for d in demos) / dt))
    x0 = np.stack([d.x[0] for d in demos])
    goal = {"goal": np.repeat(demos.attractor()[None], len(demos), axis=0)} if method in SECOND_ORDER else {}
    return list(model.rollout(x0, dt=dt, n_steps=n_steps, **goal).x)


def score_rollouts(trajs: list[np.ndarray], demos, attractor: np.ndarray) -> dict:
    """DTW to each demonstration (up to the first sample within reach), final distance, time to reach."""
    from lfdkit.core.dtw import dtw_distance

    X = demos.stacked("x")
    tol = REACH_TOL * float((X.max(axis=0) - X.min(axis=0)).max())
    dt = float(demos.dt)
    dtws, finals, t_reach, rel = [], [], [], []
    for traj, demo in zip(trajs, demos):
        dist = np.linalg.norm(traj - attractor, axis=1)
        hit = np.flatnonzero(dist < tol)
        end = int(hit[0]) + 1 if len(hit) else len(traj)
        t = float(hit[0] * dt) if len(hit) else float("inf")
        if not np.all(np.isfinite(traj)):
            dtws.append(float("inf"))
        else:
            dtws.append(float(dtw_distance(traj[:end], demo.x)))
        finals.append(float(dist[-1]) if np.isfinite(dist[-1]) else float("inf"))
        t_reach.append(t)
        rel.append(t / demo.duration)
    return {"dtw": float(np.mean(dtws)), "final": float(np.mean(finals)), "final_max": float(np.max(finals)),
            "t_reach_max": float(np.max(t_reach)), "t_reach_over_duration_max": float(np.max(rel)),
            "reached": float(np.mean(np.isfinite(t_reach))), "reach_tol": tol}


def evaluate(path: Path, method: str, args: argparse.Namespace) -> dict:
    """Fit ``method`` with its defaults on one recording and score its rollouts."""
    from lfdkit.core.demonstration import DemoSet
    from lfdkit.core.validation import ConvergenceWarning
    from lfdkit.datasets import load_dataset

    demos = load_dataset(f"dsopt:{path}")
    step = int(args.subsample)
    train = demos if step == 1 else DemoSet.from_arrays([d.x[::step] for d in demos], dt=demos.dt * step,
                                                          velocities=[d.xdot[::step] for d in demos])
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = METHODS[method](train, int(args.seed))
    fit_s = time.perf_counter() - t0
    attractor = demos.attractor()
    rec = {"set": path.stem, "method": method, "n_demos": len(demos), "n_dims": demos.n_dims,
           "duration_max": float(max(d.duration for d in demos)), "fit_s": fit_s}
    rec.update(score_rollouts(rollout_positions(model, method, demos, float(args.horizon)), demos, attractor))
    if getattr(model, "selected_", None) is not None:
        rec["selected"] = str(model.selected_)
    return rec


def run(args: argparse.Namespace) -> dict:
    folder = find_dsopt_dir(args.dir)
    if folder is None:
        print("bench dsopt: the ds-opt recordings were not found (give --dir or set LFDKIT_DSOPT_DIR to the folder "
              "of the toolbox's .mat files); nothing to do")
        return {"benchmark": "dsopt", "skipped": "recordings not found", "records": []}
    if args.horizon <= 0 or args.subsample < 1:
        raise ValueError(f"--horizon must be > 0 and --subsample >= 1, got {args.horizon} and {args.subsample}")
    paths = sorted(folder.glob("*.mat"))
    if args.sets:
        want = [s.strip() for s in args.sets.split(",") if s.strip()]
        missing = [w for w in want if not (folder / f"{w}.mat").is_file()]
        if missing:
            raise ValueError(f"unknown recordings {missing} in {folder}; there are {[p.stem for p in paths]}")
        paths = [folder / f"{w}.mat" for w in want]
    methods = list(METHODS) if args.method == "all" else [args.method]
    records = []
    print(f"{'set':<20}{'method':<8}{'demos':>6}{'fit_s':>8}{'dtw':>9}{'final':>9}{'t_reach':>9}{'x_dur':>7}"
          f"{'reached':>8}", flush=True)
    for path in paths:
        for method in methods:
            try:
                rec = evaluate(path, method, args)
            except Exception as exc:  # one failing method must not hide the others' figures
                rec = {"set": path.stem, "method": method, "error": f"{type(exc).__name__}: {exc}"}
                print(f"{path.stem:<20}{method:<8}  failed: {rec['error']}", flush=True)
                records.append(rec)
                continue
            records.append(rec)
            print(f"{rec['set']:<20}{method:<8}{rec['n_demos']:>6}{rec['fit_s']:>8.1f}{rec['dtw']:>9.3g}"
                  f"{rec['final']:>9.2g}{rec['t_reach_max']:>9.1f}{rec['t_reach_over_duration_max']:>7.1f}"
                  f"{rec['reached']:>8.2f}", flush=True)
    print(f"all methods with their library defaults; rollouts for {args.horizon:g} x the longest demonstration; "
          f"t_reach = max over demos of the first time within {REACH_TOL:.0%} of the extent (s), x_dur = that / "
          "the demo's duration")
    return {"benchmark": "dsopt", "folder": str(folder), "horizon": float(args.horizon),
            "subsample": int(args.subsample), "reach_tol_fraction": REACH_TOL, "records": records}
