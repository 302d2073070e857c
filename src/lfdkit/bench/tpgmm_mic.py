"""``lfdkit bench tpgmm-mic``: minimal intervention control in the WAM's joint space (Calinon et al. 2014, Sec. III-A).

On the synthetic peg-transport task (recordings 1-6 for training, 7-10 as the
test situations; metres and radians, as in Calinon et al. 2014), a TP-GMM gives the flow
tube ``N(x_hat_n, Sigma_hat_n)`` over ``[x, y, z, pan, tilt]`` of the peg.  The
reference is mapped to joint space by damped least-squares IK on the Barrett
WAM chain (damped pseudo-inverse, :func:`lfdkit.control.track_task_reference`),
and the task precision is pulled back through the task Jacobian,
``Q_q,n = J_n^T Sigma_hat_n^-1 J_n + reg I``.  A joint-space double integrator
then tracks the joint reference state ``[q_hat; qdot_hat]`` (``qdot_hat`` by
central differences of ``q_hat``) with

* finite-horizon LQR (eq. 5, zero final feedback) and its exact feed-forward, R = r I,
* infinite-horizon LQR per step (eq. 6, error coordinates) with a 10-step preview of Q_n and the
  reference closed by the ARE value (:func:`lfdkit.control.infinite_horizon.infinite_horizon_preview`), R = r I,
* the constant-gain baseline K^P = 100 I, damping ratio 1/sqrt(2),

all as :func:`lfdkit.control.tracking_law`; ``--reference position`` gives
eq. (4) read literally (no reference velocity, no feed-forward).

**Command weight.**  Calinon et al. 2014 keep the structure ``R = r I`` and set
``r = 1`` (rad/s^2 units).  Here ``r = 0.1`` by default: the continuous-time
limit ``K^P = (Q / r)^(1/2)`` makes the LQR as stiff as the baseline's 100
where the joint-space precision is ``1e3`` (``1e4`` with ``r = 1``), so the
LQRs follow the sharp corner from cone 1's exit into cone 2, where the flow
tube is widest, closely enough.  With ``r = 1`` both LQRs cut that corner:
on generator seeds 3-7 only 92 % (finite) and 90 % (infinite) of the
key-point checks fell inside the recordings' spread (max exit 12.0 mm vs a
spread of 8.2 mm, max entry 18.4 mm), although the reference itself (IK of
the TP-GMM mean; its forward kinematics matched the task reference to
better than 0.01 mm in the situations checked) always passes.  ``r`` was chosen on
generator seeds 8-10 only, by a fixed rule: the largest value of the grid
{1, 0.3, 0.1, 0.03, 0.01} for which every key-point maximum of both LQRs, in
the test and the training situations, stays below 0.8 times the recordings'
spread (seeds 8-10: r = 0.3 reached 0.92 of the spread at cone 2's entry,
r = 0.1 reached 0.69).  The stiffness-matched rule
(:func:`lfdkit.control.problem.stiffness_matched_R`, stiffness 100 at the
tightest precision) gives ``r`` = 150-350 here: far softer than ``r = 1``,
so no use against corner cutting; it is not used.

Reported per controller (means over the 4 test situations and the generator
seeds):

* cumulated joint acceleration ``sum_n ||qddot_n|| dt`` and jerk
  ``sum_n ||(qddot_{n+1} - qddot_n) / dt|| dt`` of the commanded accelerations
  (:func:`lfdkit.control.cumulated_acceleration_jerk`);
* frame-passing distances of the executed peg path (forward kinematics of the
  simulated joints), all geometric (independent of timing): ``start`` = first
  point to cone 1's origin, ``exit`` = closest approach of the path to cone 1's
  exit point ``p_1 + l a_1`` (``l`` = the generator's exit length, on the cone
  axis), ``entry`` = the same for cone 2, ``end`` = last point to cone 2's origin;
  next to the same distances of the recordings themselves (their own spread);
* the mean distance to the held-out recording (time-indexed).

The TP-GMM gets a covariance floor after EM, with standard deviation
``frame_floor * r^2`` at distance ``r`` from each frame (``--frame-floor 1`` /m,
``--floor-power 2``; :func:`lfdkit.tpgmm.distance_covariance_floor`): the training
recordings never move cone 1, so without it cone 1's frame is falsely precise
near cone 2 and, in test situation 9 (both cones moved), pulls the reference
up to 8 cm off cone 2's entry.  The value was chosen on generator seeds 3-7,
not on the reported seeds 0-2; ``--frame-floor 0`` gives the plain model.

The same distances are also reported for the training situations (the model
must pass the frames there at least as well as the recordings do).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

HELP = "TP-GMM minimal intervention control on the WAM: accelerations/jerks vs the constant-gain baseline"

CONTROLLER_NAMES = ("lqr-finite", "lqr-infinite", "pd")
KEY_NAMES = ("start", "exit", "entry", "end")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--components", type=int, default=7,
                        help="TP-GMM components K (default 7; the K = 3 of Calinon et al. 2014 cannot represent the rest phases "
                             "of the synthetic recordings, see the report)")
    parser.add_argument("--seeds", default="0,1,2", help="generator seeds of the synthetic peg task (default 0,1,2)")
    parser.add_argument("--R", type=float, default=0.1,
                        help="command weight R = r I in rad/s^2 units (default 0.1, chosen on generator seeds 8-10, "
                             "see the module doc; the r = 1 of Calinon et al. 2014 cuts the corner into cone 2 on seeds 3-7)")
    parser.add_argument("--null-reg", type=float, default=0.1,
                        help="joint-space precision added on the diagonal (default 0.1; 0.01 lets the LQRs drift "
                             "in the WAM's null space, ending up to 15 mm off cone 2's origin; measured with R = 1)")
    parser.add_argument("--reference", choices=("velocity", "position"), default="velocity",
                        help="track [q_hat; qdot_hat] with feed-forward (default) or eq. (4) literally")
    parser.add_argument("--cone1-turn", type=float, default=0.25,
                        help="pan/tilt range (rad) of cone 1's moves in recordings 9-10 (default 0.25)")
    parser.add_argument("--frame-floor", type=float, default=1.0,
                        help="covariance floor of the cone frames, added after EM: standard deviation "
                             "frame_floor * r^floor_power at distance r (m) from each frame (TPGMM distance_floor; "
                             "default 1 /m with power 2, chosen on generator seeds 3-7, not on the reported seeds; "
                             "0: none)")
    parser.add_argument("--floor-power", type=float, default=2.0,
                        help="power of the distance in the floor's standard deviation (default 2; 1: a fixed "
                             "angular uncertainty of frame_floor rad)")
    parser.add_argument("--preview", type=int, default=10,
                        help="steps of preview of Q_n and the reference for --infinite-feedforward preview "
                             "(default 10 = 0.25 s)")
    parser.add_argument("--infinite-feedforward", choices=("preview", "none", "acceleration"), default="preview",
                        help="feed-forward of the infinite-horizon LQR: preview (default; eq. 5 over a --preview window closed "
                             "by the ARE value of eq. 6, lfdkit.control.infinite_horizon_preview), none (pure error "
                             "feedback; trails the reference, misses cone 2's entry by up to 24 mm), "
                             "module doc describes) or the reference acceleration (central differences of the "
                             "reference velocity; removes the lag but roughly doubles the commands: measured on "
                             "seeds 3-7 with R = 1, accelerations only 3-8 %% below the baseline and jerks 22-29 %% above it)")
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


def run_seed(
    seed: int,
    components: int,
    r: float,
    null_reg: float,
    reference: str = "velocity",
    cone1_turn: float = 0.25,
    keep: bool = False,
    situations: str = "test",
    frame_floor: float = 0.0,
    floor_power: float = 1.0,
    infinite_ff: str = "none",
    preview: int = 10,
) -> dict:
    """One synthetic task: fit, reproduce the situations, track with the 3 controllers in joint space."""
    from lfdkit.control import (
        cumulated_acceleration_jerk,
        precision_from_covariance,
        pullback_precision,
        reference_velocity,
        simulate_law,
        track_task_reference,
        tracking_law,
    )
    from lfdkit.robots import wam
    from lfdkit.tpgmm import TPGMM, frame_passing_distances, peg_transport_task

    exit_length = 0.08
    task = peg_transport_task(rng=seed, exit_length=exit_length, cone1_turn=cone1_turn)
    model = TPGMM(n_components=components, rng=seed, distance_floor=frame_floor, floor_dims=(1, 2, 3),
                  floor_power=floor_power).fit(task.train)
    chain = wam()
    fn = wam_peg_task_fn(chain)
    dt = float(task.demos.dt)
    R = r * np.eye(chain.n_joints)
    q_guess = np.array([0.0, 0.9, 0.0, 1.8, 0.0, 0.45, 0.0])
    idx = task.test_idx if situations == "test" else task.train_idx
    out = {c: {"acc": [], "jerk": [], "dist_demo": [], "keys": []} for c in CONTROLLER_NAMES}
    out["reference"] = {"dist_demo": [], "keys": []}
    out["spread"] = [frame_passing_distances(task.demos[i].x[:, :3], *task.meta["cones"][i], exit_length)
                     for i in task.train_idx]
    kept = []
    for i in idx:
        rep = model.reproduce(task.frames(i))
        demo = task.demos[i].x
        c1, c2 = task.meta["cones"][i]
        q_ref = track_task_reference(fn, rep.mean, q_guess, damping=1e-3, n_iter=4, null_gain=0.02)
        Qx = precision_from_covariance(rep.cov, 1e8, "reference covariance")
        J = np.stack([fn(q)[1] for q in q_ref])
        Qq = pullback_precision(J, Qx, null_reg)
        y_ref = np.stack([fn(q)[0] for q in q_ref])
        out["reference"]["dist_demo"].append(float(np.linalg.norm(y_ref[:, :3] - demo[:, :3], axis=1).mean()))
        out["reference"]["keys"].append(frame_passing_distances(y_ref[:, :3], c1, c2, exit_length))
        for c in CONTROLLER_NAMES:
            law = tracking_law(q_ref, dt, Q=None if c == "pd" else Qq, controller=c, R=R, reference=reference)
            if c == "lqr-infinite" and infinite_ff == "acceleration" and reference == "velocity":
                law = replace(law, u_ff=reference_velocity(law.xdot_ref, dt))  # xddot_hat, cf. the module doc
            elif c == "lqr-infinite" and infinite_ff == "preview" and reference == "velocity":
                from lfdkit.control import infinite_horizon_preview

                KP, KV, uff = infinite_horizon_preview(Qq, R, dt, law.x_ref, law.xdot_ref, preview)
                law = replace(law, KP=KP, KV=KV, u_ff=uff)
            sim = simulate_law(law, dt)
            acc, jerk = cumulated_acceleration_jerk(sim.u, dt)
            out[c]["acc"].append(acc)
            out[c]["jerk"].append(jerk)
            P = chain.forward_kinematics(sim.x[:-1])[:, :3, 3]
            out[c]["dist_demo"].append(float(np.linalg.norm(P - demo[:, :3], axis=1).mean()))
            out[c]["keys"].append(frame_passing_distances(P, c1, c2, exit_length))
            if keep and i == idx[0]:
                kept.append((c, sim, law.KP))
    out["n_components"] = model.n_components_
    if keep:
        out["_kept"] = (task, model, kept, dt)
    return out


def _summary(results: list[dict]) -> dict:
    agg = {c: {m: float(np.mean([v for r in results for v in r[c][m]])) for m in ("acc", "jerk")} for c in CONTROLLER_NAMES}
    spread = {k: float(np.max([s[k] for r in results for s in r["spread"]])) for k in KEY_NAMES}
    rec = {"demo_spread_m": spread}
    for kind in ("finite", "infinite"):
        c = f"lqr-{kind}"
        rec[f"acc_reduction_{kind}"] = 1.0 - agg[c]["acc"] / agg["pd"]["acc"]
        rec[f"jerk_reduction_{kind}"] = 1.0 - agg[c]["jerk"] / agg["pd"]["jerk"]
    for c in CONTROLLER_NAMES + ("reference",):
        keys = {k: float(np.mean([d[k] for r in results for d in r[c]["keys"]])) for k in KEY_NAMES}
        worst = {k: float(np.max([d[k] for r in results for d in r[c]["keys"]])) for k in KEY_NAMES}
        entry = {
            "dist_to_heldout_demo_m": float(np.mean([v for r in results for v in r[c]["dist_demo"]])),
            "key_distance_mean_m": keys,
            "key_distance_max_m": worst,
            "within_demo_spread_fraction": float(
                np.mean([d[k] <= spread[k] for r in results for d in r[c]["keys"] for k in KEY_NAMES])
            ),
        }
        if c != "reference":
            entry.update({"cum_acc": agg[c]["acc"], "cum_jerk": agg[c]["jerk"]})
        rec[c] = entry
    return rec


def _print_table(title: str, rec: dict) -> None:
    print(title)
    print(f"{'controller':<13} {'cum acc':>9} {'cum jerk':>10} {'d(demo) mm':>11}  "
          "frame distances mm, mean (start/exit/entry/end) | max | within spread")
    for c in CONTROLLER_NAMES + ("reference",):
        e = rec[c]
        k, w = e["key_distance_mean_m"], e["key_distance_max_m"]
        acc = f"{e['cum_acc']:9.2f}" if "cum_acc" in e else " " * 9
        jerk = f"{e['cum_jerk']:10.1f}" if "cum_jerk" in e else " " * 10
        print(f"{c:<13} {acc} {jerk} {1e3 * e['dist_to_heldout_demo_m']:11.1f}  "
              + "/".join(f"{1e3 * k[n]:.1f}" for n in KEY_NAMES) + " | "
              + "/".join(f"{1e3 * w[n]:.1f}" for n in KEY_NAMES)
              + f" | {100 * e['within_demo_spread_fraction']:.0f} %")
    sp = rec["demo_spread_m"]
    print("recordings' own spread mm (max over training recordings): " + "/".join(f"{1e3 * sp[n]:.1f}" for n in KEY_NAMES))
    for kind in ("finite", "infinite"):
        print(f"LQR {kind:>8}: accelerations {100 * rec[f'acc_reduction_{kind}']:.0f} % lower, "
              f"jerks {100 * rec[f'jerk_reduction_{kind}']:.0f} % lower (Calinon et al. 2014: 36/37 %, 55/49 %)")


def run(args: argparse.Namespace) -> dict:
    seeds = [int(s) for s in str(args.seeds).split(",") if s.strip()]
    if not seeds:
        raise ValueError("--seeds must list at least one integer")
    if not args.R > 0:
        raise ValueError(f"--R must be positive, got {args.R}")
    t0 = time.perf_counter()
    common = (args.components, args.R, args.null_reg, args.reference, args.cone1_turn)
    floor = float(args.frame_floor)
    if not floor >= 0.0:
        raise ValueError(f"--frame-floor must be >= 0 rad, got {args.frame_floor}")
    opts = {"frame_floor": floor, "floor_power": args.floor_power, "infinite_ff": args.infinite_feedforward,
            "preview": args.preview}
    results = [run_seed(s, *common, keep=(k == 0 and bool(args.plot)), **opts) for k, s in enumerate(seeds)]
    train = [run_seed(s, *common, situations="train", **opts) for s in seeds]
    rec = {
        "task": "synthetic peg transport (set-up of Calinon et al. 2014, Sec. III), test recordings 7-10; metres, radians",
        "seeds": seeds,
        "n_components": args.components,
        "R": args.R,
        "reference": args.reference,
        "cone1_turn": args.cone1_turn,
        "frame_floor_rad": floor,
        "infinite_feedforward": args.infinite_feedforward,
        "preview_steps": args.preview,
        "null_reg": args.null_reg,
        "distances": "geometric frame passing: start/end to the cone origins, exit/entry = closest approach "
                     "to the point exit_length along each cone axis",
    }
    rec.update(_summary(results))
    rec["training_situations"] = _summary(train)
    rec["wall_s"] = time.perf_counter() - t0
    _print_table(f"TP-GMM (K={args.components}) minimal intervention on the WAM, synthetic peg task, seeds {seeds}, "
                 f"R = {args.R:g} I, reference = {args.reference}: TEST situations 7-10", rec)
    tr = rec["training_situations"]
    print("training situations 1-6: frame distances mm, max (start/exit/entry/end): "
          + "; ".join(f"{c} " + "/".join(f"{1e3 * tr[c]['key_distance_max_m'][n]:.1f}" for n in KEY_NAMES)
                      for c in CONTROLLER_NAMES))
    if args.plot:
        from lfdkit.viz import save_figure
        from lfdkit.viz.tpgmm import plot_mic_summary

        task, model, kept, dt = results[0]["_kept"]
        fig = plot_mic_summary(results[0], kept, dt)
        print(f"figure -> {save_figure(fig, args.plot)}")
    return rec
