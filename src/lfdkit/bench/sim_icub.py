"""Benchmark: the robot-execution set-up of the closed-loop DMP thesis (METU 2010) -- actions R, D, L on the simulated iCub right arm.

``lfdkit bench sim-icub [--actions R,D,L] [--n-starts 3] [--max-iter 60] [--plot DIR] [--json FILE]``

For each action a :class:`lfdkit.dmp.ClosedLoopDMP` is trained on the
(SYNTHETIC, :mod:`lfdkit.datasets.reaching`) demonstrations scaled by 1 / 1.5
(demonstrator-to-robot arm length, as in the thesis) and mirrored into the iCub root frame
(face to face: x and z flipped), with the object at :data:`lfdkit.robots.arm.ICUB_OBJECT`.  On
the simulated iCub right arm (the thesis's right-arm D-H table, torso locked) the network's
accelerations are integrated to Cartesian velocities and turned into joint
velocities by inverse velocity kinematics every 10 ms (velocity references
only).  Reported: final error to the goal per start, and a figure per action.
"""

from __future__ import annotations

import argparse

import numpy as np

HELP = "closed-loop DMP actions R, D, L on the simulated iCub right arm at 10 ms (closed-loop DMP thesis, METU 2010)"

MIRROR = np.diag([-1.0, 1.0, -1.0])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--actions", default="R,D,L", help="actions to run (default R,D,L)")
    parser.add_argument("--n-starts", type=int, default=3, help="test starts per action (default 3)")
    parser.add_argument("--max-iter", type=int, default=60, help="Levenberg-Marquardt iterations (default 60)")
    parser.add_argument("--ratio", type=float, default=1.5, help="demonstrator-to-robot scaling (default 1.5)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run (default 3)")
    parser.add_argument("--plot", default=None, metavar="DIR", help="write a figure per action into DIR")


def _to_robot(demos, ratio: float):
    from lfdkit.dmp import scale_to_robot
    from lfdkit.robots.arm import ICUB_OBJECT

    s = scale_to_robot(demos, ratio)

    def one(d):
        return d.replace(x=d.x @ MIRROR.T + ICUB_OBJECT, xdot=None if d.xdot is None else d.xdot @ MIRROR.T,
                         xddot=None if d.xddot is None else d.xddot @ MIRROR.T)

    out = s.map(one)
    meta = dict(s.meta)
    if "objects" in meta:
        meta["objects"] = np.asarray(meta["objects"]) @ MIRROR.T + ICUB_OBJECT
    return out.replace(meta=meta)


def run(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    from lfdkit.datasets.reaching import reaching_test_set, reaching_training_set
    from lfdkit.dmp import ClosedLoopDMP
    from lfdkit.robots.arm import ICUB_OBJECT, AccelerationPolicy, ArmSimulation, arm_setup, inverse_kinematics, run_reach

    actions = [a.strip() for a in str(args.actions).split(",") if a.strip()]
    if not actions or any(a not in ("R", "D", "L") for a in actions):
        raise ValueError(f"--actions must be a comma-separated subset of R,D,L, got {args.actions!r}")
    setup = arm_setup("icub-right")
    sim = ArmSimulation(setup)
    task = setup.reduced()
    rows = []
    for action in tqdm(actions, desc="sim-icub actions"):
        train = _to_robot(reaching_training_set(action), args.ratio)
        idx = list(range(0, len(train), 5))  # one repetition per grid start
        objects = np.asarray(train.meta["objects"])[idx]
        train = train.select(idx)
        dmp = ClosedLoopDMP(n_hidden=10, max_iter=int(args.max_iter), rng=0).fit(train, objects=objects)
        goal = dmp.goal_for(ICUB_OBJECT)
        test = _to_robot(reaching_test_set(action), args.ratio)
        done = 0
        results = []
        for d in test.demos:
            if done >= args.n_starts:
                break
            q0, res = inverse_kinematics(task, d.x[0], setup.q_home, max_iter=300)
            if res > 1e-3:
                continue  # start out of the iCub's reach
            pol = AccelerationPolicy(dmp, 3)
            r = run_reach(sim, pol, goal, duration=args.duration, q0=q0, control_dt=0.01, refs="velocity")
            kin = dmp.rollout(d.x[0], goal, duration=args.duration)
            rows.append({"action": action, "start": d.x[0].tolist(), "final_error_cm": r.final_error * 100,
                         "kinematic_final_error_cm": float(np.linalg.norm(kin.x[0, -1] - goal) * 100),
                         "peak_speed": r.peak_speed, "realtime_factor": r.realtime_factor})
            results.append((r, kin.x[0]))
            done += 1
        if args.plot and results:
            from lfdkit.viz.robots import plot_reach

            plot_reach(results[0][0], ideal=results[0][1], path=f"{args.plot}/sim_icub_{action}.png",
                       title=f"iCub right arm, action {action} (closed-loop DMP, 10 ms)")
    print(f"{'action':>6} {'final cm':>9} {'kinematic cm':>12} {'peak m/s':>9}")
    for r in rows:
        print(f"{r['action']:>6} {r['final_error_cm']:9.2f} {r['kinematic_final_error_cm']:12.2f} {r['peak_speed']:9.2f}")
    per = {a: float(np.mean([r["final_error_cm"] for r in rows if r["action"] == a])) for a in actions if any(r["action"] == a for r in rows)}
    return {"benchmark": "sim-icub", "robot": "icub-right", "control_period_s": 0.01, "ratio": args.ratio,
            "data": "SYNTHETIC reaching demonstrations (lfdkit.datasets.reaching)",
            "mean_final_error_cm": per, "runs": rows}
