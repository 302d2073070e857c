"""Tasks with frames for TP-GMM: a synthetic peg transport (after Calinon et al. 2014, Sec. III) and LASA-based frame tasks.

**The peg-transport data are synthetic.** The kinesthetic recordings of Calinon et al. 2014 on
the Barrett WAM are not available, so :func:`peg_transport_task` generates
recordings reproducing the set-up of its Sec. III: a peg is carried from one extruded
cone to another; each cone is a frame with a position ``p_j`` and an axis
orientation (rotation ``R_j``, pan-tilt angles ``r_j``).  A recording leaves
cone 1 along its axis, travels on a smooth, individually varying arc and
enters cone 2 along its axis, with a bell-shaped (minimum-jerk) speed profile,
a per-recording timing warp, clearance offsets inside the cones and small
tremor noise.  Datapoints are ``[t, x, y, z, pan, tilt]`` of the peg (time in
s, positions in m, angles in rad), the peg axis ``u`` pointing from its tip to
the gripper (so ``u = a_j``, the cone axis, when the peg sits in cone j).
Ten recordings: in the first 8 only cone 2 moves, in the last 2 both cones
move; recordings 1-6 are the training set, 7-10 the test situations.

:func:`lasa_frame_task` turns a LASA shape into a two-frame task: a start
frame at each demonstration's first point, oriented along its initial
direction, and an end frame at its last point; generalisation is tested by
rotating and translating the start frame (:func:`moved_start_frames`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame
from lfdkit.core.validation import check_rng
from lfdkit.tpgmm.frames import FrameSet, block_frame, pan_tilt_from_direction, rotation_2d, rotation_from_pan_tilt

__all__ = ["FrameTask", "ConePose", "peg_transport_task", "frame_passing_distances", "lasa_frame_task", "moved_start_frames"]


@dataclass(frozen=True)
class ConePose:
    """Pose of an extruded cone: position (3,) in m and axis pan-tilt angles (rad)."""

    position: tuple[float, float, float]
    pan: float
    tilt: float

    @property
    def rotation(self) -> np.ndarray:
        """``R_j`` (3, 3); its third column is the cone axis."""
        return rotation_from_pan_tilt(self.pan, self.tilt)

    @property
    def axis(self) -> np.ndarray:
        """Unit axis ``a_j`` (3,), pointing out of the cone's opening."""
        return self.rotation[:, 2]

    def frame(self, name: str) -> TaskFrame:
        """The eq. (7) block frame on ``[x, y, z, pan, tilt]``: ``A = blockdiag(R_j, I_2)``, ``b = [p_j, r_j]``."""
        return block_frame(np.asarray(self.position), self.rotation, np.array([self.pan, self.tilt]), name)


@dataclass(frozen=True, eq=False)
class FrameTask:
    """Demonstrations with their task frames and a train / test split.

    Attributes
    ----------
    name : str
    demos : DemoSet
        All recordings; each Demonstration carries its frames (output space).
    train_idx, test_idx : tuple of int
    meta : dict
        Task-specific information (cone poses, key sample indices, ...).
    """

    name: str
    demos: DemoSet
    train_idx: tuple[int, ...]
    test_idx: tuple[int, ...]
    meta: dict = field(default_factory=dict)

    @property
    def train(self) -> DemoSet:
        """The training demonstrations."""
        return self.demos.select(self.train_idx)

    @property
    def test(self) -> DemoSet:
        """The held-out demonstrations (their frames are the test situations)."""
        return self.demos.select(self.test_idx)

    def frames(self, i: int) -> FrameSet:
        """Frames of recording ``i`` lifted to the datapoints ``[t, x]``."""
        d = self.demos[i]
        return FrameSet.from_task_frames(d.frames, n_dims=d.n_dims + 1)


# ----------------------------------------------------------------------------- peg transport
def _default_cones(
    rng: np.random.Generator, cone1_turn: float = 0.25, cone1_shift: tuple[float, float, float] = (0.05, 0.05, 0.04)
) -> list[tuple[ConePose, ConePose]]:
    """The 10 situations: cone 1 at its nominal pose for recordings 1-8, moved around it in 9-10.

    Cone 2 is drawn around ``(0.50, 0.30, -0.25)`` (+-8 / 8 / 5 cm) with pan
    and tilt in +-0.45 rad.  The moved cone 1 is drawn *around its nominal
    pose*: position +- ``cone1_shift`` (m), pan and tilt +- ``cone1_turn`` (rad).
    """
    cone1 = ConePose((0.45, -0.30, -0.25), 0.25, 0.10)
    shift = np.asarray(cone1_shift, dtype=float)
    out = []
    for i in range(10):
        p2 = (0.50 + rng.uniform(-0.08, 0.08), 0.30 + rng.uniform(-0.08, 0.08), -0.25 + rng.uniform(-0.05, 0.05))
        c2 = ConePose(p2, rng.uniform(-0.45, 0.45), rng.uniform(-0.45, 0.45))
        c1 = cone1
        if i >= 8:  # the last two recordings also move cone 1
            p1 = tuple(float(v) for v in np.asarray(cone1.position) + rng.uniform(-1.0, 1.0, 3) * shift)
            c1 = ConePose(p1, cone1.pan + cone1_turn * rng.uniform(-1.0, 1.0), cone1.tilt + cone1_turn * rng.uniform(-1.0, 1.0))
        out.append((c1, c2))
    return out


