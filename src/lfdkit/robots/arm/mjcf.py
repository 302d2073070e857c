"""MJCF (MuJoCo XML) models generated from D-H chains.

Each joint ``i`` of a chain is written as ``F_pre_i Rz(q_i) F_post_i`` with
``F_pre = I``, ``F_post = Rz(offset) Tz(d) Tx(a) Rx(alpha)`` (standard D-H) or
``F_pre = Rx(alpha) Tx(a)``, ``F_post = Rz(offset) Tz(d)`` (modified).  Body
``i`` sits at ``F_post_{i-1} F_pre_i`` in its parent (the base for the first one)
with a hinge about its own z axis; a site ``tool`` sits at ``F_post_n T_tool`` in
the last body, so MuJoCo's kinematics reproduce the chain's exactly (the tests
compare ``mj_jacSite`` with :meth:`DHChain.jacobian`).

Links are capsules along the D-H segments with an explicit inertia (a solid
rod of the link's mass along the segment, a sphere for zero-length links);
joints have limits (from ``chain.joint_limits``), viscous damping and rotor
armature; every joint has a torque motor (``general`` actuator with
``dyntype="filter"``: a first-order lag ``tau_dot = (u - tau) / T``) whose
command and force are limited.  Locked joints (a :class:`ReducedChain`) become
fixed rotations of their body.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive
from lfdkit.robots.dh import DHChain

__all__ = ["mjcf_from_chain", "build_model", "joint_frames"]


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _tr(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def joint_frames(chain: DHChain) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``(F_pre, F_post)``: the fixed transforms before and after each joint rotation (4 x 4 each)."""
    pre, post = [], []
    for a, alpha, d, off in chain.table:
        if chain.convention == "standard":
            pre.append(np.eye(4))
            post.append(_rz(off) @ _tr(z=d) @ _tr(x=a) @ _rx(alpha))
        else:
            pre.append(_rx(alpha) @ _tr(x=a))
            post.append(_rz(off) @ _tr(z=d))
    return pre, post


def _quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def _fmt(v: Any) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _rod_inertia(m: float, p0: np.ndarray, p1: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """COM and full inertia (ixx iyy izz ixy ixz iyz) of a solid rod from p0 to p1 (a sphere if short)."""
    com = 0.5 * (p0 + p1)
    L = float(np.linalg.norm(p1 - p0))
    if L < 1e-6:
        i = 0.4 * m * radius**2
        I = np.eye(3) * i
    else:
        u = (p1 - p0) / L
        I_ax = 0.5 * m * radius**2
        I_perp = m * (3 * radius**2 + L**2) / 12.0
        I = I_perp * (np.eye(3) - np.outer(u, u)) + I_ax * np.outer(u, u)
    return com, np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _per_joint(value: Any, n: int, name: str, positive: bool = True) -> np.ndarray:
    arr = check_array(value, name)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},) (one per joint), got {arr.shape}")
    if positive and np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    return arr


