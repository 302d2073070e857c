"""A small HOAP-2-like humanoid in MuJoCo: MJCF generator, black-box wrapper and mocap retargeting.

The robot has HOAP-2's proportions (about 0.5 m tall, about 7 kg) and joint
layout: 6-DOF legs (hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle
roll) and 4-DOF arms (shoulder pitch, shoulder roll, shoulder yaw, elbow).
Every joint is driven by a position servo (proportional gain, joint damping,
reflected rotor inertia and a torque limit).  The torso carries a 3-axis
gyroscope; each sole carries a touch sensor.

Frames: world z up, robot facing +x, +y to its left.  All joint frames are
aligned with the world in the zero posture (standing straight, arms down), so
a pitch joint turns about +y, a roll joint about +x and a yaw joint about +z.

The learner of :mod:`lfdkit.subspace` treats :class:`HumanoidSim` as a black
box (seed 001: "dynamic model is not required"): posture commands in, gyro
readings out.  The torso height and tilt are exposed only for judging falls.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "HumanoidSpec",
    "JOINT_NAMES",
    "LEG_JOINTS",
    "ARM_JOINTS",
    "humanoid_mjcf",
    "HumanoidSim",
    "RetargetedMotion",
    "retarget_deepmimic",
    "level_ankles",
    "frontal_hip_roll",
    "lipm_sway",
    "leg_ik",
]

_SIDES = ("left", "right")
_SOLE_FORWARD = 0.012  # the sole's centre is this far ahead of the ankle axis (m)
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
JOINT_NAMES: tuple[str, ...] = tuple(f"{s}_{j}" for s in _SIDES for j in LEG_JOINTS) + tuple(
    f"{s}_{j}" for s in _SIDES for j in ARM_JOINTS
)
"""The 20 actuated joints, in actuator order."""

_AXES = {
    "hip_yaw": "0 0 1",
    "hip_roll": "1 0 0",
    "hip_pitch": "0 1 0",
    "knee": "0 1 0",
    "ankle_pitch": "0 1 0",
    "ankle_roll": "1 0 0",
    "shoulder_pitch": "0 1 0",
    "shoulder_roll": "1 0 0",
    "shoulder_yaw": "0 0 1",
    "elbow": "0 1 0",
}

# joint ranges (radians) for the left side; the right side mirrors roll / yaw
_RANGES_LEFT = {
    "hip_yaw": (-0.8, 0.8),
    "hip_roll": (-0.4, 0.8),
    "hip_pitch": (-1.8, 0.6),
    "knee": (0.0, 2.3),
    "ankle_pitch": (-1.0, 1.0),
    "ankle_roll": (-0.5, 0.5),
    "shoulder_pitch": (-3.0, 1.5),
    "shoulder_roll": (-0.2, 1.6),
    "shoulder_yaw": (-1.6, 1.6),
    "elbow": (-2.3, 0.0),
}


def _joint_range(name: str) -> tuple[float, float]:
    side, joint = name.split("_", 1)
    lo, hi = _RANGES_LEFT[joint]
    if side == "right" and joint in ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll", "shoulder_yaw"):
        lo, hi = -hi, -lo
    return lo, hi


@dataclass(frozen=True)
class HumanoidSpec:
    """Geometry, masses and servo parameters of the HOAP-2-like robot (SI units).

    Defaults give a 0.53 m tall, 7.0 kg robot whose legs are 0.24 m from hip
    to ankle.  Servo torque limits follow the size of HOAP-2's geared DC
    servos (a few newton-metres).  ``leg_kv`` / ``arm_kv`` add a velocity term
    to the (torque-limited) servo; ``foot_condim = 4`` adds torsional sole
    friction (``torsional_friction``, m).  Both default off: with them on the
    measured nominal walk was no more stable (see the bench notes).
    """

    torso_size: tuple[float, float, float] = (0.09, 0.14, 0.15)
    torso_mass: float = 2.8
    head_radius: float = 0.045
    head_mass: float = 0.45
    hip_offset: tuple[float, float] = (0.039, -0.035)  # lateral, vertical from the pelvis origin
    thigh_length: float = 0.12
    shin_length: float = 0.12
    thigh_mass: float = 0.65
    shin_mass: float = 0.45
    hip_link_mass: float = 0.15
    foot_size: tuple[float, float, float] = (0.12, 0.075, 0.015)
    foot_mass: float = 0.25
    ankle_height: float = 0.035  # ankle axis above the sole
    shoulder_offset: tuple[float, float] = (0.085, 0.13)  # lateral, vertical from the pelvis origin
    upper_arm_length: float = 0.09
    forearm_length: float = 0.09
    upper_arm_mass: float = 0.2
    forearm_mass: float = 0.15
    leg_kp: float = 100.0
    arm_kp: float = 20.0
    leg_torque: float = 6.0
    arm_torque: float = 2.0
    leg_damping: float = 3.0
    arm_damping: float = 0.5
    leg_kv: float = 0.0
    arm_kv: float = 0.0
    armature: float = 0.004
    friction: float = 1.0
    foot_condim: int = 3
    torsional_friction: float = 0.02
    timestep: float = 0.002



def humanoid_mjcf(spec: HumanoidSpec | None = None) -> str:
    """MJCF text of the robot on a flat floor.

    Parameters
    ----------
    spec : HumanoidSpec, optional

    Returns
    -------
    xml : str
        Load with ``mujoco.MjModel.from_xml_string``.
    """
    s = spec or HumanoidSpec()
    tx, ty, tz = s.torso_size
    fx, fy, fz = s.foot_size
    hy, hz = s.hip_offset
    sy, sz = s.shoulder_offset
    leg_len = s.thigh_length + s.shin_length
    pelvis_z = -hz + leg_len + s.ankle_height

    def joint(name: str) -> str:
        lo, hi = _joint_range(name)
        kind = name.split("_", 1)[1]
        damping = s.leg_damping if kind in LEG_JOINTS else s.arm_damping
        return f'<joint name="{name}" axis="{_AXES[kind]}" range="{lo:.4f} {hi:.4f}" damping="{damping}"/>'

    def leg(side: str) -> str:
        y = hy if side == "left" else -hy
        p = side
        return f"""
      <body name="{p}_hip" pos="0 {y:.4f} {hz:.4f}">
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        {joint(p + "_hip_yaw")}
        <body name="{p}_hip_roll_link" pos="0 0 0">
          <inertial pos="0 0 0" mass="{s.hip_link_mass}" diaginertia="1e-4 1e-4 1e-4"/>
          {joint(p + "_hip_roll")}
          <body name="{p}_thigh" pos="0 0 0">
            {joint(p + "_hip_pitch")}
            <geom name="{p}_thigh" type="capsule" fromto="0 0 -0.01 0 0 {-s.thigh_length + 0.01:.4f}" size="0.025" mass="{s.thigh_mass}"/>
            <body name="{p}_shin" pos="0 0 {-s.thigh_length:.4f}">
              {joint(p + "_knee")}
              <geom name="{p}_shin" type="capsule" fromto="0 0 -0.01 0 0 {-s.shin_length + 0.01:.4f}" size="0.022" mass="{s.shin_mass}"/>
              <body name="{p}_ankle" pos="0 0 {-s.shin_length:.4f}">
                <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                {joint(p + "_ankle_pitch")}
                <body name="{p}_foot" pos="0 0 0">
                  {joint(p + "_ankle_roll")}
                  <geom name="{p}_foot" type="box" pos="{_SOLE_FORWARD} 0 {-s.ankle_height + fz / 2:.4f}" size="{fx / 2:.4f} {fy / 2:.4f} {fz / 2:.4f}" mass="{s.foot_mass}" condim="{s.foot_condim}" friction="{s.friction} {s.torsional_friction} 0.001"/>
                  <site name="{p}_sole" type="box" pos="{_SOLE_FORWARD} 0 {-s.ankle_height:.4f}" size="{fx / 2 + 0.005:.4f} {fy / 2 + 0.005:.4f} 0.006" rgba="1 0 0 0.3"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>"""

    def arm(side: str) -> str:
        y = sy if side == "left" else -sy
        p = side
        return f"""
      <body name="{p}_shoulder" pos="0 {y:.4f} {sz:.4f}">
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        {joint(p + "_shoulder_pitch")}
        <body name="{p}_shoulder_roll_link" pos="0 0 0">
          <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
          {joint(p + "_shoulder_roll")}
          <body name="{p}_upper_arm" pos="0 0 0">
            {joint(p + "_shoulder_yaw")}
            <geom name="{p}_upper_arm" type="capsule" fromto="0 0 -0.01 0 0 {-s.upper_arm_length:.4f}" size="0.018" mass="{s.upper_arm_mass}"/>
            <body name="{p}_forearm" pos="0 0 {-s.upper_arm_length:.4f}">
              {joint(p + "_elbow")}
              <geom name="{p}_forearm" type="capsule" fromto="0 0 -0.01 0 0 {-s.forearm_length:.4f}" size="0.016" mass="{s.forearm_mass}"/>
            </body>
          </body>
        </body>
      </body>"""

    actuators = []
    for name in JOINT_NAMES:
        is_leg = name.split("_", 1)[1] in LEG_JOINTS
        kp = s.leg_kp if is_leg else s.arm_kp
        tau = s.leg_torque if is_leg else s.arm_torque
        kv = s.leg_kv if is_leg else s.arm_kv
        lo, hi = _joint_range(name)
        actuators.append(
            f'<position name="{name}" joint="{name}" kp="{kp}" kv="{kv}" forcerange="{-tau} {tau}" ctrlrange="{lo:.4f} {hi:.4f}"/>'
        )
    act = "\n    ".join(actuators)
    return f"""<mujoco model="hoap2_like">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{s.timestep}" integrator="implicitfast"/>
  <default>
    <joint armature="{s.armature}" frictionloss="0.01"/>
    <geom contype="1" conaffinity="1" condim="3" friction="{s.friction} 0.02 0.001" rgba="0.75 0.75 0.8 1"/>
  </default>
  <visual><global offwidth="640" offheight="480"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.85 0.85 0.85" rgb2="0.7 0.7 0.7"/>
    <material name="grid" texture="grid" texrepeat="20 20"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="20 20 0.1" material="grid"/>
    <body name="torso" pos="0 0 {pelvis_z:.4f}">
      <freejoint name="root"/>
      <geom name="pelvis" type="box" pos="0 0 0" size="{tx / 2:.4f} {ty / 2 - 0.01:.4f} 0.02" mass="0.01" contype="0" conaffinity="0"/>
      <geom name="torso" type="box" pos="0 0 {tz / 2:.4f}" size="{tx / 2:.4f} {ty / 2:.4f} {tz / 2:.4f}" mass="{s.torso_mass}" rgba="0.3 0.4 0.7 1"/>
      <geom name="head" type="sphere" pos="0 0 {tz + s.head_radius + 0.01:.4f}" size="{s.head_radius}" mass="{s.head_mass}" rgba="0.3 0.4 0.7 1"/>
      <site name="imu" pos="0 0 {tz / 2:.4f}" size="0.01"/>
      {leg("left")}{leg("right")}{arm("left")}{arm("right")}
    </body>
  </worldbody>
  <contact>
    <exclude body1="torso" body2="left_thigh"/>
    <exclude body1="torso" body2="right_thigh"/>
    <exclude body1="torso" body2="left_upper_arm"/>
    <exclude body1="torso" body2="right_upper_arm"/>
    <exclude body1="left_thigh" body2="right_thigh"/>
  </contact>
  <actuator>
    {act}
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accel" site="imu"/>
    <framequat name="torso_quat" objtype="site" objname="imu"/>
    <touch name="left_touch" site="left_sole"/>
    <touch name="right_touch" site="right_sole"/>
  </sensor>
