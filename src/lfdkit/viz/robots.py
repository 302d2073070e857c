"""Figures of simulated arm runs: end-effector path and the Cartesian / joint signals (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.viz.figures import new_figure, save_figure

__all__ = ["plot_reach", "plot_arm_frames", "plot_pose_reach"]


def plot_reach(result: Any, ideal: np.ndarray | None = None, path: str | None = None, title: str = ""):
    """Path in 3-D (with the ideal path and the target) and speed, |acc|, |jerk| refs, joint errors over time.

    Parameters
    ----------
    result : lfdkit.robots.arm.SimResult
    ideal : ndarray (T, 3), optional
        Perfectly tracked path.
    path : str, optional
        PNG to write (the figure is returned either way).
    """
    fig = new_figure(figsize=(12.0, 7.0))
    ax = fig.add_subplot(2, 3, (1, 4), projection="3d")
    x = result.x
    ax.plot(*x.T, color="C0", label="executed")
    if ideal is not None:
        ax.plot(*ideal.T, color="0.5", ls="--", label="ideal (perfect tracking)")
    ax.scatter(*result.target[-1], color="C2", s=40, label="target")
    ax.scatter(*x[0], color="k", s=15, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    ax.set_title(title or f"{result.refs} references")
    t = result.t
    a1 = fig.add_subplot(2, 3, 2)
    a1.plot(t, np.linalg.norm(result.xdot, axis=1), label="|xdot| measured")
    a1.plot(t, np.linalg.norm(result.v_ref, axis=1), ls="--", label="|xdot_d| reference")
    a1.set_ylabel("speed [m/s]")
    a1.legend(fontsize=7)
    a2 = fig.add_subplot(2, 3, 3)
    a2.plot(t, np.linalg.norm(result.x - result.target, axis=1))
    a2.set_ylabel("distance to target [m]")
    a3 = fig.add_subplot(2, 3, 5)
    a3.plot(t, np.linalg.norm(result.a_ref, axis=1), label="|xddot_d|")
    a3.plot(t, np.linalg.norm(result.j_ref, axis=1) / 10.0, label="|x3_d| / 10")
    a3.set_xlabel("t [s]")
    a3.set_ylabel("Cartesian refs")
    a3.legend(fontsize=7)
    a4 = fig.add_subplot(2, 3, 6)
    a4.plot(t, result.qdot_ref - result.qdot)
    a4.set_xlabel("t [s]")
    a4.set_ylabel("joint velocity error [rad/s]")
    fig.tight_layout()
    if path:
        save_figure(fig, path)
    return fig


def plot_arm_frames(points: np.ndarray, target: np.ndarray | None = None, ax=None, color: str = "C0", alpha: float = 1.0):
    """Draw one arm configuration as a polyline of joint positions ``points (k, 3)`` on a 3-D axis."""
    if ax is None:
        fig = new_figure(figsize=(5.0, 5.0))
        ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.plot(*np.asarray(points).T, "-o", color=color, alpha=alpha, ms=3)
    if target is not None:
        ax.scatter(*target, color="C2", s=30)
    return ax.figure


def plot_pose_reach(result: Any, path: str | Path | None = None, title: str = ""):
    """Figure of a full-pose run: 3-D tool path, position error and orientation error (deg) over time.

    Parameters
    ----------
    result : lfdkit.robots.arm.SimResult
        Of a pose run (``result.quat`` set).
    path : str or Path, optional
        PNG to write (the figure is returned either way).
    """
    ang = result.orientation_error_deg
    if ang is None:
        raise ValueError("plot_pose_reach needs a pose run (SimResult.quat is None: use a PosePolicy)")
    fig = new_figure((12.0, 4.0))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(*result.x.T, color="C0", label="tool path")
    ax.scatter(*result.target[-1], color="C2", s=40, label="target")
    ax.scatter(*result.x[0], color="k", s=15, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    ax.set_title(title or "pose reach", fontsize=9)
    t = result.t
    a1 = fig.add_subplot(1, 3, 2)
    a1.semilogy(t, np.maximum(np.linalg.norm(result.x - result.target, axis=1) * 100, 1e-4))
    a1.axhline(1.0, color="0.6", ls="--", lw=0.8, label="1 cm")
    a1.set_xlabel("t [s]")
    a1.set_ylabel("position error [cm]")
    a1.legend(fontsize=7)
    a2 = fig.add_subplot(1, 3, 3)
    a2.semilogy(t, np.maximum(ang, 1e-4))
    a2.axhline(2.0, color="0.6", ls="--", lw=0.8, label="2 deg")
    a2.set_xlabel("t [s]")
    a2.set_ylabel("orientation error [deg]")
    a2.legend(fontsize=7)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi=110)
    return fig
