"""MJCF text of the HOAP-2-like humanoid (:class:`~lfdkit.robots.humanoid.spec.HumanoidSpec`) on a flat floor.

The torso carries a 3-axis gyroscope, an accelerometer and an orientation
sensor at the IMU site; each sole carries a touch sensor.
"""

from __future__ import annotations

from lfdkit.robots.humanoid.spec import _AXES, JOINT_NAMES, LEG_JOINTS, SOLE_FORWARD, HumanoidSpec, joint_range

__all__ = ["humanoid_mjcf"]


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
        lo, hi = joint_range(name)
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
                  <geom name="{p}_foot" type="box" pos="{SOLE_FORWARD} 0 {-s.ankle_height + fz / 2:.4f}" size="{fx / 2:.4f} {fy / 2:.4f} {fz / 2:.4f}" mass="{s.foot_mass}" condim="{s.foot_condim}" friction="{s.friction} {s.torsional_friction} 0.001"/>
                  <site name="{p}_sole" type="box" pos="{SOLE_FORWARD} 0 {-s.ankle_height:.4f}" size="{fx / 2 + 0.005:.4f} {fy / 2 + 0.005:.4f} 0.006" rgba="1 0 0 0.3"/>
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
        lo, hi = joint_range(name)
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
