"""``lfdkit sim reach``: run a saved policy in closed loop on a simulated arm.

``lfdkit sim reach --model MODEL --robot icub-right|icub-left|wam|PATH --scale S --refs velocity|full
[--target X,Y,Z] [--start X,Y,Z] [--move-target T:DX,DY,DZ]... [--push T:FX,FY,FZ]... [--duration S]
[--control-dt S] [--gif] --out DIR``

Full pose (position + orientation, 7-DOF WAM, 6 x 7 Jacobian):
``lfdkit sim reach --pose --model POS_MODEL --orientation-model QUAT_MODEL [--goal-orientation W,X,Y,Z]
[--start-orientation W,X,Y,Z] [--orientation-scale S] ...``: POS_MODEL a 3-D first-order DS (SEDS,
LPV-DS), QUAT_MODEL a ``lfdkit fit quat-ds`` model; the goal orientation defaults to the quaternion
model's attractor, the start orientation to the goal.  ``--robot`` becomes ``wam7`` (all joints
active) unless a D-H table is given; the default control period is 4 ms.  The figure shows the
tool path and the position / orientation errors over time; summary.json adds the final
orientation error (deg).

MODEL is a file written by ``lfdkit fit``: a first-order DS (SEDS, GMR-DS: has
``velocity`` and an attractor) or a closed-loop DMP (has ``acceleration``).  The
model's attractor (or the DMP's goal) is moved to ``--target`` (default: the
robot's preset reach target).  Writes ``run.npz`` (every recorded signal),
``summary.json``, ``reach.png`` and, with ``--gif``, ``reach.gif``.
Wire-up: ``from lfdkit.cli import sim; sim.add_parser(sub)`` in ``build_parser``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def _vec(s: str, name: str, n: int = 3) -> np.ndarray:
    try:
        v = np.array([float(x) for x in s.split(",")])
    except ValueError:
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {s!r}") from None
    if v.shape != (n,):
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {s!r}")
    return v


def _timed(s: str, name: str) -> tuple[float, np.ndarray]:
    if ":" not in s:
        raise ValueError(f"{name} must look like T:X,Y,Z (time in s, then a 3-vector), got {s!r}")
    t, v = s.split(":", 1)
    try:
        tt = float(t)
    except ValueError:
        raise ValueError(f"{name} time must be a number, got {t!r}") from None
    return tt, _vec(v, name)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``sim`` (with its ``reach`` sub-command) to the CLI's sub-parsers."""
    p = subparsers.add_parser("sim", help="run a learned policy on a simulated arm (MuJoCo)")
    ssub = p.add_subparsers(dest="sim_command", metavar="SIM")
    ssub.required = True
    r = ssub.add_parser("reach", help="closed-loop reach with a saved model", description=__doc__,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--model", required=True, help="saved model (lfdkit fit ... --out MODEL)")
    r.add_argument("--robot", default="wam", help="icub-right, icub-left, wam (default) or a D-H table (.csv/.npz)")
    r.add_argument("--scale", type=float, default=1.0, help="speed factor of the policy (default 1)")
    r.add_argument("--refs", default="full", choices=["velocity", "full"], help="reference signals (default full)")
    r.add_argument("--target", default=None, help="target X,Y,Z in the robot base frame (m)")
    r.add_argument("--start", default=None, help="start X,Y,Z (default: the tool position at the robot's home configuration)")
    r.add_argument("--move-target", action="append", default=[], metavar="T:DX,DY,DZ", help="move the target by DX,DY,DZ (m) at time T (s)")
    r.add_argument("--push", action="append", default=[], metavar="T:FX,FY,FZ", help="push the tool with force FX,FY,FZ (N) for 0.1 s from time T (s)")
    r.add_argument("--duration", type=float, default=4.0, help="simulated seconds (default 4)")
    r.add_argument("--control-dt", type=float, default=None, help="control period in s (default 0.001; 0.01 on the iCub)")
    r.add_argument("--pose", action="store_true", help="full-pose reach: position model + --orientation-model")
    r.add_argument("--orientation-model", default=None, help="saved QuaternionDS (with --pose)")
    r.add_argument("--orientation-scale", type=float, default=None, help="speed factor of the orientation DS (default --scale)")
    r.add_argument("--goal-orientation", default=None, metavar="W,X,Y,Z", help="goal orientation (default the model's attractor)")
    r.add_argument("--start-orientation", default=None, metavar="W,X,Y,Z", help="start orientation (default the goal)")
    r.add_argument("--gif", action="store_true", help="also write reach.gif")
    r.add_argument("--out", required=True, metavar="DIR")
    r.set_defaults(func=cmd_sim_reach)
    return p


def _goal_moves(specs: list[str], target: np.ndarray) -> list:
    """``--move-target T:DX,DY,DZ`` options as :class:`~lfdkit.core.perturbations.MoveGoal` (absolute goals).

    The moves apply in time order, each displacing the goal left by the previous ones.
    """
    from lfdkit.core.perturbations import MoveGoal

    goal = np.asarray(target, dtype=float).copy()
    moves = []
    for t, delta in sorted((_timed(s, "--move-target") for s in specs), key=lambda m: m[0]):
        goal = goal + delta
        moves.append(MoveGoal(t, goal.copy()))
    return moves


def _unit_quat(s: str, name: str) -> np.ndarray:
    q = _vec(s, name, 4)
    nrm = np.linalg.norm(q)
    if not nrm > 0:
        raise ValueError(f"{name} must be a non-zero quaternion W,X,Y,Z, got {s!r}")
    return q / nrm


def cmd_sim_pose(args: argparse.Namespace) -> int:
    """``sim reach --pose``: SEDS / LPV-DS positions + QuaternionDS orientations on the 7-DOF WAM."""
    import lfdkit
    from lfdkit.robots.arm import (
        ArmSimulation, PosePolicy, arm_setup, default_target, inverse_kinematics, pose_inverse_kinematics, run_reach, settle_time,
    )
    from lfdkit.viz.robots import plot_pose_reach

    if not args.orientation_model:
        raise ValueError("--pose needs --orientation-model QUAT_MODEL (lfdkit fit quat-ds ...)")
    pos = lfdkit.load(args.model)
    ori = lfdkit.load(args.orientation_model)
    if not hasattr(pos, "velocity"):
        raise ValueError(f"{args.model}: a {type(pos).__name__} is not a first-order position DS (needs velocity)")
    robot = "wam7" if args.robot == "wam" else args.robot
    setup = arm_setup(robot)
    goal = _unit_quat(args.goal_orientation, "--goal-orientation") if args.goal_orientation else None
    policy = PosePolicy(pos, ori, scale=args.scale, orientation_scale=args.orientation_scale, goal_orientation=goal)
    target = _vec(args.target, "--target") if args.target else default_target(robot)
    q_goal, _ = inverse_kinematics(setup.reduced("position"), target, setup.q_home)
    x0 = _vec(args.start, "--start") if args.start else setup.reduced("position").kinematics(setup.q_home).position
    quat0 = _unit_quat(args.start_orientation, "--start-orientation") if args.start_orientation else policy.goal
    q0, pres, ares = pose_inverse_kinematics(setup.reduced("full"), x0, quat0, q_goal)
    if pres > 1e-3 or ares > 0.5:
        print(f"warning: start pose out of reach; starting {pres * 100:.1f} cm / {ares:.1f} deg from it")
    perts = _goal_moves(args.move_target, target)
    sim = ArmSimulation(setup)
    cdt = args.control_dt or 0.004
    r = run_reach(sim, policy, target, duration=args.duration, q0=q0, control_dt=cdt, refs=args.refs, perturbations=perts)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "run.npz", **{k: getattr(r, k) for k in ("t", "x", "xdot", "target", "v_ref", "a_ref", "j_ref", "q", "qdot",
                                                            "qddot", "qdot_ref", "qddot_ref", "q3_ref", "tau", "saturated",
                                                            "quat", "omega", "goal_quat")})
    ang = r.orientation_error_deg
    summary = {"model": args.model, "orientation_model": args.orientation_model, "robot": robot, "scale": args.scale,
               "orientation_scale": policy.c_rot, "refs": args.refs, "control_dt": cdt, "target": target.tolist(),
               "goal_orientation_wxyz": policy.goal.tolist(), "final_error_m": r.final_error,
               "final_orientation_error_deg": float(ang[-1]), "start_orientation_error_deg": float(ang[0]),
               "settle_time_s": settle_time(r), "peak_speed": r.peak_speed, "realtime_factor": r.realtime_factor,
               "ik_start_residual_m": pres, "ik_start_residual_deg": ares,
               "saturated_fraction": float(r.saturated.mean()), **r.joint_errors()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    plot_pose_reach(r, path=out / "reach.png", title=f"{robot} pose reach, {args.refs} references")
    print(f"final error {r.final_error * 100:.3f} cm, {ang[-1]:.3f} deg -> {out}")
    return 0


def cmd_sim_reach(args: argparse.Namespace) -> int:
    if getattr(args, "pose", False):
        return cmd_sim_pose(args)
    import lfdkit
    from lfdkit.core.perturbations import ForcePush
    from lfdkit.robots.arm import (
        ArmSimulation, DSPolicy, arm_setup, default_target, inverse_kinematics, policy_for, run_reach, settle_time,
    )
    from lfdkit.viz.robots import plot_reach

    model = lfdkit.load(args.model)
    setup = arm_setup(args.robot)
    task = setup.reduced()
    try:
        policy = policy_for(model, scale=args.scale)
    except ValueError as e:
        raise ValueError(f"{args.model}: {e}") from None
    att = policy.attractor if isinstance(policy, DSPolicy) else None
    if policy.n_dims != task.n_rows:
        raise ValueError(f"{args.model} is a {policy.n_dims}-D model; the robot's task space is {task.n_rows}-D (x, y, z)")
    target = _vec(args.target, "--target") if args.target else default_target(args.robot)
    if args.start:
        x0 = _vec(args.start, "--start")
    else:
        x0 = task.kinematics(setup.q_home).position
    q0, res = inverse_kinematics(task, x0, setup.q_home, max_iter=300)
    if res > 1e-3:
        print(f"warning: start {x0.tolist()} is out of reach; starting {res * 100:.1f} cm from it")
    perts = _goal_moves(args.move_target, target)
    perts += [ForcePush(*_timed(s, "--push")) for s in args.push]
    cdt = args.control_dt or (0.01 if args.robot.startswith("icub") else 1e-3)
    sim = ArmSimulation(setup)
    r = run_reach(sim, policy, target, duration=args.duration, q0=q0, control_dt=cdt, refs=args.refs, perturbations=perts)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "run.npz", **{k: getattr(r, k) for k in ("t", "x", "xdot", "target", "v_ref", "a_ref", "j_ref", "q", "qdot",
                                                            "qddot", "qdot_ref", "qddot_ref", "q3_ref", "tau", "saturated")})
    summary = {"model": args.model, "robot": args.robot, "scale": args.scale, "refs": args.refs, "target": target.tolist(),
               "final_target": r.target[-1].tolist(), "final_error_m": r.final_error, "settle_time_s": settle_time(r),
               "peak_speed": r.peak_speed, "realtime_factor": r.realtime_factor, "ik_start_residual_m": res,
               "saturated_fraction": float(r.saturated.mean()), **r.joint_errors()}
    if att is not None:
        summary["model_attractor"] = att.tolist()
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    plot_reach(r, path=str(out / "reach.png"), title=f"{args.robot}, {args.refs} references, scale {args.scale:g}")
    msg = f"final error {r.final_error * 100:.2f} cm, peak speed {r.peak_speed:.2f} m/s -> {out}"
    if args.gif:
        from lfdkit.viz.render import render_frames, save_gif

        frames, backend = render_frames(sim, r)
        save_gif(frames, out / "reach.gif")
        msg += f" (reach.gif via {backend})"
    print(msg)
    return 0
