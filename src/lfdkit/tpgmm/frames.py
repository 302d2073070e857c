"""Task frames {A_{n,j}, b_{n,j}} and the D x N x P tensor dataset (Calinon et al. 2014, Sec. II-A and eq. 7).

Notation (shared by :mod:`lfdkit.tpgmm`): a datapoint ``xi = [t, x]`` has ``D``
dimensions (time first, then the ``d = D - 1`` output dimensions), ``P`` frames
observe it and a frame maps its local coordinates ``u`` to global ones by
``xi = A u + b``.  A frame is *fixed* (one ``(A, b)``) or *moving* (one per time
step).  Observing a demonstration from frame ``j`` gives
``X^(j)_n = A_{n,j}^-1 (xi_n - b_{n,j})``; stacking all frames gives the tensor
dataset of shape ``(N, P, D)`` (the D x N x P tensor of Calinon et al. 2014, samples first here).

A :class:`FrameSet` holds ``P`` frames over ``T`` time steps as arrays
``A (T, P, D, D)`` and ``b (T, P, D)``; ``T = 1`` for fixed frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfdkit.core.demonstration import DemoSet, TaskFrame
from lfdkit.core.validation import check_array

__all__ = [
    "FrameSet",
    "MAX_FRAME_CONDITION",
    "lift_time",
    "block_frame",
    "rotation_2d",
    "rotation_from_pan_tilt",
    "pan_tilt_from_direction",
    "observe_in_frames",
    "tensor_dataset",
    "frames_of_demos",
]

MAX_FRAME_CONDITION = 1e10
"""Largest accepted condition number of a frame's linear part ``A``; above it ``A`` counts as singular."""