def _slerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Spherical interpolation between unit vectors a and b at weights w (n,) -> (n, 3)."""
    ang = np.arccos(np.clip(a @ b, -1.0, 1.0))
    if ang < 1e-9:
        return np.broadcast_to(a, (w.shape[0], 3)).copy()
    s = np.sin(ang)
    return (np.sin((1 - w) * ang)[:, None] * a + np.sin(w * ang)[:, None] * b) / s


def _peg_recording(
    c1: ConePose,
    c2: ConePose,
    t: np.ndarray,
    rng: np.random.Generator,
    exit_length: float,
    clearance: float,
    tremor: float,
    rest: float,
    timing_warp: float = 0.25,
) -> tuple[np.ndarray, dict]:
    """One human-like recording: returns x (N, 5) = [p, pan, tilt] and key indices."""
    a1, a2 = c1.axis, c2.axis
    # clearance inside the cones: the peg sits slightly off-centre, across the axis
    off1 = c1.rotation[:, :2] @ rng.normal(0.0, clearance, 2)
    off2 = c2.rotation[:, :2] @ rng.normal(0.0, clearance, 2)
    s1 = np.asarray(c1.position) + off1
    s2 = np.asarray(c2.position) + off2
    l1 = exit_length * (1.0 + 0.1 * rng.standard_normal())
    l2 = exit_length * (1.0 + 0.1 * rng.standard_normal())
    e1, e2 = s1 + l1 * a1, s2 + l2 * a2
    h1, h2 = 0.15 * (1 + 0.15 * rng.standard_normal()), 0.15 * (1 + 0.15 * rng.standard_normal())
    bump = rng.normal(0.0, 0.02, 3) + np.array([0.0, 0.0, 0.03])
    # dense geometric path: straight out of cone 1, a cubic Bezier arc, straight into cone 2
    na, nb = 60, 400
    w = np.linspace(0.0, 1.0, na)
    seg_a = s1 + w[:, None] * (e1 - s1)
    sig = np.linspace(0.0, 1.0, nb)[1:-1]
    c1p, c2p = e1 + h1 * a1, e2 + h2 * a2
    bez = (
        ((1 - sig) ** 3)[:, None] * e1
        + (3 * (1 - sig) ** 2 * sig)[:, None] * c1p
        + (3 * (1 - sig) * sig**2)[:, None] * c2p
        + (sig**3)[:, None] * e2
    ) + (np.sin(np.pi * sig) ** 2)[:, None] * bump
    seg_c = e2 + w[:, None] * (s2 - e2)
    path = np.vstack([seg_a, bez, seg_c])
    smooth = sig * sig * (3 - 2 * sig)
    axes = np.vstack([np.tile(a1, (na, 1)), _slerp(a1, a2, smooth), np.tile(a2, (na, 1))])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    # minimum-jerk progress along the arc with a per-recording timing warp
    tau = np.clip((t - t[0] - rest) / (t[-1] - t[0] - 2 * rest), 0.0, 1.0)
    warp = rng.uniform(-timing_warp, timing_warp)
    tau_w = tau + warp * np.sin(2 * np.pi * tau) / (2 * np.pi)
    s = arc[-1] * (10 * tau_w**3 - 15 * tau_w**4 + 6 * tau_w**5)
    pos = np.column_stack([np.interp(s, arc, path[:, k]) for k in range(3)])
    u = np.column_stack([np.interp(s, arc, axes[:, k]) for k in range(3)])
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    # tremor: smooth low-frequency deviation vanishing at both ends (the peg is in the cones there)
    env = np.sin(np.pi * tau) ** 2
    for k in range(1, 4):
        pos += env[:, None] * np.sin(k * np.pi * tau)[:, None] * rng.normal(0.0, tremor / k, 3)
    x = np.column_stack([pos, pan_tilt_from_direction(u)])
    keys = {
        "exit": int(np.searchsorted(s, arc[na - 1])),
        "entry": int(np.searchsorted(s, arc[na + nb - 3])),
    }
    return x, keys


def peg_transport_task(
    n_samples: int = 200,
    duration: float = 5.0,
    rng: Any = 0,
    exit_length: float = 0.08,
    clearance: float = 0.003,
    tremor: float = 0.004,
    cones: Sequence[tuple[ConePose, ConePose]] | None = None,
    rest: float = 0.5,
    timing_warp: float = 0.25,
    cone1_turn: float = 0.25,
    cone1_shift: tuple[float, float, float] = (0.05, 0.05, 0.04),
) -> FrameTask:
    """Synthetic peg transport between two cones (Calinon et al. 2014, Sec. III; **synthetic**, see the module doc).

    Parameters
    ----------
    n_samples : int
        Samples per recording (all recordings share the time grid).
    duration : float
        Seconds per recording.
    rng : None, int or Generator
        Drives the cone poses and the human-like variations.
    exit_length : float
        Distance travelled along a cone's axis when leaving / entering it, m.
    clearance : float
        Standard deviation of the peg's offset across a cone's axis, m.
    tremor : float
        Amplitude of the smooth deviation in the middle of the motion, m.
    rest : float
        Seconds at rest in the cones at the start and at the end of a recording.
    cones : sequence of (ConePose, ConePose), optional
        The 10 situations (default: cone 1 fixed for recordings 1-8, both moved in 9-10).
    timing_warp : float
        Amplitude of the per-recording timing warp of the progress along the
        path (``tau + w sin(2 pi tau) / (2 pi)``, ``w`` uniform in +-timing_warp).
    cone1_turn, cone1_shift : float, (3,) floats
        How far cone 1 is moved in recordings 9-10, around its nominal pose:
        pan and tilt +- ``cone1_turn`` rad, position +- ``cone1_shift`` m.
        (An earlier version drew cone 1 around another centre, 7-17 cm and
        up to 0.65 rad away from the only pose seen in training.)

    Returns
    -------
    FrameTask
        ``train_idx = (0..5)``, ``test_idx = (6..9)``; ``meta`` holds ``cones``,
        per-recording key sample indices ``keys`` (``exit``, ``entry``) and ``exit_length``.
    """
    if int(n_samples) < 10:
        raise ValueError(f"n_samples must be >= 10, got {n_samples}")
    rng = check_rng(rng)
    situations = list(cones) if cones is not None else _default_cones(rng, float(cone1_turn), cone1_shift)
    t = np.linspace(0.0, float(duration), int(n_samples))
    demos, keys = [], []
    for c1, c2 in situations:
        x, k = _peg_recording(c1, c2, t, rng, exit_length, clearance, tremor, rest, timing_warp)
        demos.append(Demonstration(t=t.copy(), x=x, frames=(c1.frame("cone1"), c2.frame("cone2"))))
        keys.append(k)
    ds = DemoSet(tuple(demos), name="synthetic:peg-transport", units="m, rad", dt=float(t[1] - t[0]))
    n = len(demos)
    train = tuple(range(min(6, n)))
    test = tuple(range(min(6, n), n))
    return FrameTask("peg-transport", ds, train, test, {"cones": situations, "keys": keys, "exit_length": float(exit_length)})


def frame_passing_distances(P: np.ndarray, cone1: ConePose, cone2: ConePose, exit_length: float = 0.08) -> dict:
    """How closely a peg path passes the frames: geometric distances in m, independent of timing.

    ``start``: first point to cone 1's origin; ``exit``: closest approach of the
    path to cone 1's exit point ``p_1 + l a_1`` on its axis; ``entry``: the same
    for cone 2; ``end``: last point to cone 2's origin.  A recording passes at
    its clearance (a few mm); a path cutting the corner into a cone misses its
    entry point.

    Parameters
    ----------
    P : ndarray, shape (N, 3)
        Peg positions.
    cone1, cone2 : ConePose
    exit_length : float
        ``l``, the distance along the axes (the generator's ``exit_length``).

    Returns
    -------
    dict with keys ``start``, ``exit``, ``entry``, ``end``
    """
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1:
        raise ValueError(f"P must have shape (N, 3) with N >= 1, got {P.shape}")
    p1, p2 = np.asarray(cone1.position), np.asarray(cone2.position)
    e1 = p1 + exit_length * cone1.axis
    e2 = p2 + exit_length * cone2.axis
    return {
        "start": float(np.linalg.norm(P[0] - p1)),
        "exit": float(np.min(np.linalg.norm(P - e1, axis=1))),
        "entry": float(np.min(np.linalg.norm(P - e2, axis=1))),
        "end": float(np.linalg.norm(P[-1] - p2)),
    }


# ----------------------------------------------------------------------------- LASA
def _initial_direction(x: np.ndarray, fraction: float = 0.05) -> float:
    """Angle of the initial direction: first point farther than ``fraction`` of the path length."""
    seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.searchsorted(arc, fraction * arc[-1]))
    k = min(max(k, 1), len(x) - 1)
    v = x[k] - x[0]
    return float(np.arctan2(v[1], v[0]))


def lasa_frame_task(
    name: str = "Angle",
    n_samples: int = 100,
    demos: DemoSet | None = None,
    train_idx: Sequence[int] | None = None,
    hold: float = 0.1,
) -> FrameTask:
    """A LASA shape as a two-frame task: start frame (position, initial direction) and end frame.

    Each demonstration is resampled to ``n_samples`` points uniformly in its
    own time and put on a common time grid (the mean duration).

    Frames (output space, lifted with an untransformed time coordinate, eq. 7):
    the *start* frame sits at the demonstration's first point, rotated to its
    initial direction; the *end* frame sits at its last point with the world's
    orientation (LASA demonstrations all end at the attractor, the origin, and
    approach it from the same side: the end frame's orientation carries the
    shared approach direction; orienting it along each demonstration's final
    direction would throw that away).

    ``hold``: every demonstration is extended by ``hold`` times its duration at
    rest on its last point (LASA demonstrations stop at the attractor).  This
    is what makes the end frame *tight at late times*: a component's
    covariance given time is the same over the whole time span it covers, and
    without a rest phase the last component spans the final approach, where
    the end frame sees as much spread as the start frame; with it the last
    component sees the demonstrations at rest on the end frame's origin (zero
    spread there, large spread seen from the start frames), so the product of
    eq. (2) is dominated by the end frame and reproductions for moved start
    frames end on the end frame.

    Parameters
    ----------
    name : str
        LASA shape (loaded through :func:`lfdkit.datasets.load_lasa` unless ``demos`` is given).
    n_samples : int
        Samples of the motion (the rest phase adds ``round(hold * n_samples)`` more at the same step).
    demos : DemoSet, optional
        2-D demonstrations to use instead of loading LASA.
    train_idx : sequence of int, optional
        Default: all demonstrations but the last two; those are the test set.
    hold : float
        Rest phase appended at the end, as a fraction of the duration (>= 0; 0: none).
    """
    if demos is None:
        from lfdkit.datasets import load_lasa

        demos = load_lasa(name)
    if demos.n_dims != 2:
        raise ValueError(f"lasa_frame_task expects 2-D demonstrations, got {demos.n_dims}-D")
    n = int(n_samples)
    if n < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    hold = float(hold)
    if not hold >= 0.0:
        raise ValueError(f"hold must be a fraction >= 0 of the duration, got {hold!r}")
    n_hold = int(round(hold * n))
    dur = float(np.mean([d.duration for d in demos]))
    dt = dur / (n - 1)
    t = np.arange(n + n_hold) * dt
    out = []
    for d in demos:
        tau = (d.t - d.t[0]) / d.duration
        x = np.column_stack([np.interp(np.linspace(0, 1, n), tau, d.x[:, k]) for k in range(2)])
        start = TaskFrame(rotation_2d(_initial_direction(x)), x[0].copy(), "start")
        end = TaskFrame(np.eye(2), x[-1].copy(), "end")
        x = np.vstack([x, np.repeat(x[-1:], n_hold, axis=0)])
        out.append(Demonstration(t=t.copy(), x=x, frames=(start, end)))
    ds = DemoSet(tuple(out), name=f"lasa:{name}-frames", units=demos.units, dt=dt)
    m = len(out)
    tr = tuple(int(i) for i in train_idx) if train_idx is not None else tuple(range(max(1, m - 2)))
    te = tuple(i for i in range(m) if i not in tr)
    return FrameTask(f"lasa-{name}", ds, tr, te, {"hold": hold, "n_hold": n_hold})


def moved_start_frames(frames: FrameSet, angle: float, shift: Sequence[float], frame: int = 0) -> FrameSet:
    """Rotate frame ``frame`` (default: the start frame) by ``angle`` about its origin and translate it.

    Works on lifted 2-D frames (datapoints ``[t, x, y]``): the rotation acts on
    the position block, time is untouched.
    """
    A = frames.A.copy()
    b = frames.b.copy()
    d = frames.n_dims - 1
    R = np.eye(d)
    R[:2, :2] = rotation_2d(angle)
    A[:, frame, 1:, 1:] = R @ A[:, frame, 1:, 1:]
    b[:, frame, 1:] = b[:, frame, 1:] + np.asarray(shift, dtype=float)
    return FrameSet(A, b, frames.names)
