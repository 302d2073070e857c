"""Figures of the subspace walking learner (in the style of Chalodhorn et al. 2007, 2010, Figs. 6-7) and walk animations.

Pyplot-free matplotlib figures (Agg canvas), as in :mod:`lfdkit.viz.figures`.
The animation uses MuJoCo's offscreen renderer where an OpenGL backend is
available (``MUJOCO_GL=egl`` with Mesa's libEGL, or ``MUJOCO_GL=osmesa`` with
Debian's ``libosmesa6``; the variable must be set before ``mujoco`` is first
imported) and falls back to matplotlib stick figures; frames are written as a
GIF with Pillow.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lfdkit.viz.render import save_gif

__all__ = [
    "plot_eigenpose_trajectories",
    "plot_scaling",
    "plot_joint_trajectories",
    "plot_gyro_comparison",
    "plot_learning_curve",
    "render_walk_frames",
    "write_walk_figures",
]


def _fig(figsize=(6.5, 5.0)) -> Figure:
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def plot_eigenpose_trajectories(
    original: np.ndarray,
    embedded: np.ndarray | None = None,
    optimised: np.ndarray | None = None,
    search_space: np.ndarray | None = None,
    title: str = "eigenpose space",
) -> Figure:
    """Eigenpose-space figure (Chalodhorn et al., Fig. 6): original data, embedding function, optimised data and search space in 3-D eigenposes.

    Each argument is an array (n, >= 3) of eigenpose coordinates (first 3 used).
    """
    fig = _fig()
    ax = fig.add_subplot(projection="3d")
    ax.plot(*np.asarray(original)[:, :3].T, "o", ms=3, color="0.3", label="original data")
    if embedded is not None:
        ax.plot(*np.asarray(embedded)[:, :3].T, "-", lw=2, color="tab:blue", label="embed function")
    if search_space is not None:
        ax.plot(*np.asarray(search_space)[:, :3].T, ".", ms=1, color="tab:green", alpha=0.3, label="search space")
    if optimised is not None:
        ax.plot(*np.asarray(optimised)[:, :3].T, "o", ms=2, mfc="none", color="tab:red", label="optimised data")
    ax.set_xlabel("eigenpose 1")
    ax.set_ylabel("eigenpose 2")
    ax.set_zlabel("eigenpose 3")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def plot_scaling(curves: dict, final: np.ndarray | None = None) -> Figure:
    """Motion-scaling figure (Chalodhorn et al., Fig. 7): the target pattern and its scaled versions (dict label -> (n, 3)), plus the final result."""
    fig = _fig()
    ax = fig.add_subplot(projection="3d")
    for label, Y in curves.items():
        ax.plot(*np.asarray(Y)[:, :3].T, "-", lw=1.5, label=label)
    if final is not None:
        ax.plot(*np.asarray(final)[:, :3].T, "o", ms=2, mfc="none", color="tab:red", label="final result")
    ax.set_xlabel("eigenpose 1")
    ax.set_ylabel("eigenpose 2")
    ax.set_zlabel("eigenpose 3")
    ax.set_title("motion pattern scaling")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def plot_joint_trajectories(t: np.ndarray, series: dict, joint_names: Sequence[str], joints: Sequence[str] | None = None) -> Figure:
    """Joint angles (degrees) over time; ``series`` maps a label to an array (T_i, J) sampled every ``t[1]-t[0]``."""
    names = list(joint_names)
    joints = list(joints) if joints is not None else [n for n in names if n.startswith("left_")][:6]
    fig = _fig((7.5, 1.6 * len(joints) + 0.8))
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    for k, j in enumerate(joints):
        ax = fig.add_subplot(len(joints), 1, k + 1)
        col = names.index(j)
        for label, Q in series.items():
            Q = np.asarray(Q)
            ax.plot(np.arange(len(Q)) * dt, np.rad2deg(Q[:, col]), label=label)
        ax.set_ylabel(j.replace("left_", "L ").replace("_", " "), fontsize=8)
        if k == 0:
            ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def plot_gyro_comparison(before: Any, after: Any, labels=("unoptimised", "optimised")) -> Figure:
    """Gyro (rad/s) of two episodes (objects with ``gyro`` (T, 3) and ``control_dt``), one axis per channel."""
    fig = _fig((7.5, 6.0))
    for k, axis in enumerate("xyz"):
        ax = fig.add_subplot(3, 1, k + 1)
        for ep, lab in zip((before, after), labels):
            if ep is None:
                continue
            t = np.arange(len(ep.gyro)) * ep.control_dt
            rms = float(np.sqrt(np.mean(ep.gyro**2)))
            ax.plot(t, ep.gyro[:, k], lw=0.8, label=f"{lab} (scale {ep.scale:.2f}, RMS {rms:.3f}{', fell' if ep.fell else ''})")
        ax.set_ylabel(f"w_{axis} [rad/s]")
        if k == 0:
            ax.legend(fontsize=7)
    ax.set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def plot_learning_curve(log: Sequence[dict]) -> Figure:
    """Scale, gyro RMS and survival time per episode from a learning log."""
    fig = _fig((7.0, 5.0))
    ep = [e["episode"] for e in log]
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(ep, [e["scale"] for e in log], "o-")
    for e in log:
        if e["fell"]:
            ax.plot(e["episode"], e["scale"], "x", color="tab:red", ms=9)
    ax.set_ylabel("scale (x = fell)")
    ax2 = fig.add_subplot(2, 1, 2)
    ax2.plot(ep, [e["gyro_rms"] for e in log], "o-", label="gyro RMS [rad/s]")
    ax2.set_xlabel("episode")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


# --- animation --------------------------------------------------------------------------
_BONES = [
    ("torso", "left_hip"), ("left_hip", "left_shin"), ("left_shin", "left_ankle"),
    ("torso", "right_hip"), ("right_hip", "right_shin"), ("right_shin", "right_ankle"),
    ("torso", "left_shoulder"), ("left_shoulder", "left_forearm"),
    ("torso", "right_shoulder"), ("right_shoulder", "right_forearm"),
]


def render_walk_frames(
    sim, gait, controller, duration_s: float = 20.0, every: int = 5, size=(320, 240), prefer_mujoco: bool = True, ramp_s: float = 0.0
) -> tuple[list, str]:
    """Run an episode and capture frames (H, W, 3 uint8) every ``every`` control steps.

    Returns ``(frames, how)`` with ``how`` = ``"mujoco"`` (offscreen renderer) or ``"stick"``.
    """
    renderer = None
    if prefer_mujoco:
        try:
            import mujoco

            renderer = mujoco.Renderer(sim.model, size[1], size[0])
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = sim.model.body("torso").id
            cam.distance, cam.elevation, cam.azimuth = 1.2, -15.0, 120.0
        except Exception:  # no OpenGL backend: matplotlib stick figures
            renderer = None
    frames: list = []
    d = gait.embedding.n_dims_
    s_prev = s_t = sim.reset(gait.posture(np.zeros((1, d)))[0])
    a_prev = None
    n = int(round(duration_s / sim.control_dt))
    for t in range(n):
        ramp = min(1.0, (t + 1) * sim.control_dt / ramp_s) if ramp_s > 0 else 1.0
        a = controller.act(t, s_t, s_prev, a_prev, ramp)
        gyro = sim.step(gait.posture(a[None, :])[0])
        s_prev, s_t, a_prev = s_t, gyro, a
        if t % every == 0:
            if renderer is not None:
                renderer.update_scene(sim.data, camera=cam)
                frames.append(renderer.render().copy())
            else:
                frames.append(_stick_frame(sim.body_positions(), t * sim.control_dt, size))
        if sim.is_fallen():
            break
    if renderer is not None:
        renderer.close()
    return frames, ("mujoco" if renderer is not None else "stick")


def _stick_frame(pos: dict, t: float, size) -> np.ndarray:
    fig = Figure(figsize=(size[0] / 80, size[1] / 80), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    c = pos["torso"]
    for a, b in _BONES:
        if a in pos and b in pos:
            P = np.stack([pos[a], pos[b]])
            ax.plot(P[:, 0], P[:, 1], P[:, 2], "-", lw=2, color="tab:blue")
    for foot in ("left_foot", "right_foot"):
        if foot in pos:
            ax.plot(*pos[foot], "s", color="k", ms=4)
    ax.plot([c[0], c[0]], [c[1], c[1]], [c[2], c[2] + 0.2], "-", lw=4, color="tab:blue")
    ax.set_xlim(c[0] - 0.3, c[0] + 0.3)
    ax.set_ylim(c[1] - 0.3, c[1] + 0.3)
    ax.set_zlim(0, 0.6)
    ax.set_title(f"t = {t:.1f} s", fontsize=8)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def write_walk_figures(result: Any, out: str | Path) -> list[Path]:
    """Write the figures of a learned walk into folder ``out``; returns the paths written.

    ``eigenposes.png`` and ``scaling.png`` (in the style of Chalodhorn et al. 2007,
    2010, Figs. 6-7), ``joints.png`` and ``gyro.png`` (unoptimised vs optimised
    episode at the best scale), a GIF of the optimised walk and ``learning.png``.

    Parameters
    ----------
    result : lfdkit.subspace.walk.WalkResult
    out : str or Path
    """
    from lfdkit.robots.humanoid import JOINT_NAMES, HumanoidSim
    from lfdkit.subspace.action_selection import sample_search_space
    from lfdkit.subspace.learning import NominalController, run_episode
    from lfdkit.subspace.walk import ReplayController, preset_space
    from lfdkit.viz import save_figure

    out = Path(out)

    gait, lr = result.gait, result.learning
    eig, emb = gait.eigenposes, gait.embedding
    written = []
    Y = eig.transform(result.retarget.angles)
    grid = np.linspace(0, 2 * np.pi, 200)
    best = lr.best
    opt_Y = space_Y = None
    if best is not None:
        opt_Y = emb.from_cylindrical(best.actions)
        space = preset_space(gait, result.preset, best.control_dt)
        rng = np.random.default_rng(0)
        samples = [sample_search_space(a[0], lambda p: emb.g(p), space, rng, scale=best.scale) for a in best.actions[::5]]
        space_Y = emb.from_cylindrical(np.concatenate(samples))
    written.append(save_figure(plot_eigenpose_trajectories(Y * (best.scale if best else 1.0), emb.eigenposes_on_curve(grid, best.scale if best else 1.0), opt_Y, space_Y,
                                                           title=f"eigenposes at scale {best.scale if best else 1.0:.2f}"), out / "eigenposes.png"))
    curves = {"target pattern": emb.eigenposes_on_curve(grid, 1.0)}
    for s in (0.3, 0.5, 0.7):
        curves[f"scale {s}"] = emb.eigenposes_on_curve(grid, s)
    written.append(save_figure(plot_scaling(curves, opt_Y), out / "scaling.png"))
    sim = HumanoidSim(result.spec, control_dt=best.control_dt if best else 0.02) if result.spec is not None else HumanoidSim(control_dt=best.control_dt if best else 0.02)
    step = gait.phase_rate * sim.control_dt
    if best is not None:
        before = run_episode(sim, gait, NominalController(lambda p: best.scale * emb.g(p), step, clock=gait.clock), best.scale, best.duration, 2.0, record_postures=True)
        after = run_episode(sim, gait, ReplayController(best.actions), best.scale, best.duration, 0.0, record_postures=True)
        t = np.arange(len(after.gyro)) * sim.control_dt
        written.append(save_figure(plot_joint_trajectories(t, {"unoptimised": before.postures, "optimised": after.postures}, JOINT_NAMES), out / "joints.png"))
        written.append(save_figure(plot_gyro_comparison(before, after), out / "gyro.png"))
        frames, how = render_walk_frames(sim, gait, ReplayController(best.actions), min(best.duration, 10.0), every=5)
        written.append(save_gif(frames, out / f"walk_{how}.gif", fps=10))
    written.append(save_figure(plot_learning_curve(lr.log), out / "learning.png"))
    return written
