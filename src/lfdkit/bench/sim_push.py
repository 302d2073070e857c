"""Benchmark: a push of a given impulse in the middle of a closed-loop reach; the policy recovers.

``lfdkit bench sim-push [--force 0,0,60] [--duration-push 0.1] [--at 0.5] [--scale 2] [--json FILE]``

The C-shape SEDS model (see ``sim-overshoot``) runs on the simulated WAM with
full references; at ``--at`` s a force ``--force`` (N) acts on the tool point for
``--duration-push`` s (impulse = force x duration).  Reported: final error, time
to settle within 1 cm with and without the push, the recovery delay (difference)
and the largest displacement the push caused (a :class:`lfdkit.core.perturbations.ForcePush`).
The closed-loop DMP of the closed-loop DMP thesis (METU 2010) is run the same way with ``--cldmp MODEL`` (a saved :class:`lfdkit.dmp.ClosedLoopDMP`
trained on goal-centred C-shape demonstrations).
"""

from __future__ import annotations

import argparse

import numpy as np

HELP = "push the simulated arm mid-reach; closed-loop SEDS (and a closed-loop DMP) must still reach the goal"


def _vec(s: str, name: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in s.split(",")])
    except ValueError:
        raise ValueError(f"{name} must be three comma-separated numbers, got {s!r}") from None
    if v.shape != (3,):
        raise ValueError(f"{name} must be three comma-separated numbers, got {s!r}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", default="0,0,60", help="push force in N, base frame (default 0,0,60)")
    parser.add_argument("--duration-push", type=float, default=0.1, help="push duration in s (default 0.1)")
    parser.add_argument("--at", type=float, default=0.5, help="push start in s (default 0.5)")
    parser.add_argument("--scale", type=float, default=2.0, help="SEDS speed factor (default 2)")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds (default 4)")
    parser.add_argument("--cldmp", default=None, metavar="MODEL", help="also run this saved ClosedLoopDMP")


def run(args: argparse.Namespace) -> dict:
    from lfdkit.bench.robot_fixtures import cshape_seds, place_reach
    from lfdkit.core.perturbations import ForcePush
    from lfdkit.robots.arm import WAM_TARGET, AccelerationPolicy, ArmSimulation, DSPolicy, arm_setup, run_reach, settle_time

    force = _vec(args.force, "--force")
    model, demos = cshape_seds()
    setup = arm_setup("wam")
    sim = ArmSimulation(setup)
    target = WAM_TARGET.copy()
    _, q0s, _ = place_reach(setup, demos.demos[0].x[:1], target)
    policies = {"seds": DSPolicy(model, scale=args.scale)}
    if args.cldmp:
        import lfdkit

        dmp = lfdkit.load(args.cldmp)
        policies["cldmp"] = AccelerationPolicy(dmp, 3, time_scale=args.scale)
    rows = []
    for name, pol in policies.items():
        free = run_reach(sim, pol, target, duration=args.duration, q0=q0s[0], refs="full")
        pushed = run_reach(sim, pol, target, duration=args.duration, q0=q0s[0], refs="full",
                           perturbations=[ForcePush(args.at, force, args.duration_push)])
        n = min(free.x.shape[0], pushed.x.shape[0])
        disp = float(np.max(np.linalg.norm(pushed.x[:n] - free.x[:n], axis=1)))
        ts_free, ts_push = settle_time(free), settle_time(pushed)
        rows.append({"policy": name, "final_error_cm": pushed.final_error * 100, "final_error_cm_unpushed": free.final_error * 100,
                     "settle_s_unpushed": ts_free, "settle_s_pushed": ts_push, "recovery_delay_s": ts_push - ts_free,
                     "max_displacement_cm": disp * 100, "impulse_Ns": float(np.linalg.norm(force) * args.duration_push)})
    print(f"{'policy':>7} {'final cm':>9} {'settle s':>9} {'unpushed s':>10} {'delay s':>8} {'max disp cm':>11}")
    for r in rows:
        print(f"{r['policy']:>7} {r['final_error_cm']:9.3f} {r['settle_s_pushed']:9.2f} {r['settle_s_unpushed']:10.2f} "
              f"{r['recovery_delay_s']:8.2f} {r['max_displacement_cm']:11.2f}")
    return {"benchmark": "sim-push", "robot": setup.name, "force_N": force.tolist(), "push_duration_s": args.duration_push,
            "at_s": args.at, "runs": rows, "all_within_1cm": bool(all(r["final_error_cm"] < 1.0 for r in rows))}
