"""Human motion-capture clips: the DeepMimic ``humanoid3d`` clips shipped by ``pybullet``.

The clips live in ``pybullet_data/data/motions`` (``humanoid3d_*.txt``) and
``pybullet_data/data/motions/walker`` (walking and turning clips in the same
layout).  Each is a JSON file with a ``"Frames"`` list; a frame holds 44
numbers::

    duration | root position (3) | root rotation (4) | chest (4) | neck (4) |
    right hip (4) | right knee (1) | right ankle (4) | right shoulder (4) | right elbow (1) |
    left hip (4)  | left knee (1)  | left ankle (4)  | left shoulder (4)  | left elbow (1)

Quaternions are scalar-first ``(w, x, y, z)`` local rotations of a joint with
respect to its parent; knees and elbows are hinges about the local ``z`` axis
(radians).  The DeepMimic world is **y-up**, the character walks along ``+x``
and its right side is ``+z`` (a right-handed frame).  :data:`DEEPMIMIC_TO_Z_UP`
rotates vectors into the z-up, x-forward, y-left frame robots use.

Only :mod:`json` is needed: ``pybullet_data`` is located without importing
``pybullet`` itself.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "MocapClip",
    "DEEPMIMIC_JOINTS",
    "DEEPMIMIC_TO_Z_UP",
    "deepmimic_clip_names",
    "deepmimic_clip_path",
    "load_deepmimic_clip",
    "parse_deepmimic_frames",
    "resample_clip",
]

DEEPMIMIC_JOINTS: tuple[tuple[str, int], ...] = (
    ("chest", 4),
    ("neck", 4),
    ("right_hip", 4),
    ("right_knee", 1),
    ("right_ankle", 4),
    ("right_shoulder", 4),
    ("right_elbow", 1),
    ("left_hip", 4),
    ("left_knee", 1),
    ("left_ankle", 4),
    ("left_shoulder", 4),
    ("left_elbow", 1),
)
"""Joint names of a DeepMimic frame in file order, with their width (4 = quaternion, 1 = hinge angle)."""

_FRAME_WIDTH = 1 + 3 + 4 + sum(w for _, w in DEEPMIMIC_JOINTS)  # 44

DEEPMIMIC_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Rotation matrix C with ``v_robot = C @ v_deepmimic`` (x forward, y left, z up)."""


@dataclass(frozen=True)
class MocapClip:
    """One motion-capture clip sampled at a fixed rate.

    Attributes
    ----------
    name : str
    frame_dt : float
        Sampling period in seconds.
    root_pos : ndarray, shape (T, 3)
        Root (pelvis) position in the clip's world frame (metres).
    root_rot : ndarray, shape (T, 4)
        Root orientation, unit quaternions ``(w, x, y, z)``.
    joints : dict of str -> ndarray
        Per-joint local rotations: shape (T, 4) unit quaternions for ball
        joints, shape (T,) angles in radians for hinges.
    loop : bool
        True when the clip is a cycle (DeepMimic ``"Loop": "wrap"``).
    up_axis : str
        ``"y"`` for DeepMimic clips.
    dropped_frames : tuple of int
        Indices (in the file) of frames that held NaN/inf and were dropped.
    """

    name: str
    frame_dt: float
    root_pos: np.ndarray
    root_rot: np.ndarray
    joints: dict = field(default_factory=dict)
    loop: bool = False
    up_axis: str = "y"
    dropped_frames: tuple = ()

    @property
    def n_frames(self) -> int:
        return int(self.root_pos.shape[0])

    @property
    def duration(self) -> float:
        return self.n_frames * self.frame_dt

    @property
    def t(self) -> np.ndarray:
        """Time stamps, shape (T,)."""
        return np.arange(self.n_frames) * self.frame_dt

    def joint_names(self) -> list[str]:
        return list(self.joints)


# --- locating the clips ---------------------------------------------------------
def _motions_dir() -> Path:
    try:
        import pybullet_data  # the data package only; pybullet itself is not imported
    except ImportError:  # pragma: no cover - pybullet is a pinned dependency
        raise FileNotFoundError(
            "the DeepMimic clips come with the 'pybullet' package (pybullet_data); install pybullet==3.2.7"
        ) from None
    return Path(pybullet_data.getDataPath()) / "data" / "motions"


def _clip_files() -> dict[str, Path]:
    root = _motions_dir()
    found: dict[str, Path] = {}
    for p in sorted(root.glob("humanoid3d_*.txt")):
        found[p.stem.removeprefix("humanoid3d_")] = p
    for p in sorted((root / "walker").glob("*.txt")):
        stem = p.stem
        name = "walk_forward" if stem == "0walk_forward" else stem
        found[name] = p
    return found


def deepmimic_clip_names() -> list[str]:
    """Names accepted by :func:`load_deepmimic_clip` (``walk``, ``run``, ``turn_left0``, ...)."""
    return sorted(_clip_files())


def deepmimic_clip_path(name: str) -> Path:
    """Path of a clip given its name (see :func:`deepmimic_clip_names`) or a file path."""
    files = _clip_files()
    if name in files:
        return files[name]
    p = Path(name)
    if p.suffix == ".txt" and p.is_file():
        return p
    raise ValueError(f"unknown motion clip {name!r}; expected one of {sorted(files)} or a path to a DeepMimic .txt file")