@dataclass(frozen=True, eq=False)
class FrameSet:
    """``P`` task frames over ``T`` time steps (``T = 1``: fixed frames).

    Parameters
    ----------
    A : ndarray, shape (T, P, D, D)
        Linear parts (columns: the frame's basis vectors), invertible.
    b : ndarray, shape (T, P, D)
        Origins.
    names : tuple of str
        One label per frame (may be empty).
    """

    A: np.ndarray
    b: np.ndarray
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        A = check_array(self.A, "frames A", ndim=4)
        t, p, d, d2 = A.shape
        if d != d2 or p < 1 or t < 1:
            raise ValueError(f"frames A must have shape (T, P, D, D) with T, P >= 1, got {A.shape}")
        b = check_array(self.b, "frames b", shape=(t, p, d))
        names = tuple(str(n) for n in self.names)
        if names and len(names) != p:
            raise ValueError(f"frames names must give one name per frame ({p}), got {len(names)}")
        cond = np.linalg.cond(A.reshape(-1, d, d)).reshape(t, p)
        bad = ~(cond < MAX_FRAME_CONDITION)
        if bad.any():
            n, j = (int(i) for i in np.argwhere(bad)[0])
            label = names[j] if names else str(j)
            raise ValueError(
                f"frame {label!r} has a singular A at time step {n} (condition number {cond[n, j]:.3g}, "
                f"must be below {MAX_FRAME_CONDITION:.0e}); a frame's basis vectors must be independent"
            )
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "names", names)

    @property
    def n_steps(self) -> int:
        """Number of time steps T (1 for fixed frames)."""
        return self.A.shape[0]

    @property
    def n_frames(self) -> int:
        """Number of frames P."""
        return self.A.shape[1]

    @property
    def n_dims(self) -> int:
        """Dimension D of the space the frames act on."""
        return self.A.shape[2]

    @property
    def is_moving(self) -> bool:
        """True when the frames hold more than one time step."""
        return self.n_steps > 1

    def at(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(A (P, D, D), b (P, D))`` at time step ``n`` (the last step is held beyond the end)."""
        i = min(int(n), self.n_steps - 1)
        return self.A[i], self.b[i]

    def expand(self, n_steps: int) -> FrameSet:
        """Broadcast fixed frames to ``n_steps`` steps; moving frames must already have that many."""
        if self.n_steps == n_steps:
            return self
        if self.n_steps != 1:
            raise ValueError(f"moving frames have {self.n_steps} time steps, cannot use them for {n_steps} steps")
        A = np.broadcast_to(self.A, (n_steps,) + self.A.shape[1:]).copy()
        b = np.broadcast_to(self.b, (n_steps,) + self.b.shape[1:]).copy()
        return FrameSet(A, b, self.names)

    def hold(self, n: int) -> FrameSet:
        """Fixed frames equal to the frames at step ``n`` (the situation as known at step n)."""
        A, b = self.at(n)
        return FrameSet(A[None], b[None], self.names)

    @classmethod
    def from_task_frames(
        cls, frames: Sequence[TaskFrame], n_dims: int | None = None, time_input: bool = True
    ) -> FrameSet:
        """Build a frame set from :class:`~lfdkit.core.TaskFrame` objects.

        Frames given in the output space (``d x d``) are lifted to the datapoint
        space ``[t, x]`` with time left untransformed (Calinon et al. 2014, eq. 7) when
        ``time_input`` is true; frames already ``D x D`` are used as given.

        Parameters
        ----------
        frames : sequence of TaskFrame
            P frames, each fixed (A (d, d)) or moving (A (T, d, d)); moving frames must share T.
        n_dims : int, optional
            Expected datapoint dimension D.
        time_input : bool
            Whether the datapoints carry time as their first coordinate.
        """
        frames = tuple(frames)
        if not frames:
            raise ValueError("at least one task frame is needed, got 0")
        for f in frames:
            if not isinstance(f, TaskFrame):
                raise ValueError(f"frames must be TaskFrame objects, got {type(f).__name__}")
        steps = {f.A.shape[0] for f in frames if f.is_moving}
        if len(steps) > 1:
            raise ValueError(f"moving frames must all have the same number of time steps, got {sorted(steps)}")
        t = steps.pop() if steps else 1
        As, bs = [], []
        for f in frames:
            A = f.A if f.is_moving else f.A[None]
            b = f.b if f.is_moving else f.b[None]
            A = np.broadcast_to(A, (t,) + A.shape[1:])
            b = np.broadcast_to(b, (t,) + b.shape[1:])
            d = A.shape[-1]
            if time_input and (n_dims is None or d == n_dims - 1):
                A, b = lift_time(A, b)
            As.append(A)
            bs.append(b)
        dims = {a.shape[-1] for a in As}
        if len(dims) != 1:
            raise ValueError(f"all frames must act on the same dimension, got {sorted(dims)}")
        if n_dims is not None and dims != {n_dims}:
            raise ValueError(
                f"frames must act on the {n_dims}-D datapoints (or their {n_dims - 1}-D outputs), got {dims.pop()}-D"
            )
        return cls(np.stack(As, axis=1), np.stack(bs, axis=1), tuple(f.name for f in frames))

    def to_task_frames(self) -> tuple[TaskFrame, ...]:
        """The frames as :class:`~lfdkit.core.TaskFrame` objects (in the datapoint space)."""
        names = self.names or tuple(str(j) for j in range(self.n_frames))
        if self.is_moving:
            return tuple(TaskFrame(self.A[:, j], self.b[:, j], names[j]) for j in range(self.n_frames))
        return tuple(TaskFrame(self.A[0, j], self.b[0, j], names[j]) for j in range(self.n_frames))


def lift_time(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prepend an untransformed time coordinate: ``A -> blockdiag(1, A)``, ``b -> [0, b]`` (eq. 7).

    Parameters
    ----------
    A : ndarray, shape (..., d, d)
    b : ndarray, shape (..., d)

    Returns
    -------
    A_lifted : ndarray, shape (..., d + 1, d + 1)
    b_lifted : ndarray, shape (..., d + 1)
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    d = A.shape[-1]
    out_A = np.zeros(A.shape[:-2] + (d + 1, d + 1))
    out_A[..., 0, 0] = 1.0
    out_A[..., 1:, 1:] = A
    out_b = np.zeros(b.shape[:-1] + (d + 1,))
    out_b[..., 1:] = b
    return out_A, out_b


def block_frame(
    position: np.ndarray,
    rotation: np.ndarray | None = None,
    shift: np.ndarray | None = None,
    name: str = "",
) -> TaskFrame:
    """The block frame of Calinon et al. 2014, eq. (7), in the output space (time is added by :func:`lift_time`).

    ``A = blockdiag(R, I)``, ``b = [p, r]``: positions are rotated and
    translated, extra coordinates (pan-tilt angles) are shifted by ``r``.

    Parameters
    ----------
    position : array_like, shape (m,)
        Frame origin ``p``.
    rotation : array_like, shape (m, m), optional
        Frame orientation ``R`` (identity when omitted).
    shift : array_like, shape (s,), optional
        Shift ``r`` of the extra coordinates (e.g. the frame's pan-tilt angles).
    name : str

    Returns
    -------
    frame : TaskFrame with A of shape (m + s, m + s)
    """
    p = check_array(position, "position", ndim=1)
    m = p.shape[0]
    R = np.eye(m) if rotation is None else check_array(rotation, "rotation", shape=(m, m))
    r = np.zeros(0) if shift is None else check_array(shift, "shift", ndim=1)
    s = r.shape[0]
    A = np.eye(m + s)
    A[:m, :m] = R
    return TaskFrame(A, np.concatenate([p, r]), name)


def rotation_2d(angle: float) -> np.ndarray:
    """Planar rotation matrix of ``angle`` radians, shape (2, 2)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def rotation_from_pan_tilt(pan: float, tilt: float) -> np.ndarray:
    """``R = R_y(tilt) R_x(pan)``, shape (3, 3): its third column is the direction of (pan, tilt).

    The pan-tilt convention of :mod:`lfdkit.tpgmm`: a unit direction
    ``u = R_y(tilt) R_x(pan) e_z = (cos(pan) sin(tilt), -sin(pan), cos(pan) cos(tilt))``,
    regular around the vertical (singular for ``u`` along +-y).
    """
    cp, sp, ct, st = np.cos(pan), np.sin(pan), np.cos(tilt), np.sin(tilt)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    Ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    return Ry @ Rx


def pan_tilt_from_direction(u: np.ndarray) -> np.ndarray:
    """Pan-tilt angles of unit directions (inverse of :func:`rotation_from_pan_tilt`'s third column).

    Parameters
    ----------
    u : ndarray, shape (..., 3)

    Returns
    -------
    angles : ndarray, shape (..., 2)
        ``(pan, tilt) = (atan2(-u_y, sqrt(u_x^2 + u_z^2)), atan2(u_x, u_z))``.
    """
    u = np.asarray(u, dtype=float)
    rho = np.hypot(u[..., 0], u[..., 2])
    return np.stack([np.arctan2(-u[..., 1], rho), np.arctan2(u[..., 0], u[..., 2])], axis=-1)


def observe_in_frames(xi: np.ndarray, frames: FrameSet) -> np.ndarray:
    """Observe datapoints from every frame: ``X^(j)_n = A_{n,j}^-1 (xi_n - b_{n,j})``.

    Parameters
    ----------
    xi : ndarray, shape (N, D)
        Datapoints in the global frame.
    frames : FrameSet
        Fixed (T = 1) or moving with T = N.

    Returns
    -------
    X : ndarray, shape (N, P, D)
        The demonstration seen from each frame (one slice of the tensor dataset).
    """
    xi = check_array(xi, "xi", ndim=2)
    n, d = xi.shape
    if frames.n_dims != d:
        raise ValueError(f"frames act on {frames.n_dims}-D points, the datapoints are {d}-D")
    if frames.n_steps not in (1, n):
        raise ValueError(f"moving frames have {frames.n_steps} time steps, the demonstration has {n} samples")
    diff = xi[:, None, :] - frames.b  # (N, P, D)
    A = np.broadcast_to(frames.A, (n,) + frames.A.shape[1:])
    return np.linalg.solve(A, diff[..., None])[..., 0]


def frames_of_demos(demos: DemoSet, time_input: bool = True) -> list[FrameSet]:
    """The frames attached to each demonstration (``Demonstration.frames``) as FrameSets."""
    out = []
    counts = [len(d.frames) for d in demos]
    if min(counts) == 0:
        i = counts.index(0)
        raise ValueError(f"demonstration {i} carries no task frames; pass frames explicitly")
    if len(set(counts)) != 1:
        raise ValueError(f"every demonstration must have the same number of frames, got counts {counts}")
    for d in demos:
        out.append(FrameSet.from_task_frames(d.frames, n_dims=d.n_dims + int(time_input), time_input=time_input))
    return out


def tensor_dataset(
    demos: DemoSet,
    frames: Sequence[FrameSet] | None = None,
    time_input: bool = True,
    allow_unequal_lengths: bool = False,
) -> np.ndarray:
    """The tensor dataset of Calinon et al. 2014, Sec. II-A: every demonstration observed from every frame.

    Parameters
    ----------
    demos : DemoSet
        M demonstrations; datapoints are ``[t, x]`` (``time_input``) or ``x``.
    frames : sequence of FrameSet, optional
        One per demonstration (default: the frames attached to the demonstrations).
    time_input : bool
        Put the time stamps first in each datapoint.
    allow_unequal_lengths : bool
        Accept demonstrations of different lengths (otherwise they must be aligned first).

    Returns
    -------
    X : ndarray, shape (sum N_m, P, D)
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    lengths = [d.n_samples for d in demos]
    if not allow_unequal_lengths and len(set(lengths)) != 1:
        raise ValueError(
            f"demonstrations must have the same number of samples (aligned in time), got lengths {lengths}; "
            "align them first (lfdkit.core.preprocessing.dtw_align or downsample to a common length)"
        )
    if frames is None:
        frames = frames_of_demos(demos, time_input)
    frames = list(frames)
    if len(frames) != len(demos):
        raise ValueError(f"frames must give one FrameSet per demonstration ({len(demos)}), got {len(frames)}")
    counts = [f.n_frames for f in frames]
    if len(set(counts)) != 1:
        raise ValueError(f"every demonstration must be observed from the same number of frames, got {counts}")
    parts = []
    for i, (d, f) in enumerate(zip(demos, frames)):
        if not isinstance(f, FrameSet):
            raise ValueError(f"frames[{i}] must be a FrameSet, got {type(f).__name__}")
        xi = np.column_stack([d.t, d.x]) if time_input else d.x
        parts.append(observe_in_frames(xi, f))
    return np.concatenate(parts, axis=0)
