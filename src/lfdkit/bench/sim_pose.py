"""Benchmark: full-pose reaching on the 7-DOF WAM: SEDS positions + QuaternionDS orientations.

``lfdkit bench sim-pose [--starts 0,3,6,10,12] [--scale 2] [--orientation-scale 4] [--duration 3]
[--control-dt 0.004] [--refs full] [--json FILE] [--plot DIR]``

Demonstrations: the real C-shape positions (``3D_Cshape_bottom.mat``, pre-processing of the
SEDS-on-neoDavid thesis) paired with **synthetic** orientation trajectories
(minimum-jerk slerp from a random start orientation, 20-45 deg away, to a fixed
goal orientation; :func:`lfdkit.bench.robot_fixtures.cshape_pose_demos`).  A SEDS
model (positions) and a QuaternionDS (orientations) are fitted; a
:class:`~lfdkit.robots.arm.PosePolicy` gives 6-D references (linear velocity +
world-frame angular velocity, and their derivatives) that the simulated WAM
executes with all 7 joints and the full 6 x 7 Jacobian (pseudo-inverse
derivatives, null space, torque tracking controller).  The goal pose is
:data:`lfdkit.robots.arm.WAM_TARGET` with the orientation of the position-IK solution there;
starts are the demonstrations' start poses placed around it (pose IK).
Reported per start: final position error (cm) and orientation error (deg),
the times to enter 1 cm / 2 deg, peak speed.  Targets: < 1 cm and < 2 deg.
"""

from __future__ import annotations

import argparse

import numpy as np

HELP = "full-pose reach (SEDS position + QuaternionDS orientation) on the 7-DOF WAM: final errors per start"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--starts", default="0,3,6,10,12", help="0-based demonstration indices used as starts (default 0,3,6,10,12: start poses the WAM reaches exactly; 4, 7, 9 and 13 are beyond its wrist limits)")
    parser.add_argument("--scale", type=float, default=2.0, help="speed factor of the position DS (default 2)")
    parser.add_argument("--orientation-scale", type=float, default=4.0, help="speed factor of the orientation DS (default 4)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per start (default 3)")
    parser.add_argument("--control-dt", type=float, default=0.004, help="control period in s (default 0.004)")
    parser.add_argument("--refs", default="full", choices=["velocity", "full"], help="reference signals (default full)")
    parser.add_argument("--data", default=None, help="C-shape .mat file (default the shared 3D_Cshape_bottom.mat)")
    parser.add_argument("--plot", default=None, metavar="DIR", help="write one figure per start into DIR")


def _entry_time(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    out = np.nonzero(err > tol)[0]
    if out.size == 0:
        return 0.0
    k = out[-1] + 1
    return float(t[k]) if k < t.size else float("inf")


def run(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    from lfdkit.bench.robot_fixtures import CSHAPE_PATH, cshape_pose_models, place_pose_reach, wam_pose_goal
    from lfdkit.robots.arm import WAM_TARGET, ArmSimulation, PosePolicy, arm_setup, run_reach

    try:
        idx = [int(s) for s in str(args.starts).split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--starts must be comma-separated integers, got {args.starts!r}") from None
    setup = arm_setup("wam7")
    target = WAM_TARGET.copy()
    q_goal_cfg, quat_goal = wam_pose_goal(setup, target)
    pos, ori, demos = cshape_pose_models(quat_goal, args.data or CSHAPE_PATH, rng=args.seed if hasattr(args, "seed") else 0)
    if any(i < 0 or i >= len(demos) for i in idx):
        raise ValueError(f"--starts must be in 0..{len(demos) - 1}, got {idx}")
    starts, q0s, pres, ares = place_pose_reach(setup, np.array([demos.demos[i].x[0] for i in idx]),
                                               np.array([demos.demos[i].q[0] for i in idx]), target, q_goal_cfg)
    sim = ArmSimulation(setup)
    policy = PosePolicy(pos, ori, scale=args.scale, orientation_scale=args.orientation_scale, goal_orientation=quat_goal)
    rows = []
    for s, q0 in enumerate(tqdm(q0s, desc="sim-pose starts")):
        r = run_reach(sim, policy, target, duration=args.duration, q0=q0, control_dt=args.control_dt, refs=args.refs)
        pe = np.linalg.norm(r.x - r.target, axis=1)
        ae = r.orientation_error_deg
        row = {
            "start": idx[s], "start_position_error_cm": float(pe[0] * 100), "start_orientation_error_deg": float(ae[0]),
            "final_position_error_cm": float(pe[-1] * 100), "final_orientation_error_deg": float(ae[-1]),
            "time_within_1cm_s": _entry_time(r.t, pe, 0.01), "time_within_2deg_s": _entry_time(r.t, ae, 2.0),
            "peak_speed": r.peak_speed, "saturated_fraction": float(r.saturated.mean()),
            "realtime_factor": r.realtime_factor, "ik_residual_m": float(pres[s]), "ik_residual_deg": float(ares[s]),
        }
        rows.append(row)
        if args.plot:
            from lfdkit.viz.robots import plot_pose_reach

            plot_pose_reach(r, path=f"{args.plot}/sim_pose_start{idx[s]}.png",
                            title=f"WAM 7-DOF pose reach, start {idx[s]}, {args.refs} references")
    print(f"{'start':>5} {'start cm':>9} {'start deg':>9} {'final cm':>9} {'final deg':>9} {'t<1cm s':>8} {'t<2deg s':>8} {'peak m/s':>8}")
    for r in rows:
        print(f"{r['start']:>5} {r['start_position_error_cm']:9.2f} {r['start_orientation_error_deg']:9.2f} "
              f"{r['final_position_error_cm']:9.4f} {r['final_orientation_error_deg']:9.4f} {r['time_within_1cm_s']:8.2f} "
              f"{r['time_within_2deg_s']:8.2f} {r['peak_speed']:8.2f}")
    worst_p = max(r["final_position_error_cm"] for r in rows)
    worst_a = max(r["final_orientation_error_deg"] for r in rows)
    ok = worst_p < 1.0 and worst_a < 2.0
    for r in rows:
        if r["ik_residual_m"] > 1e-3 or r["ik_residual_deg"] > 0.5:
            print(f"note: start {r['start']} is {r['ik_residual_m'] * 100:.1f} cm / {r['ik_residual_deg']:.1f} deg from its "
                  f"demonstrated pose (out of the WAM's reach)")
    print(f"worst final errors: {worst_p:.4f} cm, {worst_a:.4f} deg (targets < 1 cm, < 2 deg: {'met' if ok else 'NOT met'})")
    return {
        "benchmark": "sim-pose", "robot": setup.name, "active_joints": setup.n_active, "task_rows": 6,
        "target": target.tolist(), "goal_orientation_wxyz": quat_goal.tolist(), "scale": args.scale,
        "orientation_scale": args.orientation_scale, "control_dt": args.control_dt, "duration": args.duration,
        "refs": args.refs, "orientation_demos": "synthetic minimum-jerk slerp (20-45 deg start offsets) to the goal",
        "quat_ds": {"n_components": int(ori.A_.shape[0]), "margins": ori.margins_.tolist(), "dt": ori.dt_},
        "worst_final_position_error_cm": worst_p, "worst_final_orientation_error_deg": worst_a, "targets_met": ok,
        "runs": rows,
    }
