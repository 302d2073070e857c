import time

import mujoco
import numpy as np
import pytest

from lfdkit.robots.humanoid import JOINT_NAMES, HumanoidSim, humanoid_mjcf


@pytest.fixture(scope="module")
def sim():
    return HumanoidSim()


def test_model_is_hoap2_sized(sim):
    m = sim.model
    assert 6.5 < mujoco.mj_getTotalmass(m) < 8.0
    assert m.nu == 20 and len(JOINT_NAMES) == 20
    head_top = sim.data.geom_xpos[m.geom("head").id][2] + m.geom_size[m.geom("head").id][0]
    assert 0.45 < head_top < 0.6
    for name in ("gyro", "left_touch", "right_touch"):
        assert m.sensor(name).id >= 0
    assert np.all(m.actuator_forcerange[:, 1] <= 10.0)  # torque-limited servos


def test_robot_stands_and_is_fast(sim):
    sim.reset()
    # CPU time of this process, not wall time: the check is about the simulator's cost, not the machine's load
    t0 = time.process_time()
    for _ in range(100):  # 2 s
        gyro = sim.step(np.zeros(20))
    wall = max(time.process_time() - t0, 1e-9)
    assert not sim.is_fallen()
    assert abs(sim.torso_height() - sim.standing_height) < 0.01
    assert np.all(np.abs(gyro) < 0.05)
    assert np.all(sim.foot_contacts() > 5.0)  # both soles carry weight
    assert 2.0 / wall > 10.0  # faster than 10x real time


def test_bad_posture_raises(sim):
    with pytest.raises(ValueError, match=r"shape \(20,\)"):
        sim.step(np.zeros(3))


def test_mjcf_is_deterministic():
    assert humanoid_mjcf() == humanoid_mjcf()


def test_leg_ik_reaches_the_ankle_targets(sim):
    from lfdkit.robots.humanoid import leg_ik

    m, d = sim.model, sim.data
    rng = np.random.default_rng(1)
    spec = sim.spec
    for side, sign in (("left", 1.0), ("right", -1.0)):
        target = np.column_stack([rng.uniform(-0.06, 0.06, 6), rng.uniform(-0.03, 0.03, 6), rng.uniform(-0.23, -0.18, 6)])
        yaw = rng.uniform(-0.2, 0.2, 6)
        sol = leg_ik(yaw, target, spec)
        for k in range(6):
            q = np.zeros(20)
            for name, v in zip(("hip_yaw", "hip_roll", "hip_pitch", "knee"), (yaw[k], *sol[k])):
                q[JOINT_NAMES.index(f"{side}_{name}")] = v
            d.qpos[:] = m.qpos0
            d.qpos[sim._qadr] = q
            mujoco.mj_kinematics(m, d)
            rel = d.xpos[m.body(f"{side}_ankle").id] - d.xpos[m.body(f"{side}_hip").id]
            np.testing.assert_allclose(rel, target[k], atol=1e-9)
