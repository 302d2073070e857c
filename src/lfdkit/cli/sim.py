"""``lfdkit sim reach``: run a saved policy in closed loop on a simulated arm.

``lfdkit sim reach --model MODEL --robot icub-right|icub-left|wam|PATH --scale S --refs velocity|full
[--target X,Y,Z] [--start X,Y,Z] [--move-target T:DX,DY,DZ]... [--push T:FX,FY,FZ]... [--duration S]
[--control-dt S] [--gif] --out DIR``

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
    r.add_argument("--start", default=None, help="start X,Y,Z (default: target + the model's first demo start, or home)")
    r.add_argument("--move-target", action="append", default=[], metavar="T:DX,DY,DZ", help="move the target at time T")
    r.add_argument("--push", action="append", default=[], metavar="T:FX,FY,FZ", help="push the tool for 0.1 s at T")
    r.add_argument("--duration", type=float, default=4.0, help="simulated seconds (default 4)")
    r.add_argument("--control-dt", type=float, default=None, help="control period in s (default 0.001; 0.01 on the iCub)")
    r.add_argument("--gif", action="store_true", help="also write reach.gif")
    r.add_argument("--out", required=True, metavar="DIR")
    r.set_defaults(func=cmd_sim_reach)
    return p


def cmd_sim_reach(args: argparse.Namespace) -> int:
    import lfdkit
    from lfdkit.bench.sim_icub import ICUB_OBJECT
    from lfdkit.robots.experiments import WAM_TARGET
    from lfdkit.robots.sim import (
        AccelerationPolicy, ArmSimulation, DSPolicy, MoveTarget, Push, arm_setup, inverse_kinematics, run_reach, settle_time,
    )
    from lfdkit.viz.robots import plot_reach

    model = lfdkit.load(args.model)
    setup = arm_setup(args.robot)
    task = setup.reduced()
    if hasattr(model, "acceleration") and hasattr(model, "goal_for"):
        policy = AccelerationPolicy(model, int(model.n_dims_), time_scale=args.scale)
        att = None
    elif hasattr(model, "velocity"):
        policy = DSPolicy(model, scale=args.scale)
        att = policy.attractor
    else:
        raise ValueError(f"{args.model}: a {type(model).__name__} is not a policy lfdkit can run (needs velocity or acceleration)")
    if policy.n_dims != task.n_rows:
        raise ValueError(f"{args.model} is a {policy.n_dims}-D model; the robot's task space is {task.n_rows}-D (x, y, z)")
    default_target = ICUB_OBJECT if args.robot.startswith("icub") else WAM_TARGET
    target = _vec(args.target, "--target") if args.target else default_target.copy()
    if args.start:
        x0 = _vec(args.start, "--start")
    else:
        x0 = task.kinematics(setup.q_home).position
    q0, res = inverse_kinematics(task, x0, setup.q_home, max_iter=300)
    if res > 1e-3:
        print(f"warning: start {x0.tolist()} is out of reach; starting {res * 100:.1f} cm from it")
    perts = [MoveTarget(*_timed(s, "--move-target")) for s in args.move_target]
    perts += [Push(*_timed(s, "--push")) for s in args.push]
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
        from lfdkit.robots.render import render_frames, save_gif

        frames, backend = render_frames(sim, r)
        save_gif(frames, out / "reach.gif")
        msg += f" (reach.gif via {backend})"
    print(msg)
    return 0