# --- parsing ------------------------------------------------------------------------
def parse_deepmimic_frames(frames: np.ndarray, name: str = "clip", loop: bool = False) -> MocapClip:
    """Turn an array of DeepMimic frames into a :class:`MocapClip`.

    Frames holding NaN or inf are dropped (with a :class:`UserWarning` listing
    them); quaternions are renormalised and made sign-continuous in time.

    Parameters
    ----------
    frames : array_like, shape (T, 44)
    name : str
    loop : bool

    Returns
    -------
    MocapClip
    """
    F = np.asarray(frames, dtype=np.float64)
    if F.ndim != 2 or F.shape[1] != _FRAME_WIDTH:
        raise ValueError(f"DeepMimic frames must have shape (T, {_FRAME_WIDTH}), got shape {F.shape}")
    good = np.all(np.isfinite(F), axis=1)
    dropped = tuple(int(i) for i in np.flatnonzero(~good))
    if dropped:
        warnings.warn(f"clip {name!r}: dropped {len(dropped)} frame(s) with NaN/inf values: {list(dropped)[:10]}", stacklevel=2)
    F = F[good]
    if F.shape[0] < 2:
        raise ValueError(f"clip {name!r} needs at least 2 finite frames, got {F.shape[0]}")
    durations = F[:, 0]
    pos_dur = durations[durations > 0]
    if pos_dur.size == 0:
        raise ValueError(f"clip {name!r}: frame durations must be > 0, got all {durations[0]!r}")
    frame_dt = float(np.median(pos_dur))
    col = 1
    root_pos = F[:, col : col + 3].copy()
    col += 3
    root_rot = _clean_quats(F[:, col : col + 4])
    col += 4
    joints: dict[str, np.ndarray] = {}
    for jname, width in DEEPMIMIC_JOINTS:
        block = F[:, col : col + width]
        joints[jname] = _clean_quats(block) if width == 4 else block[:, 0].copy()
        col += width
    return MocapClip(name, frame_dt, root_pos, root_rot, joints, loop, "y", dropped)


def _clean_quats(q: np.ndarray) -> np.ndarray:
    """Normalise (T, 4) quaternions and flip signs so that consecutive ones have a positive dot product."""
    q = np.array(q, dtype=np.float64)
    norms = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(norms < 1e-8):
        raise ValueError("mocap quaternions must be non-zero, got a zero quaternion")
    q /= norms
    for i in range(1, q.shape[0]):
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    return q


def load_deepmimic_clip(name: str, drop_wrap_frame: bool = True) -> MocapClip:
    """Load a DeepMimic clip.

    Parameters
    ----------
    name : str
        A name from :func:`deepmimic_clip_names` (e.g. ``"walk"``,
        ``"turn_left0"``, ``"walk_forward"``) or a path to a DeepMimic ``.txt`` file.
    drop_wrap_frame : bool, default True
        For looping clips whose last frame has duration 0 (it repeats the first
        pose, shifted), drop that frame so the clip is one exact cycle.

    Returns
    -------
    MocapClip
    """
    path = deepmimic_clip_path(name)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not a DeepMimic JSON motion file: {exc}") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise ValueError(f"{path} must hold a JSON object with a 'Frames' list, got keys {list(data)[:5]}")
    frames = np.asarray(data["Frames"], dtype=np.float64)
    loop = str(data.get("Loop", "none")).lower() == "wrap"
    if drop_wrap_frame and loop and frames.shape[0] > 2 and frames[-1, 0] == 0.0:
        frames = frames[:-1]
    return parse_deepmimic_frames(frames, name=Path(name).stem if name.endswith(".txt") else name, loop=loop)


# --- resampling ------------------------------------------------------------------------
def _nlerp(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    q = (1.0 - w)[:, None] * q0 + w[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def resample_clip(clip: MocapClip, dt: float) -> MocapClip:
    """Resample a clip at period ``dt`` (linear for angles/positions, normalised lerp for quaternions).

    A looping clip is resampled as a cycle (the last frame blends into the first).
    """
    from lfdkit.core.validation import check_positive

    dt = check_positive(dt, "dt")
    T = clip.n_frames
    period = T * clip.frame_dt if clip.loop else (T - 1) * clip.frame_dt
    n = max(2, int(np.floor(period / dt + 1e-9)) + (0 if clip.loop else 1))
    u = np.arange(n) * dt / clip.frame_dt
    i0 = np.floor(u).astype(int)
    w = u - i0
    if clip.loop:
        i0 = i0 % T
        i1 = (i0 + 1) % T
    else:
        i0 = np.minimum(i0, T - 1)
        i1 = np.minimum(i0 + 1, T - 1)

    def lin(a):
        shape = (-1,) + (1,) * (a.ndim - 1)
        return (1.0 - w).reshape(shape) * a[i0] + w.reshape(shape) * a[i1]

    def quat(q):
        q1 = q[i1].copy()
        flip = np.einsum("ij,ij->i", q[i0], q1) < 0
        q1[flip] *= -1
        return _nlerp(q[i0], q1, w)

    joints = {k: (quat(v) if v.ndim == 2 else lin(v)) for k, v in clip.joints.items()}
    root = clip.root_pos
    if clip.loop:
        # the root drifts over a cycle: the frame after the last is the first one shifted by that drift
        drift = (root[-1] - root[0]) * T / max(T - 1, 1)
        nxt = np.where((i1 < i0)[:, None], root[i1] + drift, root[i1])
        root_new = (1.0 - w)[:, None] * root[i0] + w[:, None] * nxt
        root_new += np.floor(u / T)[:, None] * drift
    else:
        root_new = lin(root)
    return MocapClip(clip.name, dt, root_new, quat(clip.root_rot), joints, clip.loop, clip.up_axis, clip.dropped_frames)
