"""Benchmark: the attractor moves during a SEDS reach on the simulated arm (the moving-target test of the SEDS-on-neoDavid thesis).

``lfdkit bench sim-target-perturbation [--scale 2] [--shift 0.1] [--at 0.4] [--json FILE]``

The C-shape SEDS model (see ``sim-overshoot``) runs with full references; at
``--at`` seconds the target jumps by ``+-shift`` along x, y and z in turn (six
runs).  The arm must reach the new target every time (final error under 1 cm)
with no explicit obstacle avoidance.  Each jump is a
:class:`lfdkit.core.perturbations.MoveGoal` to ``target + delta``.
"""

from __future__ import annotations

import argparse

import numpy as np

HELP = "move the SEDS attractor along each axis mid-reach; the simulated arm must reach the new target"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scale", type=float, default=2.0, help="speed factor of the SEDS model (default 2)")
    parser.add_argument("--shift", type=float, default=0.1, help="target displacement in metres (default 0.1)")
    parser.add_argument("--at", type=float, default=0.4, help="time of the displacement in seconds (default 0.4)")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds per run (default 4)")
    parser.add_argument("--start", type=int, default=0, help="0-based demonstration used as start (default 0)")


def run(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    from lfdkit.bench.robot_fixtures import cshape_seds, place_reach
    from lfdkit.core.perturbations import MoveGoal
    from lfdkit.robots.arm import WAM_TARGET, ArmSimulation, DSPolicy, arm_setup, run_reach, settle_time

    model, demos = cshape_seds()
    if not 0 <= args.start < len(demos):
        raise ValueError(f"--start must be in 0..{len(demos) - 1}, got {args.start}")
    setup = arm_setup("wam")
    sim = ArmSimulation(setup)
    target = WAM_TARGET.copy()
    _, q0s, _ = place_reach(setup, demos.demos[args.start].x[:1], target)
    policy = DSPolicy(model, scale=args.scale)
    rows = []
    for axis in tqdm(range(6), desc="sim-target-perturbation"):
        delta = np.zeros(3)
        delta[axis // 2] = args.shift * (1 if axis % 2 == 0 else -1)
        r = run_reach(sim, policy, target, duration=args.duration, q0=q0s[0], refs="full",
                      perturbations=[MoveGoal(args.at, target + delta)])
        rows.append({"axis": "xyz"[axis // 2], "delta": delta.tolist(), "final_error_cm": r.final_error * 100,
                     "settle_time_s": settle_time(r), "peak_speed": r.peak_speed,
                     "saturated_fraction": float(r.saturated.mean())})
    print(f"{'axis':>4} {'delta m':>8} {'final cm':>9} {'settle s':>9} {'peak m/s':>9}")
    for r in rows:
        print(f"{r['axis']:>4} {r['delta'][('xyz').index(r['axis'])]:8.2f} {r['final_error_cm']:9.3f} {r['settle_time_s']:9.2f} {r['peak_speed']:9.2f}")
    worst = max(r["final_error_cm"] for r in rows)
    print(f"largest final error {worst:.3f} cm ({'all reached' if worst < 1.0 else 'NOT all reached'} within 1 cm)")
    return {"benchmark": "sim-target-perturbation", "robot": setup.name, "scale": args.scale, "shift_m": args.shift,
            "at_s": args.at, "final_error_cm_max": worst, "all_within_1cm": bool(worst < 1.0), "runs": rows}
