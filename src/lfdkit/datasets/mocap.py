"""Human motion-capture clips: the DeepMimic ``humanoid3d`` clips (Peng et al. 2018) shipped by ``pybullet``.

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

from lfdkit.core.files import json_nesting_depth

__all__ = [
    "MocapClip",
    "DEEPMIMIC_JOINTS",
    "DEEPMIMIC_TO_Z_UP",
    "deepmimic_clip_names",
    "deepmimic_clip_path",
    "load_deepmimic_clip",
    "MOCAP_MAX_BYTES",
    "parse_deepmimic_frames",
    "resample_clip",
    "DEEPMIMIC_LEG_SEGMENTS",
    "deepmimic_leg_positions",
    "lateral_sway",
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


MOCAP_MAX_BYTES = 2**26
"""Default cap (64 MiB) on the size of a DeepMimic motion file, checked before it is read."""


def load_deepmimic_clip(name: str, drop_wrap_frame: bool = True, *, max_bytes: int = MOCAP_MAX_BYTES) -> MocapClip:
    """Load a DeepMimic clip.

    Parameters
    ----------
    name : str
        A name from :func:`deepmimic_clip_names` (e.g. ``"walk"``,
        ``"turn_left0"``, ``"walk_forward"``) or a path to a DeepMimic ``.txt`` file.
    drop_wrap_frame : bool, default True
        For looping clips whose last frame has duration 0 (it repeats the first
        pose, shifted), drop that frame so the clip is one exact cycle.
    max_bytes : int, default :data:`MOCAP_MAX_BYTES`
        Refuse files larger than this before reading them.

    Returns
    -------
    MocapClip

    Raises
    ------
    ValueError
        For an unknown name, a file over ``max_bytes``, or content that is not a DeepMimic clip
        (the message names the file).
    """
    path = deepmimic_clip_path(name)
    size = path.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{path}: {size:,} bytes, over the limit of {max_bytes:,} bytes for a motion clip (max_bytes)")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path} is not a DeepMimic JSON motion file (not UTF-8 text: {exc})") from None
    depth = json_nesting_depth(text)
    if depth > 8:  # a clip is an object holding a list of frame lists
        raise ValueError(f"{path} is not a DeepMimic JSON motion file (JSON nested {depth} deep)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not a DeepMimic JSON motion file: {exc}") from None
    if not isinstance(data, dict) or "Frames" not in data:
        got = f"keys {list(data)[:5]}" if isinstance(data, dict) else f"a JSON {type(data).__name__}"
        raise ValueError(f"{path} must hold a JSON object with a 'Frames' list, got {got}")
    try:
        frames = np.asarray(data["Frames"], dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: 'Frames' must be a list of equally long lists of numbers") from None
    loop = str(data.get("Loop", "none")).lower() == "wrap"
    if frames.ndim != 2 or frames.shape[1] != _FRAME_WIDTH:
        raise ValueError(f"{path}: 'Frames' must have shape (T, {_FRAME_WIDTH}), got shape {frames.shape}")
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


# --- human leg kinematics ------------------------------------------------------------------
DEEPMIMIC_LEG_SEGMENTS = {"hip_lateral": 0.0849, "thigh": 0.4215, "shin": 0.4099}
"""Leg geometry of the DeepMimic ``humanoid3d`` character (metres; ``pybullet_data/humanoid/humanoid.urdf``
at the clips' global scale 0.25): hip joints at +/- ``hip_lateral`` along the pelvis's z (right = +z),
knee ``thigh`` and ankle ``shin`` below along the segment's -y."""


def deepmimic_leg_positions(clip: MocapClip) -> dict[str, dict[str, np.ndarray]]:
    """Forward kinematics of the human legs: hip, knee and ankle positions in the z-up frame.

    ``p_hip = p_root + R_root o_hip``, ``p_knee = p_hip + R_root R_hip (0, -l_thigh, 0)``,
    ``p_ankle = p_knee + R_root R_hip R_z(knee) (0, -l_shin, 0)`` in the clip's y-up frame, then
    rotated by :data:`DEEPMIMIC_TO_Z_UP`.

    Parameters
    ----------
    clip : MocapClip

    Returns
    -------
    positions : dict
        ``positions[side][joint]`` with side in ``("left", "right")`` and joint in
        ``("hip", "knee", "ankle")``: arrays of shape (T, 3), metres, x forward, y left, z up.
    """
    from scipy.spatial.transform import Rotation

    seg = DEEPMIMIC_LEG_SEGMENTS
    root_R = Rotation.from_quat(clip.root_rot, scalar_first=True)
    out: dict[str, dict[str, np.ndarray]] = {}
    for side, z in (("right", seg["hip_lateral"]), ("left", -seg["hip_lateral"])):
        R_hip = root_R * Rotation.from_quat(clip.joints[f"{side}_hip"], scalar_first=True)
        hip = clip.root_pos + root_R.apply([0.0, 0.0, z])
        knee = hip + R_hip.apply([0.0, -seg["thigh"], 0.0])
        R_knee = R_hip * Rotation.from_rotvec(np.outer(clip.joints[f"{side}_knee"], [0.0, 0.0, 1.0]))
        ankle = knee + R_knee.apply([0.0, -seg["shin"], 0.0])
        out[side] = {k: v @ DEEPMIMIC_TO_Z_UP.T for k, v in (("hip", hip), ("knee", knee), ("ankle", ankle))}
    return out


def _smooth_periodic(x: np.ndarray, n_harmonics: int) -> np.ndarray:
    """Keep the first ``n_harmonics`` Fourier harmonics of a periodic sequence (T,)."""
    X = np.fft.rfft(x)
    X[n_harmonics + 1 :] = 0.0
    return np.fft.irfft(X, n=len(x))


def lateral_sway(clip: MocapClip, n_harmonics: int = 4) -> tuple[np.ndarray, np.ndarray, float]:
    """The human's frontal-plane weight shift: pelvis position between the feet, normalised.

    In the frame of the smoothed walking heading (the direction of the root's chord over
    the clip, turning at the clip's mean yaw rate: the root's yaw wobble removed), let ``w`` be half the lateral distance between the
    consecutive footholds (a foothold = the median position of the lower ankle over one
    stance interval).  With ``e`` the pelvis's lateral position relative to the current
    foothold, the normalised sway is

        u = (e - w) / w   (right stance, u in [-1, 0] when the pelvis is over the right foot)
        u = (e + w) / w   (left stance, u in [0, 1] when it is over the left foot)

    i.e. the pelvis's lateral offset from the midline between the feet in units of the
    half stance width (+1 = over the left foot, -1 = over the right foot).  A looping clip
    is low-passed to ``n_harmonics`` harmonics of its cycle.

    Parameters
    ----------
    clip : MocapClip
    n_harmonics : int, default 4

    Returns
    -------
    u : ndarray, shape (T,)
    left_stance : ndarray of bool, shape (T,)
        True where the left ankle is the lower one.
    half_width : float
        ``w`` (m), the human's half stance width.
    """
    from scipy.spatial.transform import Rotation

    legs = deepmimic_leg_positions(clip)
    root = clip.root_pos @ DEEPMIMIC_TO_Z_UP.T
    R = Rotation.from_quat(clip.root_rot, scalar_first=True).as_matrix()
    fwd = np.einsum("ij,tjk->tik", DEEPMIMIC_TO_Z_UP, R)[:, :, 0]  # the pelvis's forward axis, z-up
    yaw = np.unwrap(np.arctan2(fwd[:, 1], fwd[:, 0]))
    T = clip.n_frames
    ankles = {s: legs[s]["ankle"] for s in ("left", "right")}
    n_rep = 3 if clip.loop else 1
    if clip.loop:
        # unroll three cycles: cycle k+1 is cycle k moved by the rigid planar motion over one cycle
        d_yaw = (yaw[-1] - yaw[-2]) + (yaw[-1] - yaw[0])
        root_next = root[-1] + (root[-1] - root[-2])
        c, sn = np.cos(d_yaw), np.sin(d_yaw)
        Rz = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])

        # successive cycle origins: o_0 = root[0], o_{k+1} = o_k + Rz^k (root_next - root[0])
        step = root_next - root[0]
        origins = [root[0], root[0] + step, root[0] + step + step @ Rz.T]
        rots = [np.eye(3), Rz, Rz @ Rz]

        def unroll(p: np.ndarray) -> np.ndarray:
            return np.concatenate([(p - root[0]) @ Rk.T + o for Rk, o in zip(rots, origins)])

        root_x, ankles = unroll(root), {s: unroll(v) for s, v in ankles.items()}
        yaw_x = np.concatenate([yaw + k * d_yaw for k in range(3)])
    else:
        root_x, yaw_x = root, yaw
    N = root_x.shape[0]
    # smoothed heading: the direction of the root's chord, turning at the clip's mean yaw rate
    chord = root_x[-1, :2] - root_x[0, :2]
    rate = (yaw_x[-1] - yaw_x[0]) / (N - 1)
    heading = np.arctan2(chord[1], chord[0]) + rate * (np.arange(N) - 0.5 * (N - 1))
    left_dir = np.column_stack([-np.sin(heading), np.cos(heading)])
    left_stance = ankles["left"][:, 2] <= ankles["right"][:, 2]
    # stance intervals (runs of the same lower ankle); the foothold of a run is its ankle's median xy,
    # which ignores the odd frame where a clip snaps a landing foot into place
    starts = np.r_[0, np.flatnonzero(np.diff(left_stance)) + 1]
    ends = np.r_[starts[1:], N]
    foot = np.zeros((N, 2))
    for a, b in zip(starts, ends):
        foot[a:b] = np.median(ankles["left" if left_stance[a] else "right"][a:b, :2], axis=0)
    widths = [abs(float((foot[b] - foot[a]) @ left_dir[b])) for a, b in zip(starts[:-1], starts[1:])]
    if clip.loop:  # only switches whose both runs are whole
        widths = widths[1:-1] or widths
    w = max(0.5 * float(np.median(widths)) if widths else 0.05, 1e-3)
    e = np.einsum("ti,ti->t", root_x[:, :2] - foot, left_dir)
    u = np.where(left_stance, (e + w) / w, (e - w) / w)
    u, left_stance = u[(n_rep // 2) * T : (n_rep // 2 + 1) * T], left_stance[(n_rep // 2) * T : (n_rep // 2 + 1) * T]
    if clip.loop and clip.n_frames > 2 * n_harmonics + 2:
        u = _smooth_periodic(u, n_harmonics)
    return u, left_stance, w