def mjcf_from_chain(
    chain: DHChain,
    link_masses: Any = 1.0,
    link_radius: float = 0.03,
    damping: Any = 0.5,
    armature: Any = 0.02,
    torque_limits: Any = 30.0,
    actuator_lag: float = 0.01,
    timestep: float = 1e-3,
    gravity: Any = (0.0, 0.0, -9.81),
    locked: dict[int, float] | None = None,
    integrator: str = "implicitfast",
    name: str | None = None,
) -> str:
    """MJCF text of a D-H chain with torque motors.

    Parameters
    ----------
    chain : DHChain
    link_masses : float or array_like (n,)
        kg per link (the last link also carries the tool segment).
    link_radius : float
        Capsule radius (m), also used for the rod inertias.
    damping, armature : float or array_like (n,)
        Joint viscous damping (N m s / rad) and rotor inertia (kg m^2).
    torque_limits : float or array_like (n,)
        Motor torque limits (N m); both the command and the lagged force are clipped.
    actuator_lag : float
        Time constant ``T`` of the first-order actuator lag (s); 0 gives direct torque motors.
    timestep : float
        Physics step (s).
    gravity : array_like (3,)
    locked : dict {joint index: angle}, optional
        Joints without a hinge, fixed at the given angle (rad).
    integrator : str
        MuJoCo integrator ("implicitfast", "Euler", "RK4", "implicit").
    name : str, optional

    Returns
    -------
    str
        MJCF XML; hinge joints ``j1..jn`` (1-based chain indices, locked ones
        absent), actuators ``m1..``, site ``tool``, bodies ``link1..linkn``.
    """
    if not isinstance(chain, DHChain):
        raise ValueError(f"chain must be a DHChain, got {type(chain).__name__}")
    n = chain.n_joints
    masses = _per_joint(link_masses, n, "link_masses")
    damp = _per_joint(damping, n, "damping")
    arm = _per_joint(armature, n, "armature")
    tlim = _per_joint(torque_limits, n, "torque_limits")
    if np.any(tlim <= 0) or np.any(masses <= 0):
        raise ValueError("torque_limits and link_masses must be > 0")
    check_positive(link_radius, "link_radius")
    check_positive(timestep, "timestep")
    check_positive(actuator_lag, "actuator_lag", strict=False)
    g = check_array(gravity, "gravity", shape=(3,))
    locked = dict(locked or {})
    for j in locked:
        if not 0 <= int(j) < n:
            raise ValueError(f"locked joint indices must be in 0..{n - 1}, got {j}")
    pre, post = joint_frames(chain)
    lim = chain.joint_limits
    out = [
        f'<mujoco model="{name or chain.name or "dh_chain"}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{timestep:.10g}" gravity="{_fmt(g)}" integrator="{integrator}"/>',
        '  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.7 0.7 0.7"/></visual>',
        '  <default><geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/></default>',
        "  <worldbody>",
        '    <light pos="0 0 3" dir="0 0 -1" diffuse="0.5 0.5 0.5"/>',
        f'    <body name="base" pos="{_fmt(chain.base[:3, 3])}" quat="{_fmt(_quat(chain.base[:3, :3]))}">',
        f'      <geom type="cylinder" size="{1.5 * link_radius:.6g} {0.5 * link_radius:.6g}" rgba="0.3 0.3 0.3 1"/>',
    ]
    indent = "      "
    parent_post = np.eye(4)
    for i in range(n):
        F = parent_post @ pre[i]
        if i in locked:
            F = F @ _rz(float(locked[i]))
        out.append(f'{indent}<body name="link{i + 1}" pos="{_fmt(F[:3, 3])}" quat="{_fmt(_quat(F[:3, :3]))}">')
        indent += "  "
        nxt = post[i] @ (pre[i + 1] if i + 1 < n else chain.tool)
        pts = [np.zeros(3), post[i][:3, 3], nxt[:3, 3]]
        com, I = _rod_inertia(masses[i], pts[0], pts[2], link_radius)
        out.append(f'{indent}<inertial pos="{_fmt(com)}" mass="{masses[i]:.6g}" fullinertia="{_fmt(I)}"/>')
        if i not in locked:
            rng = ""
            if lim is not None:
                rng = f' range="{lim[i, 0]:.10g} {lim[i, 1]:.10g}"'
            out.append(
                f'{indent}<joint name="j{i + 1}" type="hinge" axis="0 0 1" damping="{damp[i]:.6g}" '
                f'armature="{arm[i]:.6g}"{rng}/>'
            )
        out.append(f'{indent}<geom type="sphere" size="{1.2 * link_radius:.6g}" rgba="0.2 0.4 0.8 1"/>')
        for p0, p1 in zip(pts[:-1], pts[1:]):
            if np.linalg.norm(p1 - p0) > 1e-6:
                out.append(f'{indent}<geom type="capsule" fromto="{_fmt(p0)} {_fmt(p1)}" size="{link_radius:.6g}"/>')
        if i == n - 1:
            out.append(f'{indent}<site name="tool" pos="{_fmt(nxt[:3, 3])}" quat="{_fmt(_quat(nxt[:3, :3]))}" size="0.015" rgba="1 0.2 0.2 1"/>')
        parent_post = post[i]
    for i in range(n):
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    out += [
        "    </body>",
        '    <body name="target" mocap="true"><geom type="sphere" size="0.02" rgba="0.1 0.8 0.2 0.6"/></body>',
        "  </worldbody>",
        "  <actuator>",
    ]
    for i in range(n):
        if i in locked:
            continue
        dyn = f'dyntype="filter" dynprm="{actuator_lag:.6g}" ' if actuator_lag > 0 else ""
        out.append(
            f'    <general name="m{i + 1}" joint="j{i + 1}" {dyn}gainprm="1" ctrlrange="{-tlim[i]:.6g} {tlim[i]:.6g}" '
            f'forcerange="{-tlim[i]:.6g} {tlim[i]:.6g}"/>'
        )
    out += ["  </actuator>", "</mujoco>"]
    return "\n".join(out) + "\n"


def build_model(chain: DHChain, **kwargs: Any) -> Any:
    """``mujoco.MjModel`` of :func:`mjcf_from_chain` (same keyword arguments)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(mjcf_from_chain(chain, **kwargs))
