"""Figures of ``lfdkit bench walk-learning`` (the learning loop of Chalodhorn et al. 2007, 2010 on several seeds).

Pyplot-free matplotlib figures (Agg canvas), as in :mod:`lfdkit.viz.figures`:
scale and gyro RMS per learning episode with the falls marked, the NARX
predictor's one-step gyro prediction against the measurement over a held-out
episode, the pushes (impulse against push time, survived or fell, for both
controllers) and the torso paths of the straight and the turning walk.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure

from lfdkit.viz.figures import new_figure, save_figure

__all__ = ["plot_learning_runs", "plot_gyro_prediction", "plot_pushes", "plot_torso_paths", "write_walk_learning_figures"]


def plot_learning_runs(groups: dict[str, dict[str, Sequence[dict]]]) -> Figure:
    """Scale (top) and gyro RMS (bottom) per learning episode, one column per group (title -> {label -> log rows}); falls as red crosses."""
    fig = new_figure((5.0 * max(1, len(groups)), 5.5))
    n = len(groups)
    for c, (title, runs) in enumerate(groups.items()):
        ax_s, ax_g = fig.add_subplot(2, n, c + 1), fig.add_subplot(2, n, n + c + 1)
        for k, (label, log) in enumerate(runs.items()):
            ep = np.array([e["episode"] for e in log])
            fell = np.array([bool(e["fell"]) for e in log])
            for ax, key in ((ax_s, "scale"), (ax_g, "gyro_rms")):
                y = np.array([e[key] for e in log], dtype=float)
                ax.plot(ep, y, "o-", ms=3, lw=1, color=f"C{k % 10}", label=label)
                if fell.any():
                    ax.plot(ep[fell], y[fell], "x", ms=8, mew=2, color="tab:red")
        ax_s.set_title(title, fontsize=9)
        ax_s.set_ylabel("scale (x = fell)")
        ax_s.legend(fontsize=7)
        ax_g.set_ylabel("gyro RMS [rad/s]")
        ax_g.set_xlabel("learning episode")
    fig.tight_layout()
    return fig


def plot_gyro_prediction(measured: np.ndarray, predicted: np.ndarray, dt: float, title: str = "") -> Figure:
    """Measured vs one-step predicted gyro (T, 3), one panel per axis, with both RMS errors (NARX and persistence)."""
    measured, predicted = np.asarray(measured, float), np.asarray(predicted, float)
    fig = new_figure((7.5, 6.0))
    t = np.arange(len(measured)) * dt
    for k, axis in enumerate("xyz"):
        ax = fig.add_subplot(3, 1, k + 1)
        e_model = float(np.sqrt(np.mean((predicted[:, k] - measured[:, k]) ** 2)))
        e_pers = float(np.sqrt(np.mean(np.diff(measured[:, k]) ** 2))) if len(measured) > 1 else float("nan")
        ax.plot(t, measured[:, k], lw=1.0, color="0.2", label="measured")
        ax.plot(t, predicted[:, k], lw=0.8, color="tab:orange", label=f"NARX one-step (RMS err {e_model:.3f}; persistence {e_pers:.3f})")
        ax.set_ylabel(f"w_{axis} [rad/s]")
        ax.legend(fontsize=7, loc="upper right")
        if k == 0 and title:
            ax.set_title(title, fontsize=9)
    ax.set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def plot_pushes(reports: dict[str, dict]) -> Figure:
    """Signed push impulse (+ = to the robot's left) against push time for each controller (label -> ``PushReport.to_dict()``): circles survived, crosses fell."""
    fig = new_figure((7.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    for k, (label, rep) in enumerate(reports.items()):
        trials = rep.get("pushes", [])
        t = np.array([tr["t"] for tr in trials], dtype=float)
        j = np.array([tr["impulse"] * tr["direction"] for tr in trials], dtype=float)
        ok = np.array([bool(tr["survived"]) for tr in trials])
        color = f"C{k % 10}"
        off = 0.02 * k * (np.ptp(t) if len(t) > 1 else 1.0)
        frac = float(ok.mean()) if len(ok) else float("nan")
        ax.plot(t[ok] + off, j[ok], "o", mfc="none", color=color, label=f"{label}: survived ({frac:.0%})")
        ax.plot(t[~ok] + off, j[~ok], "x", color=color, label=f"{label}: fell")
    ax.set_xlabel("push time [s]")
    ax.set_ylabel("lateral impulse [N s] (+ = to the left)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_torso_paths(paths: dict[str, np.ndarray]) -> Figure:
    """Planar torso paths (label -> (T, 2) in metres), start marked by a dot, equal axes."""
    fig = new_figure((6.5, 5.5))
    ax = fig.add_subplot(1, 1, 1)
    for k, (label, xy) in enumerate(paths.items()):
        xy = np.asarray(xy, float)
        ax.plot(xy[:, 0], xy[:, 1], "-", lw=1.2, color=f"C{k % 10}", label=label)
        ax.plot(xy[0, 0], xy[0, 1], "o", ms=4, color=f"C{k % 10}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (starting heading)")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def write_walk_learning_figures(records: Sequence[dict], plots: Sequence[dict], out: str | Path) -> list[Path]:
    """Write the bench's PNG figures into folder ``out``; returns the paths.

    Parameters
    ----------
    records : sequence of dict
        The per-seed JSON records (``seed``, ``narx_error_ratio``, ...).
    plots : sequence of dict
        The per-seed plot data of :func:`lfdkit.bench.walk_learning.run_seed`
        (``log_literal``, ``log_balanced``, ``gyro_measured``, ``gyro_predicted``,
        ``control_dt``, ``walk_xy_learned``, ``walk_xy_unoptimised``,
        ``turn_xy_learned``, optionally ``pushes``).
    out : str or Path
    """
    out = Path(out)
    written = []
    groups: dict[str, Any] = {
        f"literal pipeline ({records[0].get('literal_preset', 'literal')})": {f"seed {r['seed']}": p["log_literal"] for r, p in zip(records, plots)},
        "balanced pipeline": {f"seed {r['seed']}": p["log_balanced"] for r, p in zip(records, plots)},
    }
    written.append(save_figure(plot_learning_runs(groups), out / "learning.png"))
    r0, p0 = records[0], plots[0]
    title = (f"held-out episode, balanced walk at scale 1.0, seed {r0['seed']}: gyro over {1000 * p0['control_dt']:.0f} ms windows "
             f"(NARX / persistence = {r0['narx_error_ratio']:.2f})")
    written.append(save_figure(plot_gyro_prediction(p0["gyro_measured"], p0["gyro_predicted"], p0["control_dt"], title), out / "gyro_prediction.png"))
    if p0.get("pushes"):
        written.append(save_figure(plot_pushes(p0["pushes"]), out / "pushes.png"))
    paths = {}
    for r, p in zip(records, plots):
        paths[f"walk learned, seed {r['seed']}{' (fell)' if r.get('learned_fell') else ''}"] = p["walk_xy_learned"]
        paths[f"turn learned, seed {r['seed']}{' (fell)' if r.get('turn_fell') else ''}"] = p["turn_xy_learned"]
    paths[f"walk unoptimised{' (fell)' if r0.get('unoptimised_fell') else ''}"] = p0["walk_xy_unoptimised"]
    written.append(save_figure(plot_torso_paths(paths), out / "paths.png"))
    return written
