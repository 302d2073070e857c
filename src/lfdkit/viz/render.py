"""Frames and animations of simulated runs: MuJoCo's offscreen renderer, or a matplotlib 3-D fallback.

MuJoCo renders offscreen through EGL (GPU or Mesa) or OSMesa (software); pick it
with the ``MUJOCO_GL`` environment variable *before* ``mujoco`` is first imported
(``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa``).  On Debian / Ubuntu, OSMesa comes
with the package ``libosmesa6`` and EGL with ``libegl1`` (plus ``libegl-mesa0``
for software rendering).  Without either, :func:`render_frames` draws the arm as
a polyline of its joint positions with matplotlib.  :func:`save_gif` writes the
frames with Pillow.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["render_frames", "save_gif", "offscreen_available"]


def offscreen_available() -> str | None:
    """The working MuJoCo offscreen backend ("egl", "osmesa", "glfw") or None (tries a 1-pixel render)."""
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
        r = mujoco.Renderer(m, 8, 8)
        d = mujoco.MjData(m)
        r.update_scene(d)
        r.render()
        r.close()
        return os.environ.get("MUJOCO_GL", "default")
    except Exception:  # noqa: BLE001 - any GL failure means "not available"
        return None


def _mujoco_frames(sim: Any, result: Any, idx: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    import mujoco

    r = mujoco.Renderer(sim.model, height, width)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = result.target[0] * 0.5
    cam.distance = 2.2 * max(0.4, float(np.linalg.norm(result.target[0])))
    cam.azimuth, cam.elevation = 135.0, -20.0
    frames = []
    d = sim.data
    mocap = sim.model.body("target").mocapid[0]
    for k in idx:
        d.qpos[:] = result.q[k]
        d.mocap_pos[mocap] = result.target[k]
        mujoco.mj_kinematics(sim.model, d)
        r.update_scene(d, camera=cam)
        frames.append(r.render().copy())
    r.close()
    return frames


def _matplotlib_frames(setup: Any, result: Any, idx: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    task = setup.reduced()
    pts = task.chain.link_transforms(task.full_q(result.q[idx]))[..., :3, 3]  # (F, n + 2, 3)
    lo = np.minimum(pts.reshape(-1, 3).min(0), result.target.min(0)) - 0.05
    hi = np.maximum(pts.reshape(-1, 3).max(0), result.target.max(0)) + 0.05
    frames = []
    for f, k in enumerate(idx):
        fig = Figure(figsize=(width / 80, height / 80), dpi=80)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        ax.plot(*result.x[: k + 1].T, color="C1", lw=1)
        ax.plot(*pts[f].T, "-o", color="C0", ms=3, lw=3)
        ax.scatter(*result.target[k], color="C2", s=40)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_title(f"t = {result.t[k]:.2f} s", fontsize=8)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    return frames


def render_frames(sim: Any, result: Any, fps: float = 20.0, width: int = 320, height: int = 240,
                  backend: str = "auto") -> tuple[list[np.ndarray], str]:
    """RGB frames (height, width, 3) of a :class:`~lfdkit.robots.arm.SimResult` at ``fps``.

    Parameters
    ----------
    sim : ArmSimulation
    result : SimResult
    backend : {"auto", "mujoco", "matplotlib"}

    Returns
    -------
    frames : list of ndarray
    backend : str
        The one used.
    """
    if backend not in ("auto", "mujoco", "matplotlib"):
        raise ValueError(f"backend must be 'auto', 'mujoco' or 'matplotlib', got {backend!r}")
    step = max(1, int(round(1.0 / (fps * result.control_dt))))
    idx = np.arange(0, result.t.size, step)
    if backend in ("auto", "mujoco"):
        try:
            return _mujoco_frames(sim, result, idx, width, height), "mujoco"
        except Exception as exc:  # noqa: BLE001
            if backend == "mujoco":
                raise RuntimeError(
                    f"MuJoCo offscreen rendering failed ({exc}); set MUJOCO_GL=egl or osmesa (Debian: libegl1 / libosmesa6)"
                ) from exc
    return _matplotlib_frames(sim.setup, result, idx, width, height), "matplotlib"


def save_gif(frames: list[np.ndarray], path: str | Path, fps: float = 20.0) -> Path:
    """Write frames as an animated GIF (Pillow)."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imgs = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
    return path
