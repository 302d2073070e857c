"""Orientation demonstrations from the DeepMimic clips (adapter over :mod:`lfdkit.datasets.mocap`).

A *segment* orientation is the world rotation of a body part, composed along
the DeepMimic humanoid's chain (root -> chest -> shoulder -> elbow, root -> hip
-> knee); hinges (knee, elbow) rotate about their local ``z`` axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lfdkit.datasets.mocap import MocapClip, load_deepmimic_clip
from lfdkit.stats import quaternion as quat

__all__ = ["SEGMENTS", "segment_orientation", "mocap_orientation_demos", "ORIENTATION_SETS"]

SEGMENTS: dict[str, tuple[str, ...]] = {
    "pelvis": (),
    "chest": ("chest",),
    "head": ("chest", "neck"),
    "right_upper_arm": ("chest", "right_shoulder"),
    "right_forearm": ("chest", "right_shoulder", "right_elbow"),
    "left_upper_arm": ("chest", "left_shoulder"),
    "left_forearm": ("chest", "left_shoulder", "left_elbow"),
    "right_thigh": ("right_hip",),
    "right_shin": ("right_hip", "right_knee"),
    "left_thigh": ("left_hip",),
    "left_shin": ("left_hip", "left_knee"),
}
"""Segment name -> joints composed after the root rotation."""

ORIENTATION_SETS: dict[str, tuple[tuple[str, ...], str, str]] = {
    "turn_left_pelvis": (("turn_left0", "turn_left1"), "pelvis", "full"),
    "turn_right_pelvis": (("turn_right0", "turn_right1"), "pelvis", "full"),
    "punch_right_forearm": (("punch",), "right_forearm", "out"),
    "kick_right_shin": (("kick",), "right_shin", "out"),
}
"""Benchmark sets: name -> (clips, segment, stroke)."""


def segment_orientation(clip: MocapClip, segment: str) -> np.ndarray:
    """World orientation of a body segment over a clip, unit quaternions of shape (T, 4).

    ``q = q_root (x) q_j1 (x) q_j2 ...`` along the chain of :data:`SEGMENTS`, a hinge
    angle ``a`` entering as ``(cos a/2, 0, 0, sin a/2)``; the signs are made continuous.
    """
    if segment not in SEGMENTS:
        raise ValueError(f"unknown segment {segment!r}; expected one of {sorted(SEGMENTS)}")
    q = np.asarray(clip.root_rot, dtype=float)
    for joint in SEGMENTS[segment]:
        local = np.asarray(clip.joints[joint], dtype=float)
        if local.ndim == 1:  # hinge about local z
            local = np.c_[np.cos(local / 2), np.zeros((len(local), 2)), np.sin(local / 2)]
        q = quat.quat_multiply(q, local)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return quat.make_continuous(q)


def mocap_orientation_demos(clips: Sequence[str], segment: str, stroke: str = "full") -> tuple[list[np.ndarray], float]:
    """Orientation demonstrations of one segment from DeepMimic clips.

    Parameters
    ----------
    clips : sequence of str
        Clip names of :func:`lfdkit.datasets.mocap.load_deepmimic_clip`.
    segment : str
        A key of :data:`SEGMENTS`.
    stroke : {"full", "out"}
        ``"full"``: the whole clip; ``"out"``: from the start to the frame
        farthest (in rotation angle) from the start, a reaching-like stroke.

    Returns
    -------
    demos : list of ndarray, each (T_j, 4)
    dt : float
        The clips' frame period (the first clip's).
    """
    if stroke not in ("full", "out"):
        raise ValueError(f"stroke must be 'full' or 'out', got {stroke!r}")
    demos, dt = [], None
    for name in clips:
        clip = load_deepmimic_clip(name)
        q = segment_orientation(clip, segment)
        if stroke == "out":
            ang = quat.rotation_angle(q, q[0])
            q = q[: int(np.argmax(ang)) + 1]
        demos.append(q)
        dt = float(clip.frame_dt) if dt is None else dt
    return demos, dt
