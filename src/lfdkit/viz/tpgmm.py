"""TP-GMM figures (after Calinon et al. 2014, Figs. 2-4): reproductions with frames, temporary GMMs, flow tube, MIC effects.

Import from this module path (``lfdkit.viz.tpgmm``).  Figures are made without
pyplot (Agg canvas) like the rest of :mod:`lfdkit.viz`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.patches import Ellipse

from lfdkit.viz.figures import ellipse_geometry, new_figure

__all__ = ["plot_frames", "plot_flow_tube", "plot_tpgmm_reproductions", "plot_tpgmm_rollouts", "plot_mic_summary"]


def plot_frames(ax, frames, dims=(1, 2), scale: float = 0.05, color="k") -> None:
    """Draw each frame's origin and first two basis vectors (columns of A) projected on ``dims``."""
    A, b = frames.at(0)
    i, j = dims
    for p in range(frames.n_frames):
        o = b[p, [i, j]]
        ax.plot(*o, "o", color=color, ms=5)
        for col, ls in ((i, "-"), (j, "--")):
            v = A[p][[i, j], col]
            n = np.linalg.norm(v)
            if n > 0:
                ax.plot([o[0], o[0] + scale * v[0] / n], [o[1], o[1] + scale * v[1] / n], ls, color=color, lw=1.5)


def plot_flow_tube(ax, mean: np.ndarray, cov: np.ndarray, dims=(0, 1), every: int = 4, n_std: float = 1.0,
                   color="tab:red", alpha: float = 0.08) -> None:
    """The flow tube ``N(x_hat_n, Sigma_hat_n)`` as ellipses along the reference (eq. 3)."""
    i, j = dims
    for n in range(0, len(mean), max(1, every)):
        w, h, ang = ellipse_geometry(cov[n][np.ix_([i, j], [i, j])], n_std)
        ax.add_patch(Ellipse(mean[n, [i, j]], w, h, angle=ang, facecolor=color, edgecolor="none", alpha=alpha))
    ax.plot(mean[:, i], mean[:, j], color=color, lw=1.5)


