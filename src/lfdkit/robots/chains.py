"""Ready kinematic chains (iCub arms, Barrett WAM), user D-H tables, and joint / row selection.

D-H tables in the convention of the iCub tables
-----------------------------------------------
The iCub arm tables of the closed-loop DMP thesis (METU 2010, Tables B.1 / B.2)
write a row as ``(d, r, theta, alpha)``: ``d`` the offset along the previous z
axis, ``r`` the distance from the previous z axis (``a`` in most texts),
``theta`` the rotation about the previous z axis and ``alpha`` the rotation
about the previous x axis -- the *standard* (distal) convention, link
transform ``Rz(theta) Tz(d) Tx(r) Rx(alpha)``, with ``theta = q + theta_offset``.
:func:`chain_from_table` converts such a table (lengths in mm or m, angles in
degrees or radians) to a :class:`~lfdkit.robots.DHChain` (rows ``(a, alpha, d,
offset)``).  A last row with only ``d`` (the tables' "Origin of the Wrist", whose
``theta`` and ``alpha`` are "X") becomes the tool transform ``Tz(d)``.

Note on Tables B.1/B.2: their ``theta`` column holds 84, 39, 59, -95,
160.8, 100, 106 degrees.  These coincide with bounds of the iCub joint ranges
(torso yaw up to 84 deg, torso roll 39, torso pitch 59, shoulder pitch down to
-95.5, shoulder roll 160.8, shoulder yaw 100, elbow 106), so they are probably
joint limits that slipped into the offset column of the thesis.  lfdkit takes the
table literally (they are offsets: ``q = 0`` is the configuration at those
angles); the chain's geometry -- and so the workspace, FK and Jacobians up to a
shift of ``q`` -- does not depend on this choice.

Locked joints and selected rows
-------------------------------
:class:`ReducedChain` keeps a subset of the joints active and holds the others at
fixed values (in the SEDS-on-neoDavid thesis the torso and joints 6-7 of neoDavid
were fixed, leaving a 3 x 5 position Jacobian); its methods take the active joints only and
return the selected rows of the Jacobian and of its derivatives.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array
from lfdkit.robots.derivatives import ChainKinematics, chain_kinematics, select_rows
from lfdkit.robots.dh import DHChain, wam

__all__ = [
    "ICUB_RIGHT_ARM_TABLE",
    "ICUB_LEFT_ARM_TABLE",
    "ICUB_JOINT_NAMES",
    "DH_COLUMNS",
    "chain_from_table",
    "icub_arm",
    "ReducedChain",
    "reduce_chain",
    "get_robot",
    "ROBOTS",
]

DH_COLUMNS = ("d", "r", "theta", "alpha")
"""Column order of the iCub D-H tables (closed-loop DMP thesis, METU 2010, Appendix B)."""

ICUB_JOINT_NAMES = (
    "torso_yaw", "torso_roll", "torso_pitch", "shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
)

ICUB_RIGHT_ARM_TABLE = np.array(
    [
        # d (mm),  r (mm),  theta (deg), alpha (deg)      -- Table B.1 of the METU 2010 thesis
        [0.0, 32.0, 84.0, 90.0],  # 0 torso yaw
        [0.0, 0.0, 39.0, 90.0],  # 1 torso roll
        [-143.3, -23.264, 59.0, 90.0],  # 2 torso pitch
        [-107.74, 0.0, -95.0, 90.0],  # 3 shoulder pitch
        [0.0, 0.0, 160.8, -90.0],  # 4 shoulder roll
        [-152.2, 0.0, 100.0, -90.0],  # 5 shoulder yaw
        [0.0, 15.0, 106.0, 90.0],  # 6 elbow
        [-137.3, 0.0, np.nan, np.nan],  # 7 origin of the wrist (theta, alpha "X")
    ]
)
"""iCub right arm with torso (Table B.1 of the METU 2010 thesis): rows ``(d mm, r mm, theta deg, alpha deg)``."""

ICUB_LEFT_ARM_TABLE = np.array(
    [
        [0.0, 32.0, 84.0, 90.0],  # Table B.2 of the METU 2010 thesis
        [0.0, 0.0, 39.0, 90.0],
        [-143.3, 23.264, 59.0, -90.0],
        [107.74, 0.0, -95.0, -90.0],
        [0.0, 0.0, 160.8, 90.0],
        [152.2, 0.0, 100.0, -90.0],
        [0.0, -15.0, 106.0, 90.0],
        [137.3, 0.0, np.nan, np.nan],  # Table B.2 stops at the elbow; mirrored wrist row
    ]
)
"""iCub left arm with torso (Table B.2 of the METU 2010 thesis; the wrist row, missing there, mirrors B.1's)."""

# rough iCub link masses (kg) for the simulation: torso links, upper arm, forearm
ICUB_LINK_MASSES = np.array([1.8, 0.6, 3.0, 0.3, 0.3, 0.9, 0.55])
WAM_LINK_MASSES = np.array([10.77, 3.87, 1.80, 2.40, 0.12, 0.42, 0.07])
"""Barrett WAM link masses in kg (Barrett's published inertial parameters, rounded)."""


def _columns_from_mapping(table: Mapping) -> np.ndarray:
    keys = {str(k).lower(): k for k in table}
    if "a" in keys and "r" not in keys:
        keys["r"] = keys["a"]
    missing = [c for c in DH_COLUMNS if c not in keys]
    if missing:
        raise ValueError(
            f"D-H table must have the columns {list(DH_COLUMNS)} ('a' is accepted for 'r'), "
            f"missing {missing}; got columns {list(table)}"
        )
    cols = [check_array(table[keys[c]], f"D-H column {c!r}", ndim=1, allow_nonfinite=True) for c in DH_COLUMNS]
    n = {c.shape[0] for c in cols}
    if len(n) != 1:
        raise ValueError(f"D-H columns must have equal lengths, got {[c.shape[0] for c in cols]}")
    return np.column_stack(cols)


def chain_from_table(
    table: Any,
    name: str = "",
    length_unit: str = "m",
    angle_unit: str = "rad",
    columns: Sequence[str] = DH_COLUMNS,
    base: Any = None,
    joint_limits: Any = None,
) -> DHChain:
    """A :class:`DHChain` from a D-H table in the convention of the iCub tables (METU 2010 thesis, Appendix B).

    Parameters
    ----------
    table : array_like (n, 4) or mapping of column name -> (n,) values
        Rows ``(d, r, theta_offset, alpha)`` (column order ``columns``), or a
        mapping (e.g. a dict or a structured record) with keys ``d``, ``r`` (or
        ``a``), ``theta``, ``alpha``.  A last row whose ``theta`` and ``alpha``
        are NaN is a fixed tool offset (``Tz(d) Tx(r)``).
    name : str
    length_unit : {"m", "mm"}
    angle_unit : {"rad", "deg"}
    columns : sequence of 4 str
        Order of the columns of an array table (a permutation of ``d, r, theta, alpha``).
    base : array_like (4, 4), optional
    joint_limits : array_like (n, 2), optional
        In radians (``q``, not ``theta``).

    Returns
    -------
    DHChain
        Standard convention, rows ``(a=r, alpha, d, offset=theta)`` in metres and radians.
    """
    if length_unit not in ("m", "mm"):
        raise ValueError(f"length_unit must be 'm' or 'mm', got {length_unit!r}")
    if angle_unit not in ("rad", "deg"):
        raise ValueError(f"angle_unit must be 'rad' or 'deg', got {angle_unit!r}")
    if isinstance(table, Mapping):
        rows = _columns_from_mapping(table)
    else:
        cols = [str(c).lower() for c in columns]
        if sorted(cols) != sorted(DH_COLUMNS):
            raise ValueError(f"columns must be a permutation of {list(DH_COLUMNS)}, got {list(columns)}")
        arr = check_array(table, "D-H table", ndim=2, allow_nonfinite=True)
        if arr.shape[1] != 4:
            raise ValueError(
                f"D-H table must have 4 columns {list(columns)}, got {arr.shape[1]} columns (shape {arr.shape})"
            )
        rows = arr[:, [cols.index(c) for c in DH_COLUMNS]]
    if rows.shape[0] < 1:
        raise ValueError("a D-H table needs at least one row")
    ls = 1e-3 if length_unit == "mm" else 1.0
    an = np.pi / 180.0 if angle_unit == "deg" else 1.0
    tool = np.eye(4)
    last = rows[-1]
    if np.isnan(last[2]) and np.isnan(last[3]):
        tool[2, 3] = last[0] * ls
        tool[0, 3] = last[1] * ls
        rows = rows[:-1]
        if rows.shape[0] < 1:
            raise ValueError("a D-H table needs at least one joint row besides the tool row")
    if not np.isfinite(rows).all():
        bad = np.argwhere(~np.isfinite(rows))[0]
        raise ValueError(
            f"D-H table entries must be finite (only a last tool row may have theta and alpha missing), "
            f"got a missing value in row {bad[0]}, column {DH_COLUMNS[bad[1]]!r}"
        )
    d, r, th, al = rows.T
    dh = np.column_stack([r * ls, al * an, d * ls, th * an])
    return DHChain(dh, name=name, convention="standard", base=np.eye(4) if base is None else base, tool=tool,
                   joint_limits=joint_limits)


def icub_arm(side: str = "right", torso: bool = True) -> DHChain | "ReducedChain":
    """The iCub arm of the closed-loop DMP thesis (METU 2010, Tables B.1 / B.2), 7 joints: torso yaw/roll/pitch + 4 arm joints.

    Parameters
    ----------
    side : {"right", "left"}
    torso : bool, default True
        With ``False`` the three torso joints are locked at 0 and a
        :class:`ReducedChain` of the 4 arm joints is returned.

    Returns
    -------
    DHChain (or ReducedChain)
        The tool point is the origin of the wrist; coordinates are those of the
        iCub root frame (Appendix B: x left, y up, z outwards; metres).
    """
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    table = ICUB_RIGHT_ARM_TABLE if side == "right" else ICUB_LEFT_ARM_TABLE
    lim = np.tile([-np.pi, np.pi], (7, 1))
    chain = chain_from_table(table, name=f"iCub {side} arm", length_unit="mm", angle_unit="deg", joint_limits=lim)
    if torso:
        return chain
    return reduce_chain(chain, active=[3, 4, 5, 6], q_locked=np.zeros(7))


@dataclass(frozen=True, eq=False)
class ReducedChain:
    """A chain with some joints locked and some Jacobian rows selected.

    Parameters
    ----------
    chain : DHChain
    active : sequence of int
        Indices (0-based) of the joints that move.
    q_locked : array_like, shape (n,)
        Full configuration; the entries of the locked joints are used.
    rows : {"full", "position", "orientation"} or sequence of int
    """

    chain: DHChain
    active: np.ndarray
    q_locked: np.ndarray
    rows: Any = "full"
    name: str = field(default="")

    def __post_init__(self) -> None:
        n = self.chain.n_joints
        act = np.asarray(self.active)
        if act.ndim != 1 or act.size == 0 or not np.issubdtype(act.dtype, np.integer):
            raise ValueError(f"active must be a non-empty list of joint indices, got {self.active!r}")
        if act.min() < 0 or act.max() >= n or len(set(act.tolist())) != act.size:
            raise ValueError(f"active must hold distinct joint indices in 0..{n - 1}, got {act.tolist()}")
        object.__setattr__(self, "active", np.sort(act))
        object.__setattr__(self, "q_locked", check_array(self.q_locked, "q_locked", shape=(n,)))
        select_rows(self.rows)
        if not self.name:
            object.__setattr__(self, "name", self.chain.name)

    @property
    def n_joints(self) -> int:
        """Number of active joints."""
        return int(self.active.size)

    @property
    def n_rows(self) -> int:
        """Number of selected Jacobian rows m."""
        return int(np.arange(6)[select_rows(self.rows)].size)

    @property
    def joint_limits(self) -> np.ndarray | None:
        lim = self.chain.joint_limits
        return None if lim is None else lim[self.active]

    def full_q(self, q: Any) -> np.ndarray:
        """Full configuration (..., n) from active joints (..., n_active)."""
        q = check_array(q, "q")
        if q.ndim < 1 or q.shape[-1] != self.n_joints:
            raise ValueError(f"q must have shape (..., {self.n_joints}) (the active joints of {self.name}), got {q.shape}")
        out = np.broadcast_to(self.q_locked, q.shape[:-1] + (self.chain.n_joints,)).copy()
        out[..., self.active] = q
        return out

    def _full_rate(self, qd: Any, name: str, like: np.ndarray) -> np.ndarray:
        qd = check_array(qd, name)
        if qd.shape != like.shape:
            raise ValueError(f"{name} must have shape {like.shape}, got {qd.shape}")
        out = np.zeros(qd.shape[:-1] + (self.chain.n_joints,))
        out[..., self.active] = qd
        return out

    def forward_kinematics(self, q: Any) -> np.ndarray:
        """Tool pose (..., 4, 4) for active joints ``q (..., n_active)``."""
        return self.chain.forward_kinematics(self.full_q(q))

    def jacobian(self, q: Any) -> np.ndarray:
        """Selected rows and active columns of the geometric Jacobian, shape (..., m, n_active)."""
        return self.kinematics(q).J

    def kinematics(self, q: Any, qdot: Any = None, qddot: Any = None) -> ChainKinematics:
        """Pose, Jacobian, ``J_dot`` and ``J_ddot`` of the reduced chain (see :func:`chain_kinematics`)."""
        q = check_array(q, "q")
        qf = self.full_q(q)
        qdf = None if qdot is None else self._full_rate(qdot, "qdot", q)
        qddf = None if qddot is None else self._full_rate(qddot, "qddot", q)
        k = chain_kinematics(self.chain, qf, qdf, qddf, self.rows)
        a = self.active
        return ChainKinematics(
            k.pose, k.J[..., a], None if k.J_dot is None else k.J_dot[..., a], None if k.J_ddot is None else k.J_ddot[..., a]
        )


def reduce_chain(chain: DHChain, active: Sequence[int] | None = None, q_locked: Any = None, rows: Any = "full") -> ReducedChain:
    """A :class:`ReducedChain` of ``chain`` (all joints active and zeros locked by default)."""
    n = chain.n_joints
    active = np.arange(n) if active is None else np.asarray(active)
    return ReducedChain(chain, active, np.zeros(n) if q_locked is None else q_locked, rows)


ROBOTS = ("icub-right", "icub-left", "wam")


def get_robot(spec: str, **kwargs: Any) -> DHChain:
    """Chain by name: ``"icub-right"``, ``"icub-left"``, ``"wam"``, or a path to a CSV/NPZ D-H table.

    A CSV file has a header row naming the columns (``d, r, theta, alpha``; lengths
    in metres and angles in radians unless the header says e.g. ``d_mm`` /
    ``theta_deg``); an NPZ file has one array per column.
    """
    if spec == "icub-right":
        return icub_arm("right")
    if spec == "icub-left":
        return icub_arm("left")
    if spec == "wam":
        return wam(**kwargs)
    from pathlib import Path

    path = Path(spec)
    if not path.exists():
        raise ValueError(f"robot must be one of {list(ROBOTS)} or a path to a D-H table (.csv/.npz), got {spec!r}")
    if path.suffix == ".npz":
        with np.load(path) as z:
            table = {k: z[k] for k in z.files}
    else:
        with open(path) as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
        data = np.atleast_2d(np.genfromtxt(path, delimiter=",", skip_header=1))
        if data.shape[1] != len(header):
            raise ValueError(f"{path}: header has {len(header)} columns, data has {data.shape[1]}")
        table = {h: data[:, i] for i, h in enumerate(header)}
    length_unit = "mm" if any(k.lower().endswith("_mm") for k in table) else "m"
    angle_unit = "deg" if any(k.lower().endswith("_deg") for k in table) else "rad"
    table = {k.lower().replace("_mm", "").replace("_deg", "").replace("_rad", "").replace("_m", ""): v for k, v in table.items()}
    return chain_from_table(table, name=path.stem, length_unit=length_unit, angle_unit=angle_unit)
