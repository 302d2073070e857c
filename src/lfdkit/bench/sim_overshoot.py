"""Benchmark: overshoot of a scaled SEDS reach with velocity-only vs full references (SEDS-on-neoDavid thesis).

``lfdkit bench sim-overshoot [--scale 5] [--starts 0,3,6] [--robot wam] [--json FILE] [--plot DIR]``

Reproduces the scaled-reach result of the SEDS-on-neoDavid thesis.  A SEDS model trained on
``3D_Cshape_bottom.mat`` (that thesis's pre-processing), its
velocity scaled by ``--scale``, runs in closed loop on the simulated arm (1 kHz)
from the demonstrations' starts placed around :data:`lfdkit.robots.arm.WAM_TARGET`; the controller
gets (a) only the joint velocity reference (acceleration and jerk set to zero)
or (b) velocity + acceleration + jerk.  Reported per mode:
overshoot beyond the ideal (perfectly tracked) path in cm (largest axis, worst
start), peak end-effector speed (m/s), final error (cm), largest deviation from
the ideal path (cm), RMS joint velocity / acceleration tracking errors.
Published (the thesis): 10 cm and 1.43 m/s (velocity only), no overshoot and 1.63 m/s (all);
the record's ``"published"`` entry holds these figures.
"""

from __future__ import annotations

import argparse

import numpy as np

HELP = "scaled SEDS reach on the simulated arm: overshoot with velocity-only vs full references"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scale", type=float, default=5.0, help="speed factor of the SEDS model (default 5)")
    parser.add_argument("--starts", default="0,3,6", help="0-based demonstration indices used as starts (default 0,3,6)")
    parser.add_argument("--robot", default="wam", help="wam (default) or a D-H table path")
    parser.add_argument("--duration", type=float, default=2.5, help="simulated seconds per run (default 2.5)")
    parser.add_argument("--data", default=None, help="C-shape .mat file (default the shared 3D_Cshape_bottom.mat)")
    parser.add_argument("--plot", default=None, metavar="DIR", help="write figures into DIR")


def run(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    from lfdkit.bench.robot_fixtures import CSHAPE_PATH, cshape_seds, ideal_path, overshoot, path_deviation, place_reach
    from lfdkit.robots.arm import WAM_TARGET, ArmSimulation, DSPolicy, arm_setup, run_reach

    try:
        idx = [int(s) for s in str(args.starts).split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--starts must be comma-separated integers, got {args.starts!r}") from None
    model, demos = cshape_seds(args.data or CSHAPE_PATH)
    if any(i < 0 or i >= len(demos) for i in idx):
        raise ValueError(f"--starts must be in 0..{len(demos) - 1}, got {idx}")
    setup = arm_setup(args.robot)
    sim = ArmSimulation(setup)
    target = WAM_TARGET.copy()
    policy = DSPolicy(model, scale=args.scale)
    starts, q0s, ik_res = place_reach(setup, np.array([demos.demos[i].x[0] for i in idx]), target)
    vel = lambda x: policy.step(x, None, 0.0, 0.0, target, order=1)[0]  # noqa: E731
    rows, results = [], {"velocity": [], "full": []}
    for s, (x0, q0) in enumerate(tqdm(list(zip(starts, q0s)), desc="sim-overshoot starts")):
        ideal = ideal_path(vel, x0, target, duration=args.duration)
        for refs in ("velocity", "full"):
            r = run_reach(sim, policy, target, duration=args.duration, q0=q0, refs=refs)
            ov = overshoot(r.x, ideal, target)
            je = r.joint_errors()
            row = {
                "start": idx[s], "refs": refs, "overshoot_cm": float(ov.max() * 100), "overshoot_axes_cm": (ov * 100).tolist(),
                "peak_speed": r.peak_speed, "final_error_cm": r.final_error * 100,
                "path_deviation_cm": path_deviation(r.x, ideal) * 100, "qdot_rms": je["qdot_rms"],
                "qddot_rms": je["qddot_rms"], "saturated_fraction": float(r.saturated.mean()),
                "realtime_factor": r.realtime_factor, "ik_residual_m": float(ik_res[s]),
            }
            rows.append(row)
            results[refs].append(r)
            if args.plot:
                from lfdkit.viz.robots import plot_reach

                plot_reach(r, ideal=ideal, path=f"{args.plot}/sim_overshoot_start{idx[s]}_{refs}.png",
                           title=f"start {idx[s]}, {refs} references, scale {args.scale:g}")
    print(f"{'start':>5} {'refs':>9} {'overshoot cm':>12} {'peak m/s':>9} {'final cm':>9} {'path dev cm':>11} {'qdot rms':>9} {'qddot rms':>9}")
    for r in rows:
        print(f"{r['start']:>5} {r['refs']:>9} {r['overshoot_cm']:12.2f} {r['peak_speed']:9.2f} {r['final_error_cm']:9.3f} "
              f"{r['path_deviation_cm']:11.2f} {r['qdot_rms']:9.3f} {r['qddot_rms']:9.2f}")

    def worst(refs, key, fn=max):
        return float(fn(r[key] for r in rows if r["refs"] == refs))

    record = {
        "benchmark": "sim-overshoot",
        "robot": setup.name, "scale": args.scale, "starts": idx, "target": target.tolist(),
        "controller": {"Kv": setup.Kv.tolist(), "actuator_lag_s": setup.actuator_lag, "control_hz": 1000},
        "overshoot_cm_full": worst("full", "overshoot_cm"),
        "overshoot_cm_velocity": worst("velocity", "overshoot_cm"),
        "peak_speed_full": worst("full", "peak_speed"),
        "peak_speed_velocity": worst("velocity", "peak_speed"),
        "final_error_cm_full": worst("full", "final_error_cm"),
        "final_error_cm_velocity": worst("velocity", "final_error_cm"),
        "path_deviation_cm_full": worst("full", "path_deviation_cm"),
        "path_deviation_cm_velocity": worst("velocity", "path_deviation_cm"),
        "qdot_rms_full": float(np.mean([r["qdot_rms"] for r in rows if r["refs"] == "full"])),
        "qdot_rms_velocity": float(np.mean([r["qdot_rms"] for r in rows if r["refs"] == "velocity"])),
        "realtime_factor_min": worst("full", "realtime_factor", min),
        "published": {"overshoot_cm_velocity": 10.0, "overshoot_cm_full": 0.0, "peak_speed_velocity": 1.43, "peak_speed_full": 1.63},
        "runs": rows,
    }
    print(f"overshoot: velocity-only {record['overshoot_cm_velocity']:.2f} cm, full {record['overshoot_cm_full']:.2f} cm; "
          f"peak speed {record['peak_speed_velocity']:.2f} / {record['peak_speed_full']:.2f} m/s")
    return record
