"""``lfdkit bench tpgmm-mic``: minimal intervention control in the WAM's joint space (seed 002 §III-A).

On the synthetic peg-transport task (recordings 1-6 for training, 7-10 as the
test situations), a TP-GMM (K = 3 as in the seed) gives the flow tube
``N(x_hat_n, Sigma_hat_n)`` over ``[x, y, z, pan, tilt]`` of the peg.  The
reference is mapped to joint space by damped least-squares IK on the Barrett
WAM chain, and the task precision is pulled back through the task Jacobian,
``Q_q,n = J_n^T Sigma_hat_n^-1 J_n + reg I``.  A joint-space double integrator
then tracks the joint reference with

* finite-horizon LQR (eq. 5, zero final feedback), R = I,
* infinite-horizon LQR per step (eq. 6), R = I,
* the constant-gain baseline K^P = 100 I, damping ratio 1/sqrt(2).

Reported per controller: cumulated joint accelerations ``sum_n |qddot_n| dt``
and jerks ``sum_n |dqddot_n/dt| dt`` (means over the 4 situations and over
the generator seeds), the distance of the reproduction (forward kinematics of
the simulated joints) from the held-out recording, and its distances from the
frames at the task's key points (start in cone 1, exit from cone 1 and entry
into cone 2 measured from the cone axes, end in cone 2), next to the same
distances of the training recordings (their own spread).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

HELP = "TP-GMM minimal intervention control on the WAM: accelerations/jerks vs the constant-gain baseline"

CONTROLLER_NAMES = ("lqr-finite", "lqr-infinite", "pd")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--components", type=int, default=3, help="TP-GMM components K (default 3, as in the seed)")
    parser.add_argument("--seeds", default="0,1,2", help="generator seeds of the synthetic peg task (default 0,1,2)")
    parser.add_argument("--R", type=float, default=1.0, help="command weight R = r I (default 1)")
    parser.add_argument("--null-reg", type=float, default=1e-2, help="joint-space precision added on the diagonal")
    parser.add_argument("--plot", default=None, help="PNG: Fig. 4-style summary for the first seed")


def wam_peg_task_fn(chain):
    """``q -> (y (5,), J (5, 7))``: peg tip position and pan-tilt of the peg axis ``u = -z_tool``."""
    from lfdkit.control import pan_tilt_jacobian, skew
    from lfdkit.tpgmm.frames import pan_tilt_from_direction

    def fn(q):
        Ts = chain.link_transforms(q)
        T = Ts[-1]
        J = chain.jacobian(q)
        u = -T[:3, 2]
        y = np.concatenate([T[:3, 3], pan_tilt_from_direction(u)])
        Ju = -skew(u) @ J[3:]
        return y, np.vstack([J[:3], pan_tilt_jacobian(u) @ Ju])

    return fn


def _gains(controller, Qq, dt, R):
    from lfdkit.control import double_integrator, finite_horizon_lqr, infinite_horizon_gains, pd_gains, position_cost, split_gains

    T, n, _ = Qq.shape
    if controller == "pd":
        kp, kv = pd_gains(n)
        return np.broadcast_to(kp, (T, n, n)), np.broadcast_to(kv, (T, n, n))
    if controller == "lqr-infinite":
        return infinite_horizon_gains(Qq, R, dt)
    A, B = double_integrator(n, dt)
    return split_gains(finite_horizon_lqr(A, B, position_cost(Qq), R, check=False).K)


def _axis_distance(p, cone):
    a = cone.axis
    r = p - np.asarray(cone.position)
    return float(np.linalg.norm(r - (r @ a) * a))


def _key_distances(P, keys, c1, c2):
    """Distances (m) of positions P (N, 3) from the frames at the key points."""
    return {
        "start": float(np.linalg.norm(P[0] - np.asarray(c1.position))),
        "exit_axis": _axis_distance(P[keys["exit"]], c1),
        "entry_axis": _axis_distance(P[keys["entry"]], c2),
        "end": float(np.linalg.norm(P[-1] - np.asarray(c2.position))),
    }


def run_seed(seed: int, components: int, r: float, null_reg: float, keep: bool = False) -> dict:
    """One synthetic task: fit, reproduce the 4 test situations, track with the 3 controllers in joint space."""
    from lfdkit.control import precision_from_covariance, pullback_precision, simulate_tracking, track_task_reference
    from lfdkit.robots import wam
    from lfdkit.tpgmm import TPGMM, peg_transport_task

    task = peg_transport_task(rng=seed)
    model = TPGMM(components, rng=seed).fit(task.train)
    chain = wam()
    fn = wam_peg_task_fn(chain)
    dt = float(task.demos.dt)
    R = r * np.eye(chain.n_joints)
    q_guess = np.array([0.0, 0.9, 0.0, 1.8, 0.0, 0.45, 0.0])
    out = {c: {"acc": [], "jerk": [], "dist_demo": [], "keys": []} for c in CONTROLLER_NAMES}
    out["reference"] = {"dist_demo": [], "keys": []}
    spread = [
        _key_distances(task.demos[i].x[:, :3], task.meta["keys"][i], *task.meta["cones"][i]) for i in task.train_idx
    ]
    kept = []
    for i in task.test_idx:
        rep = model.reproduce(task.frames(i))
        demo = task.demos[i].x
        keys = task.meta["keys"][i]
        c1, c2 = task.meta["cones"][i]
        q_ref = track_task_reference(fn, rep.mean, q_guess, damping=1e-3, n_iter=4, null_gain=0.02)
        Qx = precision_from_covariance(rep.cov, 1e8, "reference covariance")
        J = np.stack([fn(q)[1] for q in q_ref])
        Qq = pullback_precision(J, Qx, null_reg)
        y_ref = np.stack([fn(q)[0] for q in q_ref])
        out["reference"]["dist_demo"].append(float(np.linalg.norm(y_ref[:, :3] - demo[:, :3], axis=1).mean()))
        out["reference"]["keys"].append(_key_distances(y_ref[:, :3], keys, c1, c2))
        for c in CONTROLLER_NAMES:
            KP, KV = _gains(c, Qq, dt, R)
            sim = simulate_tracking(q_ref, KP, KV, dt)
            u = sim.u
            out[c]["acc"].append(float(np.linalg.norm(u, axis=1).sum() * dt))
            out[c]["jerk"].append(float(np.linalg.norm(np.diff(u, axis=0) / dt, axis=1).sum() * dt))
            P = chain.forward_kinematics(sim.x[:-1])[:, :3, 3]
            out[c]["dist_demo"].append(float(np.linalg.norm(P - demo[:, :3], axis=1).mean()))
            out[c]["keys"].append(_key_distances(P, keys, c1, c2))
            if keep and i == task.test_idx[0]:
                kept.append((c, sim, KP))
    out["spread"] = spread
    out["n_components"] = model.n_components_
    if keep:
        out["_kept"] = (task, model, kept, dt)
    return out


def run(args: argparse.Namespace) -> dict:
    seeds = [int(s) for s in str(args.seeds).split(",") if s.strip()]
    if not seeds:
        raise ValueError("--seeds must list at least one integer")
    t0 = time.perf_counter()
    results = [run_seed(s, args.components, args.R, args.null_reg, keep=(k == 0 and bool(args.plot))) for k, s in enumerate(seeds)]
    agg = {c: {m: float(np.mean([v for r in results for v in r[c][m]])) for m in ("acc", "jerk")} for c in CONTROLLER_NAMES}
    rec = {
        "task": "synthetic peg transport (seed 002 §III set-up), test recordings 7-10",
        "seeds": seeds,
        "n_components": args.components,
        "R": args.R,
    }
    for kind in ("finite", "infinite"):
        c = f"lqr-{kind}"
        rec[f"acc_reduction_{kind}"] = 1.0 - agg[c]["acc"] / agg["pd"]["acc"]
        rec[f"jerk_reduction_{kind}"] = 1.0 - agg[c]["jerk"] / agg["pd"]["jerk"]
    key_names = ("start", "exit_axis", "entry_axis", "end")
    spread = {k: float(np.max([s[k] for r in results for s in r["spread"]])) for k in key_names}
    rec["demo_spread_m"] = spread
    rows = []
    for c in CONTROLLER_NAMES + ("reference",):
        keys = {k: float(np.mean([d[k] for r in results for d in r[c]["keys"]])) for k in key_names}
        worst = {k: float(np.max([d[k] for r in results for d in r[c]["keys"]])) for k in key_names}
        dist = float(np.mean([v for r in results for v in r[c]["dist_demo"]]))
        entry = {"dist_to_heldout_demo_m": dist, "key_distance_mean_m": keys, "key_distance_max_m": worst}
        if c != "reference":
            entry.update({"cum_acc": agg[c]["acc"], "cum_jerk": agg[c]["jerk"]})
            entry["within_demo_spread_fraction"] = float(
                np.mean([d[k] <= spread[k] for r in results for d in r[c]["keys"] for k in key_names])
            )
        rec[c] = entry
        rows.append((c, entry))
    rec["wall_s"] = time.perf_counter() - t0
    print(f"TP-GMM (K={args.components}) minimal intervention on the WAM, synthetic peg task, seeds {seeds}")
    print(f"{'controller':<13} {'cum acc':>9} {'cum jerk':>10} {'d(demo) mm':>11}  key distances mm (start/exit/entry/end, mean)")
    for c, e in rows:
        k = e["key_distance_mean_m"]
        acc = f"{e['cum_acc']:9.2f}" if "cum_acc" in e else " " * 9
        jerk = f"{e['cum_jerk']:10.1f}" if "cum_jerk" in e else " " * 10
        print(f"{c:<13} {acc} {jerk} {1e3 * e['dist_to_heldout_demo_m']:11.1f}  "
              + "/".join(f"{1e3 * k[n]:.1f}" for n in key_names))
    print("demo spread mm (max over training recordings): " + "/".join(f"{1e3 * spread[n]:.1f}" for n in key_names))
    for kind in ("finite", "infinite"):
        print(f"LQR {kind:>8}: accelerations {100 * rec[f'acc_reduction_{kind}']:.0f} % lower, "
              f"jerks {100 * rec[f'jerk_reduction_{kind}']:.0f} % lower (seed: 36/37 %, 55/49 %)")
    if args.plot:
        from lfdkit.viz.tpgmm import plot_mic_summary
        from lfdkit.viz import save_figure

        task, model, kept, dt = results[0]["_kept"]
        fig = plot_mic_summary(results[0], kept, dt)
        print(f"figure -> {save_figure(fig, args.plot)}")
    return rec