</mujoco>
"""


# --- the black-box simulator ---------------------------------------------------------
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
        self._mj.mj_resetData(m, d)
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
            self._mj.mj_step(self.model, self.data)
            acc += self.data.sensordata[a : a + n]
        self.time += self.n_substeps * self.model.opt.timestep
        return acc / self.n_substeps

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

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def body_positions(self) -> dict[str, np.ndarray]:
        """World positions of every body (for stick-figure drawings)."""
        return {self.model.body(i).name: self.data.xpos[i].copy() for i in range(1, self.model.nbody)}

    def is_fallen(self, height_fraction: float = 0.7, max_tilt_rad: float = np.deg2rad(30.0)) -> bool:
        """The benchmark's fall rule: torso below 70 % of standing height or tilted more than 30 degrees."""
        return self.torso_height() < height_fraction * self.standing_height or self.torso_tilt() > max_tilt_rad


# --- retargeting human motion capture ------------------------------------------------------
@dataclass(frozen=True)
class RetargetedMotion:
    """Joint-angle trajectories of the robot obtained from a mocap clip.

    Attributes
    ----------
    t : ndarray, shape (T,)
    angles : ndarray, shape (T, J)
        Robot joint angles in :data:`JOINT_NAMES` order (radians).
    joint_names : tuple of str
    dt : float
    loop : bool
    root_pos : ndarray, shape (T, 3)
        Human root trajectory in the robot's z-up frame, scaled by the leg-length ratio.
    unmapped : tuple of str
        Clip joints the robot lacks (reported, ignored).
    residual_deg : dict of str -> float
        RMS rotation (degrees) of each ball joint that the robot's hinges cannot express.
    clipped_fraction : float
        Fraction of angle samples that had to be clipped to the robot's joint ranges.
    offsets : dict of str -> float
        Constant offsets (radians) added to joints by the upright-torso calibration.
    """

    t: np.ndarray
    angles: np.ndarray
    joint_names: tuple
    dt: float
    loop: bool
    root_pos: np.ndarray
    unmapped: tuple = ()
    residual_deg: dict = field(default_factory=dict)
    clipped_fraction: float = 0.0
    offsets: dict = field(default_factory=dict)


