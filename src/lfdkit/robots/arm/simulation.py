"""MuJoCo model of a simulated arm and its velocity-tracking torque controller.

:class:`ArmSimulation` holds the MuJoCo model of an :class:`~lfdkit.robots.arm.setup.ArmSetup`
(:func:`lfdkit.robots.arm.mjcf.build_model`) and its state.  :func:`tracking_torque`
is the torque-level controller that executes joint velocity references; like
the controller of the SEDS-on-neoDavid thesis it has no position term:

    u = h(q, qdot) + D_j qdot + M(q) [qddot_ref + K_v (qdot_ref - qdot)] + T M(q) q3_ref

``h`` gravity + Coriolis (``qfrc_bias``), ``D_j`` the joint damping, ``M`` the
joint-space inertia, ``K_v`` the velocity gain, ``T`` the actuator lag (the jerk
feed-forward inverts the first-order lag).  With velocity-only references
``qddot_ref = q3_ref = 0``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.perturbations import ForcePush
from lfdkit.core.validation import check_array
from lfdkit.robots.arm.mjcf import build_model
from lfdkit.robots.arm.setup import ArmSetup

__all__ = ["ArmSimulation", "tracking_torque"]


class ArmSimulation:
    """MuJoCo model and data of an :class:`ArmSetup` (the model is static, the data is the state)."""

    def __init__(self, setup: ArmSetup) -> None:
        import mujoco

        self._mj = mujoco
        self.setup = setup
        self.model = build_model(
            setup.chain, link_masses=setup.link_masses, damping=setup.damping, armature=setup.armature,
            torque_limits=setup.torque_limits, actuator_lag=setup.actuator_lag, timestep=setup.timestep,
            gravity=setup.gravity, locked=setup.locked(), name=setup.name,
        )
        self.data = mujoco.MjData(self.model)
        self.site = self.model.site("tool").id
        self.tool_body = int(self.model.site_bodyid[self.site])
        self.n = self.model.nv
        act = setup.active
        self.damping = setup.damping[act]
        self.torque_limits = setup.torque_limits[act]
        self._M = np.zeros((self.n, self.n))

    def reset(self, q0: Any = None) -> None:
        """Set the active joints to ``q0`` (default ``q_home``) at rest, motors holding gravity."""
        q0 = self.setup.q_home if q0 is None else check_array(q0, "q0", shape=(self.n,))
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        mj.mj_forward(self.model, self.data)
        if self.model.na:
            self.data.act[:] = np.clip(self.data.qfrc_bias, -self.torque_limits, self.torque_limits)
        self.data.ctrl[:] = self.data.act if self.model.na else np.clip(self.data.qfrc_bias, -self.torque_limits, self.torque_limits)
        mj.mj_forward(self.model, self.data)

    def forward(self) -> None:
        """Recompute kinematics, inertia and bias forces at the current state (``mj_forward``)."""
        self._mj.mj_forward(self.model, self.data)

    def mass_matrix(self) -> np.ndarray:
        """Joint-space inertia M(q) (n, n) at the last :meth:`forward`."""
        self._mj.mj_fullM(self.model, self.data, self._M)
        return self._M

    def step(self, ctrl: np.ndarray, n_steps: int = 1, push: ForcePush | None = None) -> None:
        """Hold the motor command ``ctrl`` (n,) for ``n_steps`` physics steps.

        ``push`` applies its force at the tool point in the steps whose time ``t``
        satisfies ``push.t <= t < push.t + push.duration``.
        """
        d = self.data
        d.ctrl[:] = ctrl
        force = None if push is None else check_array(push.force, "ForcePush.force", shape=(3,))
        for _ in range(n_steps):
            d.qfrc_applied[:] = 0.0
            if force is not None and push.t <= d.time < push.t + push.duration:
                self._mj.mj_applyFT(self.model, d, force, np.zeros(3), d.site_xpos[self.site].copy(), self.tool_body, d.qfrc_applied)
            self._mj.mj_step(self.model, d)
        d.qfrc_applied[:] = 0.0


def tracking_torque(
    M: np.ndarray, bias: np.ndarray, qdot: np.ndarray, qdot_ref: np.ndarray, Kv: np.ndarray,
    qddot_ref: np.ndarray | None = None, q3_ref: np.ndarray | None = None, lag: float = 0.0,
    damping: np.ndarray | None = None,
) -> np.ndarray:
    """Motor command of the velocity-tracking controller (module docstring), shape (n,).

    ``u = bias + damping qdot + M (qddot_ref + Kv (qdot_ref - qdot)) + lag M q3_ref``.
    """
    acc = Kv * (qdot_ref - qdot)
    if qddot_ref is not None:
        acc = acc + qddot_ref
    u = bias + M @ acc
    if damping is not None:
        u = u + damping * qdot
    if q3_ref is not None and lag > 0:
        u = u + lag * (M @ q3_ref)
    return u
