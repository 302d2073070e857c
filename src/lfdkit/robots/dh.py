"""Serial chains described by Denavit-Hartenberg tables: forward kinematics and geometric Jacobians.

Conventions
-----------
A table row is ``(a, alpha, d, theta_offset)`` for one revolute joint, lengths
in metres, angles in radians.

* ``convention="standard"`` (distal, Spong / Corke ``'standard'``): the link
  transform is ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` with ``theta = q + offset``,
  and joint ``i`` rotates about the z axis of frame ``i - 1``.
* ``convention="modified"`` (proximal, Craig): ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``,
  and joint ``i`` rotates about the z axis of frame ``i``.

The chain is an immutable model; joint configurations are passed to its
methods (``chain.forward_kinematics(q)``, ``chain.jacobian(q)``).  All methods
take a single configuration ``q (n,)`` or a batch ``(..., n)``.

The geometric Jacobian ``J (6, n)`` stacks the linear velocity of the tool
point (rows 0-2) over the angular velocity (rows 3-5), both in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array

__all__ = ["DHChain", "wam", "WAM_DH_TABLE"]

WAM_DH_TABLE = np.array(
    [
        # a,      alpha,      d,     theta offset
        [0.0, -np.pi / 2, 0.0, 0.0],
        [0.0, np.pi / 2, 0.0, 0.0],
        [0.045, -np.pi / 2, 0.55, 0.0],
        [-0.045, np.pi / 2, 0.0, 0.0],
        [0.0, -np.pi / 2, 0.3, 0.0],
        [0.0, np.pi / 2, 0.0, 0.0],
        [0.0, 0.0, 0.06, 0.0],
    ]
)
"""Barrett WAM 7-DOF, standard D-H (Barrett's published kinematics; base at the shoulder, tool plate at d7 = 0.06 m)."""

WAM_JOINT_LIMITS = np.array(
    [[-2.6, 2.6], [-2.0, 2.0], [-2.8, 2.8], [-0.9, 3.1], [-4.76, 1.24], [-1.6, 1.6], [-3.0, 3.0]]
)
"""Published WAM joint ranges in radians (metadata only; nothing here enforces them)."""


@dataclass(frozen=True, eq=False)
class DHChain:
    """A serial chain of revolute joints given by a D-H table.

    Parameters
    ----------
    table : array_like, shape (n, 4)
        Rows ``(a, alpha, d, theta_offset)``.
    name : str
    convention : {"standard", "modified"}
    base : array_like, shape (4, 4), optional
        Transform of the chain's base in the world (identity by default).
    tool : array_like, shape (4, 4), optional
        Transform of the tool in the last link frame (identity by default).
    joint_limits : array_like, shape (n, 2), optional
        Metadata.
    """

    table: np.ndarray
    name: str = ""
    convention: str = "standard"
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    joint_limits: np.ndarray | None = None

    def __post_init__(self) -> None:
        table = check_array(self.table, "D-H table", shape=(None, 4))
        if table.shape[0] < 1:
            raise ValueError("a D-H table needs at least one row")
        if self.convention not in ("standard", "modified"):
            raise ValueError(f"convention must be 'standard' or 'modified', got {self.convention!r}")
        object.__setattr__(self, "table", table)
        object.__setattr__(self, "base", check_array(self.base, "base", shape=(4, 4)))
        object.__setattr__(self, "tool", check_array(self.tool, "tool", shape=(4, 4)))
        if self.joint_limits is not None:
            object.__setattr__(self, "joint_limits", check_array(self.joint_limits, "joint_limits", shape=(table.shape[0], 2)))

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.table.shape[0]

    def _check_q(self, q: Any) -> np.ndarray:
        q = check_array(q, "q")
        if q.ndim < 1 or q.shape[-1] != self.n_joints:
            raise ValueError(f"q must have shape (..., {self.n_joints}) for {self.name or 'this chain'}, got {q.shape}")
        return q

    def link_transforms(self, q: Any) -> np.ndarray:
        """Transforms of the base, every link frame and the tool: shape (..., n + 2, 4, 4).

        Entry 0 is ``base``, entry ``i`` (1..n) the frame after joint ``i``,
        entry ``n + 1`` the tool frame.
        """
        q = self._check_q(q)
        a, alpha, d, off = self.table.T
        theta = q + off
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = np.cos(alpha), np.sin(alpha)
        shape = q.shape[:-1]
        n = self.n_joints
        T = np.zeros(shape + (n, 4, 4))
        if self.convention == "standard":
            # Rz(theta) Tz(d) Tx(a) Rx(alpha)
            T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
            T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
            T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
        else:
            # Rx(alpha) Tx(a) Rz(theta) Tz(d)
            T[..., 0, 0], T[..., 0, 1], T[..., 0, 3] = ct, -st, a
            T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
            T[..., 2, 0], T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = st * sa, ct * sa, ca, ca * d
        T[..., 3, 3] = 1.0
        out = np.empty(shape + (n + 2, 4, 4))
        cur = np.broadcast_to(self.base, shape + (4, 4))
        out[..., 0, :, :] = cur
        for i in range(n):
            cur = cur @ T[..., i, :, :]
            out[..., i + 1, :, :] = cur
        out[..., n + 1, :, :] = cur @ self.tool
        return out

    def forward_kinematics(self, q: Any) -> np.ndarray:
        """Tool pose in the world, shape (4, 4) or (..., 4, 4)."""
        return self.link_transforms(q)[..., -1, :, :]

    def jacobian(self, q: Any) -> np.ndarray:
        """Geometric Jacobian of the tool point, shape (6, n) or (..., 6, n): linear over angular velocity."""
        Ts = self.link_transforms(q)
        n = self.n_joints
        if self.convention == "standard":
            frames = Ts[..., 0:n, :, :]  # joint i rotates about z of frame i - 1
        else:
            frames = Ts[..., 1 : n + 1, :, :]  # joint i rotates about z of frame i
        z = frames[..., :3, 2]  # (..., n, 3)
        o = frames[..., :3, 3]
        p_tool = Ts[..., -1, :3, 3]
        lin = np.cross(z, p_tool[..., None, :] - o)
        return np.concatenate([np.swapaxes(lin, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)


def wam(tool_length: float = 0.0) -> DHChain:
    """The Barrett WAM 7-DOF arm (standard D-H, :data:`WAM_DH_TABLE`).

    Parameters
    ----------
    tool_length : float
        Extra offset of the tool point along the last z axis (e.g. a held peg), metres.
    """
    tool = np.eye(4)
    tool[2, 3] = float(tool_length)
    return DHChain(WAM_DH_TABLE.copy(), name="Barrett WAM", convention="standard", tool=tool, joint_limits=WAM_JOINT_LIMITS.copy())