def plot_tpgmm_rollouts(results: Sequence, demos=None, controller: str = "", frames_spec: str = "",
                        frame_names: Sequence[str] = (), units: str = "mm") -> Any:
    """``lfdkit rollout`` figure: demonstrations, flow tubes, executed motions and frames, with a legend.

    Parameters
    ----------
    results : sequence of (FrameSet, MICResult)
        One per situation (2-D position models).
    demos : DemoSet, optional
        Training demonstrations (grey).
    controller, frames_spec : str
        For the title.
    frame_names : sequence of str
        Frame labels (legend).
    units : str
        Length unit of the axes.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = new_figure(figsize=(7.0, 5.6))
    ax = fig.add_subplot(1, 1, 1)
    if demos is not None:
        for d in demos:
            ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=1.0, zorder=1)
    extent = max(float(np.ptp(np.vstack([r.x_ref for _, r in results]), axis=0).max()), 1e-9)
    frame_colors = ("tab:blue", "black", "tab:brown", "tab:cyan")
    for frames, res in results:
        plot_flow_tube(ax, res.x_ref, res.cov, (0, 1), every=2, n_std=2.0, alpha=0.05)
        x = res.x[0]
        ax.plot(x[:, 0], x[:, 1], color="tab:green", lw=1.2, zorder=4)
        ax.plot(*x[-1], "o", color="tab:green", ms=3, zorder=5)
        A, b = frames.at(0)
        for p in range(frames.n_frames):
            one = type(frames)(A[None, p : p + 1], b[None, p : p + 1])
            plot_frames(ax, one, (1, 2), scale=0.06 * extent, color=frame_colors[p % len(frame_colors)])
    handles = []
    if demos is not None:
        handles.append(Line2D([], [], color="0.6", lw=1.0, label="demonstrations"))
    handles += [
        Line2D([], [], color="tab:red", lw=1.5, label=r"reference $\hat x_n$"),
        Patch(facecolor="tab:red", alpha=0.25, label=r"flow tube ($\pm 2\sigma$ of $\hat\Sigma_n$)"),
        Line2D([], [], color="tab:green", lw=1.2, marker="o", ms=3, markevery=[-1], label=f"executed ({controller})"),
    ]
    names = tuple(frame_names) or tuple(f"frame {p + 1}" for p in range(results[0][0].n_frames))
    for p, nm in enumerate(names):
        handles.append(Line2D([], [], color=frame_colors[p % len(frame_colors)], marker="o", lw=1.5,
                              label=f"{nm} frame (axes: solid x, dashed y)"))
    ax.legend(handles=handles, fontsize=8, loc="best")
    ax.set_xlabel(f"x [{units}]")
    ax.set_ylabel(f"y [{units}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"TP-GMM reproductions: controller {controller}, frames {frames_spec} ({len(results)} situations)",
                 fontsize=10)
    return fig


def plot_tpgmm_reproductions(task, model, situations: Sequence[int], rollouts: dict | None = None,
                             dims=(0, 1), units: str = "m") -> Any:
    """Fig. 2/3: demonstrations (grey), reproductions with their flow tube and temporary GMM, and frames.

    Parameters
    ----------
    task : FrameTask
    model : TPGMM
    situations : sequence of int
        Recording indices whose frames are reproduced (one panel each).
    rollouts : dict, optional
        ``{situation: {controller: positions (T, d)}}`` tracked trajectories to overlay.
    dims : (int, int)
        Output dimensions to show (0, 1 = x, y).
    """
    n = len(situations)
    fig = new_figure(figsize=(4.0 * n, 4.0))
    axes = [fig.add_subplot(1, n, k + 1) for k in range(n)]
    colors = {"lqr-finite": "tab:green", "lqr-infinite": "tab:orange", "pd": "tab:purple"}
    for ax, i in zip(axes, situations):
        for k in task.train_idx:
            ax.plot(task.demos[k].x[:, dims[0]], task.demos[k].x[:, dims[1]], color="0.8", lw=1)
        ax.plot(task.demos[i].x[:, dims[0]], task.demos[i].x[:, dims[1]], color="0.3", lw=1.2, ls=":",
                label="recording")
        frames = task.frames(i)
        rep = model.reproduce(frames)
        for m, c in zip(rep.gmm_means[0], rep.gmm_covs[0]):
            w, h, ang = ellipse_geometry(c[np.ix_([dims[0] + 1, dims[1] + 1], [dims[0] + 1, dims[1] + 1])], 1.0)
            ax.add_patch(Ellipse(m[[dims[0] + 1, dims[1] + 1]], w, h, angle=ang, facecolor="tab:blue",
                                 edgecolor="tab:blue", alpha=0.2))
        plot_flow_tube(ax, rep.mean, rep.cov, dims)
        if rollouts and i in rollouts:
            for c, X in rollouts[i].items():
                ax.plot(X[:, dims[0]], X[:, dims[1]], color=colors.get(c, "k"), lw=1.2, label=c)
        plot_frames(ax, frames, (dims[0] + 1, dims[1] + 1))
        ax.set_title(f"situation {i + 1}")
        ax.set_xlabel(f"x{dims[0] + 1} [{units}]")
        ax.set_ylabel(f"x{dims[1] + 1} [{units}]")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("TP-GMM reproductions: flow tube (red), temporary GMM (blue), frames (black)")
    return fig


def plot_mic_summary(result: dict, kept: Sequence, dt: float) -> Any:
    """Fig. 4: cumulated joint accelerations and jerks per controller, and det(K^P) over time.

    Parameters
    ----------
    result : dict
        The output of :func:`lfdkit.bench.tpgmm_mic.run_seed` for one generator seed (lists ``acc``, ``jerk`` per controller).
    kept : sequence of (controller, TrackingResult, KP)
        The first test situation's runs.
    dt : float
    """
    fig = new_figure(figsize=(12.0, 3.6))
    names = [c for c, _, _ in kept]
    colors = {"lqr-finite": "tab:green", "lqr-infinite": "tab:orange", "pd": "tab:purple"}
    for k, (metric, label) in enumerate((("acc", "cumulated acceleration"), ("jerk", "cumulated jerk"))):
        ax = fig.add_subplot(1, 4, k + 1)
        vals = [result[c][metric] for c in names]
        ax.bar(range(len(names)), [np.mean(v) for v in vals], yerr=[np.std(v) for v in vals],
               color=[colors[c] for c in names])
        ax.set_xticks(range(len(names)), names, rotation=20, fontsize=8)
        ax.set_title(label, fontsize=9)
    ax = fig.add_subplot(1, 4, 3)
    for c, sim, _ in kept:
        ax.plot(np.arange(len(sim.u)) * dt, np.linalg.norm(sim.u, axis=1), color=colors[c], label=c, lw=1)
    ax.set_title("|joint acceleration|, situation 7", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 4, 4)
    for c, _, KP in kept:
        if c == "pd":
            continue
        det = np.linalg.det(np.asarray(KP))
        ax.semilogy(np.arange(len(det)) * dt, np.maximum(det, 1e-30), color=colors[c], label=c, lw=1)
    ax.set_title("det(K^P) (constant-gain: 1e14)", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