# ball joint -> (robot joints, intrinsic Euler sequence, which Euler angles go to them)
_BALL_MAP = {
    "hip": (("hip_yaw", "hip_roll", "hip_pitch"), "ZXY", (0, 1, 2)),
    "ankle": (("ankle_pitch", "ankle_roll"), "YXZ", (0, 1)),
    "shoulder": (("shoulder_pitch", "shoulder_roll", "shoulder_yaw"), "YXZ", (0, 1, 2)),
}
_HINGE_MAP = {"knee": "knee", "elbow": "elbow"}
_HUMAN_LEG_LENGTH = 0.85  # DeepMimic humanoid hip height (m)


def retarget_deepmimic(
    clip,
    spec: HumanoidSpec | None = None,
    level_torso: bool = True,
    fold_pelvis_tilt: bool = True,
    flat_feet: bool = True,
    warn: bool = True,
    lateral: str = "sway",
    sway_gain: float = 2.0,
    stance_half_width: float | None = None,
    sway_lag: float = 0.0,
    zmp_gain: float = 1.0,
    double_support_mm: float = 12.0,
    knee_bend: float | None = None,
    footsteps: bool = False,
    fold_pelvis_yaw: bool = False,
    hip_yaw: str = "clip",
    smooth_harmonics: int | None = None,
) -> RetargetedMotion:
    """Map a DeepMimic clip (y-up) onto the robot's hinge joints.

    Every ball-joint rotation is expressed in the robot's z-up frame,
    ``R_robot = C R_clip C^T`` with ``C`` = :data:`lfdkit.datasets.mocap.DEEPMIMIC_TO_Z_UP`,
    and decomposed into the robot's hinge sequence by intrinsic Euler angles
    (hip: yaw-roll-pitch ``ZXY``; ankle: pitch-roll ``YXZ``, yaw dropped;
    shoulder: pitch-roll-yaw ``YXZ``).  Knee and elbow hinges turn about the
    clip's ``z`` = the robot's ``-y``, so their sign flips.  The angles are
    finally clipped to the robot's joint ranges.

    The robot's trunk is rigid and its pelvis is the root, so the human's
    pelvis is level; with ``level_torso`` constant offsets calibrate the
    motion so that it stands: ankle pitch/roll and hip roll offsets level each
    sole over its stance frames and set the stance width to the robot's hip
    width, and a lean of both legs about the ankles puts the centre of mass of
    the mean posture over the soles (see ``offsets`` and ``_calibrate_posture``).  Clip joints the robot lacks
    (chest, neck) are listed in ``unmapped`` and a warning is issued.

    Parameters
    ----------
    clip : lfdkit.datasets.mocap.MocapClip
    spec : HumanoidSpec, optional
    level_torso : bool, default True
    fold_pelvis_tilt : bool, default True
        Pre-multiply each hip rotation by the human pelvis's pitch/roll (its
        heading removed): the robot's trunk stays upright, so the hips must
        carry the pelvis tilt for the soles to meet the floor as the human's do.
    flat_feet : bool, default True
        Replace the human ankle angles by those that keep each sole parallel to
        the floor (:func:`level_ankles`): the robot has flat, toeless soles, and
        the human's heel-strike / toe-off rotations (up to 60 degrees) would
        leave it standing on a sole edge, also in the mean posture.  The
        human ankles' RMS deviation from level is reported in ``residual_deg``.
    warn : bool, default True
    lateral : {"sway", "clip", "lipm"}, default "sway"
        How the frontal plane (hip roll) is retargeted.  ``"clip"``: the hip
        rolls of the clip, widened by constant offsets to the robot's hip
        width (this drops most of the human's weight shift).  ``"sway"``: the
        human's lateral weight shift is kept, normalised by stance width: with
        ``u(t)`` the pelvis's position between the feet in units of the human
        half stance width (:func:`lfdkit.datasets.mocap.lateral_sway`, its
        cycle mean removed), the robot's pelvis is put at
        ``y_p = sway_gain * u * w_r`` between feet that tread on two lines
        ``+/- w_r`` apart, and the hip rolls that place the ankles there are
        solved (:func:`frontal_hip_roll`).  The clip's own swing-leg abduction
        (and its landing snaps) is replaced by the straight lateral foot lines.
    sway_gain : float, default 2.0
        Multiplies the normalised sway (1 = the human's fraction of the stance width).
    stance_half_width : float, optional
        ``w_r`` (m); default the hip's lateral offset + 6 mm (soles 12 mm apart).
    sway_lag : float, default 0.0
        Delay of the sway (fraction of the cycle) for a looping clip.
    zmp_gain : float, default 1.0
        For ``lateral="lipm"``: the lateral ZMP reference is ``+/- zmp_gain * w_r``
        (1 = the centre of the stance sole).
    double_support_mm : float, default 12.0
        For ``lateral="lipm"``: a robot sole less than this above the other is put
        on the floor (the human's heel-off / toe-off, which a flat sole turns into
        a hovering foot, becomes double support); higher swing heights are
        lowered by the same amount.

    hip_yaw : {"clip", "constant"}, default "clip"
        ``"constant"`` holds each hip yaw at its cycle mean before the legs are
        solved (the swing leg's and pelvis's yaw wobble spins a small robot about
        the vertical; note that it also drops a turning clip's turn).
    smooth_harmonics : int, optional
        For a looping clip, keep only the first ``smooth_harmonics`` Fourier
        harmonics of every joint angle (after levelling, before clipping): the
        footstep cleaning leaves frame-to-frame jumps of up to 30 degrees that
        torque-limited servos cannot follow.

    Notes
    -----
    ``lateral="lipm"`` (experimental, not the default: measured no more stable
    than ``"sway"`` through the eigenpose/phase pipeline, whose uniform phase
    clock squeezes the double-support frames, and the knee stop of a straight
    stance leg keeps the double support from being exact) derives the sway from
    the robot's own tipping dynamics
    instead of the human's: the stance foot of each frame is the human's lower
    ankle; the lateral ZMP reference ``p(t)`` is a square wave at the stance
    sole's centre (``+/- zmp_gain * w_r``), and the centre of mass follows the
    periodic solution of the linear inverted pendulum ``y'' = w^2 (y - p)``
    with ``w^2 = g / z_c`` (``z_c`` = the robot's CoM height),
    which in the Fourier domain is ``Y_k = P_k w^2 / (w^2 + (k Omega)^2)``
    (``Omega`` = the gait's angular frequency; :func:`lipm_sway`).  The stance
    phases are the robot's own: the sole heights of the flat-footed human
    pattern, with those within ``double_support_mm`` of the floor put on it
    (double support, during which the ZMP reference moves linearly from one
    sole to the other).  The legs are then solved by inverse kinematics
    (:func:`leg_ik`): ankles at the human's fore-aft positions, at the corrected
    heights and on the lines ``+/- w_r``, with the pelvis offset that puts the
    robot's CoM (legs included) on the LIPM curve (a fixed-point iteration on
    the kinematics).

    Returns
    -------
    RetargetedMotion
    """
    from scipy.spatial.transform import Rotation

    from lfdkit.datasets.mocap import DEEPMIMIC_TO_Z_UP as C

    spec = spec or HumanoidSpec()
    T = clip.n_frames
    angles = np.zeros((T, len(JOINT_NAMES)))
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    used: set[str] = set()
    residual: dict[str, float] = {}
    # pelvis pitch/roll in the robot frame (heading removed): folded into the hips, since the
    # robot's pelvis stays level while its soles must meet the floor as the human's do
    root = Rotation.from_matrix(np.einsum("ij,tjk,lk->til", C, Rotation.from_quat(clip.root_rot, scalar_first=True).as_matrix(), C))
    yaw = np.unwrap(root.as_euler("ZYX")[:, 0])
    if fold_pelvis_yaw and T > 2:  # the smoothed heading (a linear trend): the yaw wobble goes to the hips
        yaw = np.polyval(np.polyfit(np.arange(T), yaw, 1), np.arange(T))
    heading = Rotation.from_euler("Z", yaw[:, None])
    turn = float((yaw[-1] - yaw[0]) * T / (T - 1)) if (fold_pelvis_yaw and T > 2) else 0.0
    tilt = (heading.inv() * root).as_matrix()
    for cname, values in clip.joints.items():
        parts = cname.split("_", 1)
        if len(parts) != 2 or parts[0] not in _SIDES:
            continue
        side, kind = parts
        if kind in _BALL_MAP:
            names, seq, take = _BALL_MAP[kind]
            R = Rotation.from_quat(values, scalar_first=True).as_matrix()
            Rr = np.einsum("ij,tjk,lk->til", C, R, C)
            if kind == "hip" and fold_pelvis_tilt:
                Rr = np.einsum("tij,tjk->tik", tilt, Rr)
            eul = Rotation.from_matrix(Rr).as_euler(seq)
            for name, k in zip(names, take):
                angles[:, index[f"{side}_{name}"]] = eul[:, k]
            if len(take) < 3:
                left = np.zeros_like(eul)
                left[:, list(take)] = eul[:, list(take)]
                approx = Rotation.from_euler(seq, left).as_matrix()
                err = Rotation.from_matrix(np.einsum("tji,tjk->tik", approx, Rr)).magnitude()
                residual[cname] = float(np.rad2deg(np.sqrt(np.mean(err**2))))
            used.add(cname)
        elif kind in _HINGE_MAP:
            angles[:, index[f"{side}_{_HINGE_MAP[kind]}"]] = -np.asarray(values)
            used.add(cname)
    if lateral not in ("sway", "clip", "lipm"):
        raise ValueError(f"lateral must be 'sway', 'clip' or 'lipm', got {lateral!r}")
    if hip_yaw not in ("clip", "constant"):
        raise ValueError(f"hip_yaw must be 'clip' or 'constant', got {hip_yaw!r}")
    if smooth_harmonics is not None and int(smooth_harmonics) < 1:
        raise ValueError(f"smooth_harmonics must be a positive integer or None, got {smooth_harmonics!r}")
    if hip_yaw == "constant":
        for side in _SIDES:
            col = index[f"{side}_hip_yaw"]
            angles[:, col] = angles[:, col].mean()
    if lateral == "lipm":
        w_r = float(stance_half_width) if stance_half_width is not None else spec.hip_offset[0] + 0.006
        angles = _lipm_retarget(angles, w_r, clip.frame_dt * T, float(zmp_gain), float(double_support_mm) * 1e-3, spec, knee_bend=knee_bend, footsteps=footsteps, turn=turn)
    if lateral == "sway":
        from lfdkit.datasets.mocap import lateral_sway

        u, _, _ = lateral_sway(clip)
        if sway_lag and clip.loop:  # delay the sway by a fraction of the cycle (periodic shift)
            k = np.arange(len(u) // 2 + 1)
            u = np.fft.irfft(np.fft.rfft(u) * np.exp(-2j * np.pi * k * float(sway_lag)), n=len(u))
        w_r = float(stance_half_width) if stance_half_width is not None else spec.hip_offset[0] + 0.006
        y_p = float(sway_gain) * (u - u.mean()) * w_r
        angles = frontal_hip_roll(angles, np.column_stack([w_r - y_p, -w_r - y_p]), spec)
    offsets: dict[str, float] = {}
    if level_torso and lateral != "lipm":  # "lipm" places the CoM itself (a lean would lift one sole)
        off = _calibrate_posture(angles, spec, flat_feet, widen=lateral == "clip")
        angles += off
        offsets = {n: float(v) for n, v in zip(JOINT_NAMES, off) if v != 0.0}
    if flat_feet:
        leveled = level_ankles(angles)
        for side in _SIDES:
            cols = [index[f"{side}_ankle_pitch"], index[f"{side}_ankle_roll"]]
            dev = np.rad2deg(np.sqrt(np.mean((leveled[:, cols] - angles[:, cols]) ** 2)))
            residual[f"{side}_ankle_vs_level"] = float(dev)
        angles = leveled
    if smooth_harmonics is not None and clip.loop and T > 2 * int(smooth_harmonics) + 2:
        F = np.fft.rfft(angles, axis=0)
        F[int(smooth_harmonics) + 1 :] = 0.0
        angles = np.fft.irfft(F, n=T, axis=0)
    unmapped = tuple(n for n in clip.joints if n not in used)
    if unmapped and warn:
        warnings.warn(f"clip {clip.name!r}: the robot has no joints for {list(unmapped)}; they are ignored", stacklevel=2)
    lo = np.array([_joint_range(n)[0] for n in JOINT_NAMES])
    hi = np.array([_joint_range(n)[1] for n in JOINT_NAMES])
    clipped = np.clip(angles, lo, hi)
    frac = float(np.mean(np.abs(clipped - angles) > 1e-9))
    scale = (spec.thigh_length + spec.shin_length + spec.ankle_height) / _HUMAN_LEG_LENGTH
    root = (clip.root_pos @ C.T) * scale
    return RetargetedMotion(clip.t, clipped, JOINT_NAMES, clip.frame_dt, clip.loop, root, unmapped, residual, frac, offsets)


def lipm_sway(zmp: np.ndarray, period_s: float, com_height: float, gravity: float = 9.81) -> np.ndarray:
    """Periodic CoM trajectory of the linear inverted pendulum for a periodic ZMP reference.

    Solves ``y''(t) = w^2 (y(t) - p(t))``, ``w^2 = gravity / com_height``, for the
    periodic ``y`` of period ``period_s``: with ``Omega = 2 pi / period_s`` each
    Fourier coefficient is ``Y_k = P_k w^2 / (w^2 + k^2 Omega^2)`` (a low-pass).

    Parameters
    ----------
    zmp : ndarray, shape (T,)
        ZMP reference over one cycle, sampled uniformly.
    period_s : float
        Cycle duration (s).
    com_height : float
        Height of the centre of mass above the floor (m).
    gravity : float, default 9.81

    Returns
    -------
    com : ndarray, shape (T,)
    """
    zmp = np.asarray(zmp, dtype=np.float64)
    w2 = gravity / float(com_height)
    k = np.arange(zmp.size // 2 + 1)
    return np.fft.irfft(np.fft.rfft(zmp) * w2 / (w2 + (2.0 * np.pi * k / float(period_s)) ** 2), n=zmp.size)


def leg_ik(hip_yaw: np.ndarray, ankle: np.ndarray, spec: HumanoidSpec | None = None) -> np.ndarray:
    """Hip roll, hip pitch and knee that put an ankle at a position relative to its hip joint.

    The ankle relative to the hip is ``R_z(yaw) R_x(roll) (v_x, 0, v_z)`` with
    ``v = R_y(pitch) [(0, 0, -l_1) + R_y(knee) (0, 0, -l_2)]``.  With
    ``r' = R_z(-yaw) r``: ``roll = atan2(r'_y, -r'_z)``, ``v_x = r'_x``,
    ``v_z = -hypot(r'_y, r'_z)``; ``cos(knee) = (|v|^2 - l_1^2 - l_2^2) / (2 l_1 l_2)``
    (clipped to the reachable range) and
    ``pitch = atan2(-v_x, -v_z) - atan2(l_2 sin(knee), l_1 + l_2 cos(knee))``.

    Parameters
    ----------
    hip_yaw : ndarray, shape (T,)
    ankle : ndarray, shape (T, 3)
        Ankle-joint positions relative to the hip joint, in the pelvis frame (m).
    spec : HumanoidSpec, optional

    Returns
    -------
    roll_pitch_knee : ndarray, shape (T, 3)
    """
    spec = spec or HumanoidSpec()
    l1, l2 = spec.thigh_length, spec.shin_length
    yaw = np.asarray(hip_yaw, dtype=np.float64)
    r = np.asarray(ankle, dtype=np.float64)
    c, sn = np.cos(yaw), np.sin(yaw)
    rx, ry, rz = c * r[:, 0] + sn * r[:, 1], -sn * r[:, 0] + c * r[:, 1], r[:, 2]
    roll = np.arctan2(ry, -rz)
    vx, vz = rx, -np.hypot(ry, rz)
    ck = np.clip((vx**2 + vz**2 - l1**2 - l2**2) / (2.0 * l1 * l2), np.cos(2.3), 1.0)
    knee = np.arccos(ck)
    pitch = np.arctan2(-vx, -vz) - np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return np.column_stack([roll, pitch, knee])


def _leg_fk(angles: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Ankle positions relative to the pelvis, shape (T, 2 sides, 3), from hip yaw/roll/pitch and knee."""
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    l1, l2 = spec.thigh_length, spec.shin_length
    out = np.empty((angles.shape[0], 2, 3))
    for k, side in enumerate(_SIDES):
        yaw, roll, p, kn = (angles[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee"))
        vx = -l1 * np.sin(p) - l2 * np.sin(p + kn)
        vz = -l1 * np.cos(p) - l2 * np.cos(p + kn)
        x, y, z = vx, -np.sin(roll) * vz, np.cos(roll) * vz
        hip_y = spec.hip_offset[0] if side == "left" else -spec.hip_offset[0]
        out[:, k] = np.column_stack([np.cos(yaw) * x - np.sin(yaw) * y, np.sin(yaw) * x + np.cos(yaw) * y + hip_y, z + spec.hip_offset[1]])
    return out


def _with_legs(angles: np.ndarray, ankles: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Angles (T, J) whose legs reach ``ankles`` (T, 2, 3) (relative to the pelvis), soles levelled."""
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    out = np.array(angles, dtype=np.float64, copy=True)
    for k, side in enumerate(_SIDES):
        hip = np.array([0.0, spec.hip_offset[0] if side == "left" else -spec.hip_offset[0], spec.hip_offset[1]])
        sol = leg_ik(out[:, index[f"{side}_hip_yaw"]], ankles[:, k] - hip, spec)
        for j, name in enumerate(("hip_roll", "hip_pitch", "knee")):
            out[:, index[f"{side}_{name}"]] = sol[:, j]
    return level_ankles(out)


def _circular_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``[a, b)`` of True in a periodic mask (T,); ``b`` may exceed T (the run wraps)."""
    T = mask.size
    if mask.all():
        return [(0, T)]
    start = int(np.flatnonzero(~mask)[0])  # begin scanning at a False frame
    runs, t = [], 0
    while t < T:
        i = (start + t) % T
        if mask[i]:
            a = start + t
            while t < T and mask[(start + t) % T]:
                t += 1
            runs.append((a % T, a % T + (start + t - a)))
        else:
            t += 1
    return runs


def _clean_swing(clearance: np.ndarray, max_gap: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """One swing per cycle: the longest run of ``clearance > 0`` (gaps <= ``max_gap`` frames bridged).

    Returns the swing mask (T,) and a smooth height profile ``h_max sin(pi f)`` over it
    (``f`` the fraction of the swing, ``h_max`` the run's largest clearance).
    """
    T = clearance.size
    mask = clearance > 0.0
    for a, b in _circular_runs(~mask):  # bridge short dips
        if b - a <= max_gap and not (~mask).all():
            mask[np.arange(a, b) % T] = True
    runs = _circular_runs(mask)
    height = np.zeros(T)
    swing = np.zeros(T, dtype=bool)
    if not runs or mask.all():
        return swing, height
    a, b = max(runs, key=lambda r: r[1] - r[0])
    idx = np.arange(a, b) % T
    f = (np.arange(b - a) + 1.0) / (b - a + 1.0)
    swing[idx] = True
    height[idx] = float(np.max(clearance[idx])) * np.sin(np.pi * f)
    return swing, height


def _clean_footholds(foot_w: np.ndarray, swing: np.ndarray, stride: float) -> np.ndarray:
    """World x of a foot (T,) that stays put in stance and moves smoothly in swing.

    ``foot_w`` is the raw world position over one cycle (unrolled: frame ``t + T``
    is frame ``t`` one ``stride`` further).  The foothold of the stance before the
    swing ``[a, b)`` is the median of the raw positions over that stance; the next
    foothold is one stride further, reached by ``(1 - cos(pi f)) / 2`` with ``f``
    the fraction of the swing.
    """
    T = foot_w.size
    runs = _circular_runs(swing)
    if not runs:
        return foot_w.copy()
    a, b = runs[0]
    stance = np.arange(b - T, a)
    p0 = float(np.median(foot_w[stance % T] + stride * np.floor_divide(stance, T)))

    def smooth(u):
        return 0.5 * (1.0 - np.cos(np.pi * (u - a + 1.0) / (b - a + 1.0)))

    out = np.empty(T)
    for t in range(T):
        if a <= t < b:
            out[t] = p0 + stride * smooth(t)
        elif a <= t + T < b:
            out[t] = p0 - stride + stride * smooth(t + T)
        elif t >= b:
            out[t] = p0 + stride
        else:
            out[t] = p0
    return out


def _lipm_retarget(
    angles: np.ndarray, w_r: float, period_s: float, zmp_gain: float, ds_height: float, spec: HumanoidSpec, n_iter: int = 4, knee_bend: float | None = None, footsteps: bool = False, turn: float = 0.0
) -> np.ndarray:
    """Legs of the ``lateral="lipm"`` retargeting (see :func:`retarget_deepmimic`), shape (T, J)."""
    import mujoco

    ank = _leg_fk(angles, spec)  # human sagittal pattern, flat soles: ankle heights = sole heights
    z = ank[:, :, 2]
    low = z.min(axis=1, keepdims=True)
    clearance = np.maximum(z - low - ds_height, 0.0)
    if footsteps:  # one clean swing per foot and cycle, with a smooth height profile
        clean = [_clean_swing(clearance[:, k]) for k in range(2)]
        clearance = np.column_stack([c[1] for c in clean])
        # foot yaw in the world: fixed in stance, smooth in swing; the hip yaw is its difference from the heading
        T0 = len(angles)
        trend = turn * np.arange(T0) / T0
        angles = np.array(angles, copy=True)
        for k, side in enumerate(_SIDES):
            col = JOINT_NAMES.index(f"{side}_hip_yaw")
            foot_yaw = _clean_footholds(trend + angles[:, col], clean[k][0], turn)
            angles[:, col] = foot_yaw - trend
    if knee_bend is not None:  # a constant pelvis height: the stance ankle this far below the hip
        low = np.full_like(low, spec.hip_offset[1] - _stance_leg_height(float(knee_bend), spec))
    ank[:, :, 2] = low + clearance
    # ZMP reference: +w_r on the left sole, -w_r on the right, linear across double support
    swing = clearance > 0.0
    T = len(angles)
    p_ref = np.full(T, np.nan)
    p_ref[swing[:, 1] & ~swing[:, 0]] = w_r * zmp_gain  # right foot up: left stance
    p_ref[swing[:, 0] & ~swing[:, 1]] = -w_r * zmp_gain
    known = np.flatnonzero(np.isfinite(p_ref))
    if known.size == 0:
        p_ref[:] = 0.0
    else:
        tt = np.arange(T)
        p_ref = np.interp(tt, np.r_[known - T, known, known + T], np.tile(p_ref[known], 3))
    zc = _com_height(spec)
    y_com = lipm_sway(p_ref, period_s, zc)
    # sagittal: the pelvis's world motion implied by the stance feet, the footholds, and the LIPM CoM for them
    sole_x = ank[:, :, 0] + _SOLE_FORWARD
    support = np.where(clearance[:, 0] <= clearance[:, 1], 0, 1)
    X = np.zeros(T + 1)
    for t in range(T):
        k = support[t]
        X[t + 1] = X[t] - (sole_x[(t + 1) % T, k] - sole_x[t, k])
    stride = X[T] - X[0]
    v_t = stride * np.arange(T) / T
    X = X[:T]
    foot_w = X[:, None] + sole_x
    if footsteps:  # feet fixed on the floor in stance (no skating), smooth in swing
        foot_w = np.column_stack([_clean_footholds(foot_w[:, k], swing[:, k], stride) for k in range(2)])
    p_x = np.full(T, np.nan)
    ss_left, ss_right = swing[:, 1] & ~swing[:, 0], swing[:, 0] & ~swing[:, 1]
    p_x[ss_left], p_x[ss_right] = foot_w[ss_left, 0], foot_w[ss_right, 1]
    known = np.flatnonzero(np.isfinite(p_x))
    rel_p = p_x - v_t
    if known.size:
        rel_p = np.interp(np.arange(T), np.r_[known - T, known, known + T], np.tile(rel_p[known], 3))
    else:
        rel_p = X - v_t
    x_com = v_t + lipm_sway(rel_p, period_s, zc)
    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
    torso = model.body("torso").id
    y_p, x_p = y_com.copy(), x_com.copy()
    for _ in range(n_iter + 1):
        ank[:, 0, 1] = w_r - y_p
        ank[:, 1, 1] = -w_r - y_p
        ank[:, :, 0] = foot_w - _SOLE_FORWARD - x_p[:, None]
        out = _with_legs(angles, ank, spec)
        rel = np.empty((T, 2))
        for t, q in enumerate(out):
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            rel[t] = data.subtree_com[torso][:2] - data.xpos[torso][:2]
        # the subspace origin (mean posture) is where a walk starts: keep its CoM over its soles
        data.qpos[:] = model.qpos0
        data.qpos[qadr] = out.mean(axis=0)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        x_com = x_com - (data.subtree_com[torso][0] - np.mean([data.geom_xpos[model.geom(f"{s}_foot").id][0] for s in _SIDES]))
        y_p = y_com - rel[:, 1]
        x_p = x_com - rel[:, 0]
    return out


def _stance_leg_height(knee_bend: float, spec: HumanoidSpec) -> float:
    """Hip-to-ankle distance (m) of a leg whose knee is bent by ``knee_bend`` (rad)."""
    l1, l2 = spec.thigh_length, spec.shin_length
    return float(np.sqrt(l1**2 + l2**2 + 2.0 * l1 * l2 * np.cos(knee_bend)))


def _com_height(spec: HumanoidSpec) -> float:
    """CoM height (m) of the robot standing straight."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    lowest = min(data.geom_xpos[model.geom(f"{s}_foot").id][2] - spec.foot_size[2] / 2 for s in _SIDES)
    return float(data.subtree_com[model.body("torso").id][2] - lowest)


def frontal_hip_roll(angles: np.ndarray, foot_y: np.ndarray, spec: HumanoidSpec | None = None) -> np.ndarray:
    """Hip rolls that put each ankle at a given lateral offset from the pelvis (upright trunk).

    The ankle relative to the hip is ``R_z(yaw) R_x(roll) v`` with the sagittal leg
    vector ``v = R_y(pitch) [(0, 0, -l_1) + R_y(knee) (0, 0, -l_2)] = (v_x, 0, v_z)``, so
    its lateral component is ``sin(yaw) v_x - cos(yaw) sin(roll) v_z``; solving for
    the roll gives ``sin(roll) = (d - sin(yaw) v_x) / (-cos(yaw) v_z)`` with ``d`` the
    wanted ankle offset from the hip.

    Parameters
    ----------
    angles : ndarray, shape (T, J)
        Joint angles in :data:`JOINT_NAMES` order; yaw, pitch and knee are kept.
    foot_y : ndarray, shape (T, 2)
        Wanted lateral ankle positions relative to the pelvis origin (m, +y = left),
        columns (left, right).
    spec : HumanoidSpec, optional

    Returns
    -------
    angles : ndarray, shape (T, J)
        A copy with the two hip rolls replaced (ankles not yet levelled: see :func:`level_ankles`).
    """
    spec = spec or HumanoidSpec()
    out = np.array(angles, dtype=np.float64, copy=True)
    foot_y = np.asarray(foot_y, dtype=np.float64)
    if foot_y.shape != (out.shape[0], 2):
        raise ValueError(f"foot_y must have shape ({out.shape[0]}, 2), got {foot_y.shape}")
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    l1, l2 = spec.thigh_length, spec.shin_length
    for k, side in enumerate(_SIDES):
        yaw, p, kn = (out[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_pitch", "knee"))
        # R_y(a) (0, 0, -l) = (-l sin a, 0, -l cos a)
        vx = -l1 * np.sin(p) - l2 * np.sin(p + kn)
        vz = -l1 * np.cos(p) - l2 * np.cos(p + kn)
        d = foot_y[:, k] - (spec.hip_offset[0] if side == "left" else -spec.hip_offset[0])
        s_roll = (d - np.sin(yaw) * vx) / (-np.cos(yaw) * vz)
        out[:, index[f"{side}_hip_roll"]] = np.arcsin(np.clip(s_roll, -1.0, 1.0))
    return out


def level_ankles(angles: np.ndarray) -> np.ndarray:
    """Ankle pitch/roll that keep each sole parallel to the (upright) torso's horizontal plane.

    The shin's orientation is ``R_a = Rz(hip_yaw) Rx(hip_roll) Ry(hip_pitch + knee)``;
    the sole is level when ``Ry(ankle_pitch) Rx(ankle_roll) e_z = R_a^T e_z = v``,
    i.e. ``ankle_roll = -asin(v_y)`` and ``ankle_pitch = atan2(v_x, v_z)``.

    Parameters
    ----------
    angles : ndarray, shape (T, J)

    Returns
    -------
    angles : ndarray, shape (T, J)
        A copy with the four ankle angles replaced.
    """
    from scipy.spatial.transform import Rotation

    out = np.array(angles, dtype=np.float64, copy=True)
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    for side in _SIDES:
        y, r, p, k = (out[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee"))
        Ra = Rotation.from_euler("ZXY", np.stack([y, r, p + k], axis=1)).as_matrix()
        v = Ra[:, 2, :]  # R_a^T e_z = third row of R_a
        out[:, index[f"{side}_ankle_roll"]] = -np.arcsin(np.clip(v[:, 1], -1.0, 1.0))
        out[:, index[f"{side}_ankle_pitch"]] = np.arctan2(v[:, 0], v[:, 2])
    return out


def _calibrate_posture(angles: np.ndarray, spec: HumanoidSpec, flat_feet: bool = True, widen: bool = True) -> np.ndarray:
    """Constant hip offsets (J,) that let the retargeted motion stand on the robot's soles.

    With the trunk upright (the robot's pelvis is its root) and, for
    ``flat_feet``, the ankles recomputed by :func:`level_ankles`:

    1. the *stance* frames of each leg are those where its sole is the lower one;
    2. (``widen``) per leg, a hip-roll offset puts the stance foot at the robot's hip width
       (human feet tread nearly on a line; the robot's wider soles would collide);
    3. one hip-pitch offset of both legs (a lean about the ankles, which follow)
       puts the centre of mass of the mean posture above the middle of the soles.
    """
    import mujoco
    from scipy.optimize import brentq

    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
    feet = {s: model.geom(f"{s}_foot").id for s in _SIDES}
    J = len(JOINT_NAMES)
    fix = level_ankles if flat_feet else (lambda a: a)

    def soles(Q: np.ndarray) -> np.ndarray:
        """Sole centres, shape (T, 2 sides, 3)."""
        out = np.empty((Q.shape[0], 2, 3))
        for t, q in enumerate(Q):
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            out[t] = [data.geom_xpos[feet[s]] for s in _SIDES]
        return out

    base = fix(angles)
    pos = soles(base)
    off = np.zeros(J)
    for k, side in enumerate(_SIDES if widen else ()):
        frames = np.flatnonzero(pos[:, k, 2] <= pos[:, 1 - k, 2])
        frames = frames if frames.size else np.arange(angles.shape[0])
        target = spec.hip_offset[0] * (1.0 if k == 0 else -1.0)
        col = index[f"{side}_hip_roll"]

        def width_error(x: float) -> float:
            o = off.copy()
            o[col] += x
            return float(np.mean(soles(fix(angles[frames] + o))[:, k, 1]) - target)

        try:
            off[col] += brentq(width_error, -0.3, 0.3, xtol=1e-6)
        except ValueError:
            pass

    def com_minus_feet(delta: float) -> float:
        o = off.copy()
        for side in _SIDES:
            o[index[f"{side}_hip_pitch"]] -= delta
        q = fix((angles + o).mean(axis=0, keepdims=True))
        p = soles(q)[0]
        mujoco.mj_comPos(model, data)
        return float(data.subtree_com[model.body("torso").id][0] - p[:, 0].mean())

    try:
        delta = float(brentq(com_minus_feet, -0.6, 0.6, xtol=1e-6))
    except ValueError:  # no sign change: keep the legs as they are
        delta = 0.0
    for side in _SIDES:
        off[index[f"{side}_hip_pitch"]] -= delta
    return off
