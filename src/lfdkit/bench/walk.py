"""``lfdkit bench walk``: humanoid walking by imitation in low-dimensional subspaces (Chalodhorn et al. 2007, 2010).

For each clip (default: the DeepMimic ``walk`` and ``turn_left0``) the full
pipeline runs: retarget -> 3-D eigenposes -> cylindrical embedding -> learning
loop with motion scaling in MuJoCo.  Stable = a whole episode (20 s) with the
torso above 70 % of its standing height and within 30 degrees of upright.

Reported: ``max_stable_scale`` is the largest scale at which an
episode actually completed; ``gyro_rms_unoptimised`` is a *fresh* episode of
the unoptimised human pattern at that same scale (it may fall: see
``unoptimised_fell``); ``gyro_rms_optimised`` is the stable episode's RMS.
The top-level figures are the first clip's; every clip is under ``clips``.

The default preset is ``balanced`` (:data:`lfdkit.subspace.walk.PRESETS`): a
dynamically balanced retargeting (LIPM CoM, clean footholds, 0.8 rad knee bend,
6 harmonics), 6 eigenposes with the phase in the fundamental-harmonic plane,
servos with low damping, heading and ankle-roll gyro feedback, and a periodic
pattern correction learned at full scale (:mod:`lfdkit.subspace.refinement`).
``--retarget literal`` runs the published pipeline (direct retargeting, 3
eigenposes, the NARX predictive loop with motion scaling and a learned
cadence); ``lfdkit bench walk-learning`` compares both with their unoptimised
patterns.
Chalodhorn et al. report a stable walk at about 0.8 of the full-scale pattern.

A turning clip walks on a circle, so its start-to-end ``distance_m`` says little;
``path_m`` (the torso's path sampled once a gait cycle) and
``heading_change_deg`` (unwrapped torso yaw, start to end) are reported too.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

HELP = "humanoid walk by imitation: largest stable scale, distance, gyro RMS before/after (Chalodhorn et al. 2007/2010)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clips", default="walk,turn_left0", help="comma-separated DeepMimic clip names (default walk,turn_left0)")
    parser.add_argument("--episodes", type=int, default=30, help="learning-episode budget per clip (default 30)")
    parser.add_argument("--episode-s", type=float, default=20.0, help="episode duration (default 20 s)")
    parser.add_argument("--seed", type=int, default=0)
    from lfdkit.subspace.walk import DEFAULT_PRESET, PRESETS

    parser.add_argument(
        "--retarget",
        default=DEFAULT_PRESET,
        choices=sorted(PRESETS),
        help=f"pipeline preset (lfdkit.subspace.walk.PRESETS; default {DEFAULT_PRESET})",
    )


def _speed(sim, gait, repeats: int = 3) -> float:
    """Real-time factor of the simulator (sim seconds per wall second), best of ``repeats`` 5 s runs.

    The best run (as :mod:`timeit` advises) measures the simulator rather than
    the other processes sharing the CPU.
    """
    from lfdkit.subspace.learning import NominalController, run_episode

    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        ep = run_episode(sim, gait, NominalController.for_gait(gait, 0.0, sim.control_dt), 0.0, 5.0, 0.0)
        best = max(best, ep.duration / (time.perf_counter() - t0))
    return best


def bench_clip(clip: str, episodes: int, episode_s: float, seed: int, retarget: str | None = None) -> dict:
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.learning import LearningConfig, NominalController, run_episode
    from lfdkit.subspace.walk import DEFAULT_PRESET, learn_walk

    retarget = retarget or DEFAULT_PRESET
    t0 = time.perf_counter()
    res = learn_walk(clip, None, LearningConfig(max_episodes=episodes, episode_s=episode_s), rng=seed, progress=True, retarget=retarget)
    wall = time.perf_counter() - t0
    lr, gait = res.learning, res.gait
    best = lr.best
    sim = HumanoidSim(res.spec)
    cycle = max(1, int(round(gait.period_s / sim.control_dt)))
    rec = {
        "clip": clip,
        "retarget": retarget,
        "max_stable_scale": float(lr.max_stable_scale),
        "distance_m": None,
        "forward_m": None,
        "path_m": None,
        "heading_change_deg": None,
        "gyro_rms_unoptimised": None,
        "unoptimised_fell": None,
        "gyro_rms_optimised": None,
        "optimised_mode": None,
        "episodes": len(lr.episodes),
        "episodes_fell": int(sum(e.fell for e in lr.episodes)),
        "wall_s": wall,
        "n_components": int(gait.eigenposes.n_components),
        "phase_plane": gait.embedding.phase_plane,
        "phase_monotonic": bool(gait.embedding.phase_monotonic_),
        "variance_explained": [float(v) for v in gait.eigenposes.explained_variance_ratio_],
        "pca_rmse_deg": float(np.rad2deg(gait.eigenposes.reconstruction_rmse(res.retarget.angles))),
        "unmapped_joints": list(res.retarget.unmapped),
        "realtime_factor": _speed(sim, gait),
        "log": lr.log,
    }
    if best is not None:
        s = best.scale
        nominal = run_episode(sim, gait, NominalController.for_gait(gait, s, sim.control_dt), s, episode_s, 2.0)
        rec.update(
            distance_m=best.distance,
            forward_m=best.forward_distance,
            path_m=best.path_length(cycle),
            heading_change_deg=best.heading_change_deg,
            gyro_rms_unoptimised=nominal.gyro_rms,
            unoptimised_fell=nominal.fell,
            gyro_rms_optimised=best.gyro_rms,
            optimised_mode=best.mode,
        )
    return rec


def run(args: argparse.Namespace) -> dict:
    clips = [c for c in args.clips.split(",") if c]
    if not clips:
        raise ValueError("--clips must name at least one clip")
    retarget = getattr(args, "retarget", None)
    per = {c: bench_clip(c, args.episodes, args.episode_s, args.seed, retarget) for c in clips}
    first = per[clips[0]]
    record = {k: first[k] for k in ("max_stable_scale", "distance_m", "gyro_rms_unoptimised", "gyro_rms_optimised", "episodes", "wall_s")}
    record["wall_s"] = sum(r["wall_s"] for r in per.values())
    record["realtime_factor"] = min(r["realtime_factor"] for r in per.values())
    record["targets"] = {
        "scale_at_least_0.8": first["max_stable_scale"] >= 0.8,
        "distance_at_least_2m": (first["distance_m"] or 0.0) >= 2.0,
        "realtime_at_least_10x": record["realtime_factor"] >= 10.0,
        "second_clip_stable": all(r["max_stable_scale"] > 0 for r in per.values()),
    }
    record["clips"] = per
    print(f"{'clip':14s} {'max scale':>9s} {'dist [m]':>9s} {'path [m]':>9s} {'turn [deg]':>10s} {'gyro unopt':>10s} {'gyro opt':>9s} {'episodes':>8s} {'fell':>5s} {'wall [s]':>8s} {'x real':>7s}")
    for c, r in per.items():
        f = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
        unopt = f(r["gyro_rms_unoptimised"]) + ("*" if r["unoptimised_fell"] else "")
        print(
            f"{c:14s} {r['max_stable_scale']:9.3f} {f(r['distance_m']):>9s} {f(r['path_m']):>9s} {f(r['heading_change_deg']):>10s} {unopt:>10s} {f(r['gyro_rms_optimised']):>9s} "
            f"{r['episodes']:8d} {r['episodes_fell']:5d} {r['wall_s']:8.1f} {r['realtime_factor']:7.1f}"
        )
    print("(* = the unoptimised pattern fell at that scale; Chalodhorn et al. reached about 0.8 of full scale)")
    print("targets:", ", ".join(f"{k}={'yes' if v else 'NO'}" for k, v in record["targets"].items()))
    return record
