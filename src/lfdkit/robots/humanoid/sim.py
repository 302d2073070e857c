"""MuJoCo simulation of the HOAP-2-like humanoid seen as a black box: posture commands in, gyro readings out.

The subspace learner (:mod:`lfdkit.subspace`) needs no dynamic model of the
robot (Chalodhorn et al. 2007, 2010): it commands postures and reads the
torso gyroscope.  The torso height and tilt are exposed only for judging falls.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lfdkit.robots.humanoid.mjcf import humanoid_mjcf
from lfdkit.robots.humanoid.spec import JOINT_NAMES, HumanoidSpec

__all__ = ["HumanoidSim"]


@dataclass
class HumanoidSim:
    """MuJoCo simulation of the robot seen as a black box: posture in, gyroscope out.

    Parameters
    ----------
    spec : HumanoidSpec, optional
    control_dt : float, default 0.02
        Period of one posture command (the learner's time step); the physics
        runs ``round(control_dt / spec.timestep)`` steps per command.

    Notes
    -----
    :meth:`step` returns the gyro reading (rad/s, torso frame) averaged over
    the control period, as a servo-rate sensor filter would.
    """

    spec: HumanoidSpec = field(default_factory=HumanoidSpec)
    control_dt: float = 0.02

    def __post_init__(self) -> None:
        import mujoco

        from lfdkit.core.validation import check_positive

        check_positive(self.control_dt, "control_dt")
        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(humanoid_mjcf(self.spec))
        self.data = mujoco.MjData(self.model)
        self.n_substeps = max(1, int(round(self.control_dt / self.model.opt.timestep)))
        self.joint_names = JOINT_NAMES
        self.n_joints = len(JOINT_NAMES)
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self._vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self.joint_lower = self.model.jnt_range[[self.model.joint(n).id for n in JOINT_NAMES], 0].copy()
        self.joint_upper = self.model.jnt_range[[self.model.joint(n).id for n in JOINT_NAMES], 1].copy()
        sens = {n: self.model.sensor(n) for n in ("gyro", "accel", "torso_quat", "left_touch", "right_touch")}
        self._sadr = {n: (int(s.adr[0]), int(s.dim[0])) for n, s in sens.items()}
        self._torso = self.model.body("torso").id
        self._feet = (self.model.body("left_foot").id, self.model.body("right_foot").id)
        self.mass = float(self.model.body_subtreemass[self._torso])
        self._push_force = np.zeros(3)
        self._push_left = 0
        self.time = 0.0
        self.reset()
        self.standing_height = self.torso_height()

    # -- commands ----------------------------------------------------------------------
    def clip_posture(self, posture: np.ndarray) -> np.ndarray:
        """Clip a posture (J,) to the joint ranges."""
        return np.clip(posture, self.joint_lower, self.joint_upper)

    def reset(self, posture: np.ndarray | None = None, settle_s: float = 0.3) -> np.ndarray:
        """Put the robot in ``posture`` with both soles on the floor, hold it ``settle_s`` s, return the gyro."""
        m, d = self.model, self.data
        self._mj.mj_resetData(m, d)  # also clears data.xfrc_applied
        self._push_left = 0
        q = np.zeros(self.n_joints) if posture is None else self._check_posture(posture)
        q = self.clip_posture(q)
        d.qpos[self._qadr] = q
        d.ctrl[:] = q
        self._mj.mj_kinematics(m, d)
        # tilt the whole robot so that the soles are level on average, then lower it onto the floor
        from scipy.spatial.transform import Rotation

        feet = Rotation.from_matrix(np.stack([d.xmat[f].reshape(3, 3) for f in self._feet])).mean()
        yaw = feet.as_euler("ZYX")[0]
        level = Rotation.from_euler("Z", yaw) * feet.inv()  # root rotation that levels the feet, yaw kept
        d.qpos[3:7] = level.as_quat(scalar_first=True)
        self._mj.mj_kinematics(m, d)
        lowest = min(self._sole_min_z(fid) for fid in self._feet)
        d.qpos[2] -= lowest - 1e-4
        self._mj.mj_forward(m, d)
        self.time = 0.0
        gyro = np.zeros(3)
        for _ in range(max(0, int(round(settle_s / self.control_dt)))):
            gyro = self.step(q)
        self.time = 0.0
        return gyro

    def _sole_min_z(self, foot_body: int) -> float:
        m, d = self.model, self.data
        gid = [g for g in range(m.ngeom) if m.geom_bodyid[g] == foot_body][0]
        R = d.geom_xmat[gid].reshape(3, 3)
        half = m.geom_size[gid]
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        return float(np.min(d.geom_xpos[gid, 2] + corners @ R[2]))

    def _check_posture(self, posture) -> np.ndarray:
        from lfdkit.core.validation import check_array

        return check_array(posture, "posture", shape=(self.n_joints,))

    def step(self, posture: np.ndarray) -> np.ndarray:
        """Command a posture (J,) for one control period; return the mean gyro reading (3,) in rad/s."""
        q = np.asarray(posture, dtype=np.float64)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            q = self._check_posture(posture)
        self.data.ctrl[:] = self.clip_posture(q)
        a, n = self._sadr["gyro"]
        acc = np.zeros(3)
        for _ in range(self.n_substeps):
            if self._push_left:  # a force from push() acts during this physics step
                self.data.xfrc_applied[self._torso, :3] = self._push_force
                self._push_left -= 1
                self._mj.mj_step(self.model, self.data)
                if not self._push_left:
                    self.data.xfrc_applied[self._torso, :3] = 0.0
            else:
                self._mj.mj_step(self.model, self.data)
            acc += self.data.sensordata[a : a + n]
        self.time += self.n_substeps * self.model.opt.timestep
        return acc / self.n_substeps

    def push(self, force: np.ndarray, duration: float) -> float:
        """Apply a constant force (3,) in newtons, world frame, at the torso's centre of mass.

        The force acts during the next ``round(duration / timestep)`` physics
        steps (at least one), over as many :meth:`step` calls as that takes; a
        new push replaces one still acting, :meth:`reset` cancels it.  Returns the
        duration actually applied (s), so the impulse is ``force * returned``.
        """
        from lfdkit.core.validation import check_array, check_positive

        f = check_array(force, "force", shape=(3,))
        check_positive(duration, "duration")
        self._push_force = f.copy()
        self._push_left = max(1, int(round(float(duration) / self.model.opt.timestep)))
        return self._push_left * float(self.model.opt.timestep)

    # -- observations (for judging, not for the learner) --------------------------------
    def gyro(self) -> np.ndarray:
        a, n = self._sadr["gyro"]
        return self.data.sensordata[a : a + n].copy()

    def foot_contacts(self) -> np.ndarray:
        """Touch-sensor normal forces (left, right) in newtons."""
        return np.array([self.data.sensordata[self._sadr[k][0]] for k in ("left_touch", "right_touch")])

    def torso_height(self) -> float:
        """Height of the pelvis origin above the floor (m)."""
        return float(self.data.xpos[self._torso, 2])

    def torso_tilt(self) -> float:
        """Angle between the torso's up axis and the world's up axis (radians)."""
        zz = float(self.data.xmat[self._torso].reshape(3, 3)[2, 2])
        return float(np.arccos(np.clip(zz, -1.0, 1.0)))

    def torso_xy(self) -> np.ndarray:
        return self.data.xpos[self._torso, :2].copy()

    def torso_heading(self) -> float:
        """Yaw of the torso's forward axis (radians)."""
        R = self.data.xmat[self._torso].reshape(3, 3)
        return float(np.arctan2(R[1, 0], R[0, 0]))

    def com_velocity(self) -> np.ndarray:
        """Velocity (3,) of the whole robot's centre of mass, world frame (m/s)."""
        self._mj.mj_subtreeVel(self.model, self.data)
        return self.data.subtree_linvel[self._torso].copy()

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def body_positions(self) -> dict[str, np.ndarray]:
        """World positions of every body (for stick-figure drawings)."""
        return {self.model.body(i).name: self.data.xpos[i].copy() for i in range(1, self.model.nbody)}

    def is_fallen(self, height_fraction: float = 0.7, max_tilt_rad: float = np.deg2rad(30.0)) -> bool:
        """Fall rule: torso below 70 % of standing height or tilted more than 30 degrees."""
        return self.torso_height() < height_fraction * self.standing_height or self.torso_tilt() > max_tilt_rad
