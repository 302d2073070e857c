"""Command helpers for the CLI: ``lfdkit rollout`` of a TP-GMM and the TP-GMM part of ``make demo``.

They parse, print and write files; frames come from
:func:`lfdkit.tpgmm.frames_from_spec` and the tracking runs from
:meth:`lfdkit.tpgmm.TPGMM.rollout`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from lfdkit.tpgmm import CONTROLLERS, TPGMM, frames_from_spec, peg_transport_task

__all__ = ["rollout_command_tpgmm", "demo_tpgmm"]


def _training_demos(model):
    """The training demonstrations recorded in the model file (``None`` when unavailable)."""
    info = getattr(model, "training_data_", None) or {}
    if not info.get("data"):
        return None
    try:
        from lfdkit.datasets import load_demos

        return load_demos(info["data"], info.get("demos"), info.get("subsample") or 1)
    except Exception:  # the data may have moved: the figure is drawn without them
        return None


def rollout_command_tpgmm(model, frames_spec: str | None, controller: str | None, plot_path: str | None) -> int:
    """``lfdkit rollout MODEL --frames SPEC --controller C``: reproduce and track in each situation.

    Prints, per situation, the final distance of the executed motion to the
    last frame's origin and to the reference's end, the largest distance to the
    reference (mm, or the data's unit) and the fraction of steps inside the flow
    tube (Mahalanobis distance to ``N(x_hat_n, Sigma_hat_n)`` below 2), and the
    cumulated acceleration / jerk; writes a figure (demonstrations, flow tube,
    executed motions, frames) when ``plot_path`` is given.  The controllers use
    the unit-aware command weight ``R="auto"`` (see :mod:`lfdkit.tpgmm.mic`).
    """
    controller = controller or "lqr-finite"
    if controller not in CONTROLLERS:
        raise ValueError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    situations = frames_from_spec(model, frames_spec)
    results = []
    dt = float(np.median(np.diff(model.t_ref_)))
    demos = _training_demos(model)
    unit = (demos.units if demos is not None and demos.units else "") or "units"
    print(f"TP-GMM (K={model.n_components_}, {model.n_frames_} frames): {len(situations)} situations, "
          f"controller {controller}, dt={dt:g} s, frames {frames_spec or 'train'}")
    print(f"{'situation':>9} {'end-frame dist':>15} {'end-ref dist':>13} {'max |x-x_ref|':>14} "
          f"{'in tube':>8} {'cum acc':>10} {'cum jerk':>10}   ({unit})")
    for k, frames in enumerate(situations):
        res = model.rollout(frames, controller)
        x = res.x[0]
        end = frames.at(frames.n_steps - 1)[1][-1, 1:]
        dist = float(np.linalg.norm(x[-1] - end))
        dist_ref = float(np.linalg.norm(x[-1] - res.x_ref[-1]))
        err = x[:-1] - res.x_ref
        dev = float(np.linalg.norm(err, axis=1).max())
        maha = np.einsum("ni,nij,nj->n", err, np.linalg.inv(res.cov), err)
        inside = float(np.mean(maha < 4.0))
        acc = float(np.linalg.norm(res.u, axis=1).sum() * dt)
        jerk = float(np.linalg.norm(np.diff(res.u, axis=0) / dt, axis=1).sum() * dt)
        results.append((frames, res))
        print(f"{k + 1:>9} {dist:15.4g} {dist_ref:13.4g} {dev:14.4g} {100 * inside:7.0f}% {acc:10.4g} {jerk:10.4g}")
    if controller != "pd" and results[0][1].R is not None:
        print(f"command weight R = {results[0][1].R[0, 0]:.3g} I (auto: LQR stiffness 100 s^-2 at the tightest covariance)")
    if plot_path:
        from lfdkit.viz import save_figure
        from lfdkit.viz.tpgmm import plot_tpgmm_rollouts

        fig = plot_tpgmm_rollouts(results, demos=demos, controller=controller, frames_spec=frames_spec or "train",
                                  frame_names=model.frame_names_, units=unit)
        print(f"figure -> {save_figure(fig, plot_path)}")
    return 0


def demo_tpgmm(out_dir: str | Path) -> dict:
    """The TP-GMM part of ``make demo`` (a few seconds): synthetic peg transport, K = 3, 4 test situations.

    Fits on recordings 1-6, reproduces the 4 test situations, tracks them in
    task space with finite-horizon LQR and the constant-gain baseline, writes
    ``tpgmm-reproductions.png`` and ``tpgmm-model.npz`` and returns a summary.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    task = peg_transport_task(rng=0)
    model = TPGMM(n_components=3, rng=0).fit(task.train)
    fit_s = time.perf_counter() - t0
    rollouts, dists, acc = {}, [], {c: [] for c in ("lqr-finite", "pd")}
    dt = float(task.demos.dt)
    for i in task.test_idx:
        rollouts[i] = {}
        for c in acc:
            # R = I as in Calinon et al. 2014 (metres here): keeps the demo's recorded figures; R="auto" gives 77 % / 42 mm
            res = model.rollout(task.frames(i), c, R=1.0)
            rollouts[i][c] = res.x[0]
            acc[c].append(float(np.linalg.norm(res.u, axis=1).sum() * dt))
            if c == "lqr-finite":
                dists.append(float(np.linalg.norm(res.x[0, :-1, :3] - task.demos[i].x[:, :3], axis=1).mean()))
    from lfdkit.viz import save_figure
    from lfdkit.viz.tpgmm import plot_tpgmm_reproductions

    fig = plot_tpgmm_reproductions(task, model, task.test_idx, rollouts)
    path = save_figure(fig, out / "tpgmm-reproductions.png")
    model.save(out / "tpgmm-model.npz")
    summary = {
        "fit_s": fit_s,
        "figure": str(path),
        "task": "synthetic peg transport (after Calinon et al. 2014, Sec. III), test recordings 7-10",
        "dist_to_heldout_demo_m": float(np.mean(dists)),
        "task_space_acc_reduction_lqr_finite": 1.0 - float(np.mean(acc["lqr-finite"]) / np.mean(acc["pd"])),
    }
    (out / "tpgmm-summary.json").write_text(json.dumps(summary, indent=2))
    print(f"TP-GMM: fitted K=3 in {fit_s:.2f} s; mean distance to the held-out recordings "
          f"{1e3 * summary['dist_to_heldout_demo_m']:.0f} mm; task-space accelerations "
          f"{100 * summary['task_space_acc_reduction_lqr_finite']:.0f} % lower with finite-horizon LQR -> {path}")
    return summary
