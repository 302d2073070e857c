"""Full-pose reaching on the 7-DOF WAM: SEDS positions + QuaternionDS orientations, 6 x 7 Jacobian."""

import numpy as np
import pytest

from lfdkit.bench.robot_fixtures import (
    cshape_pose_demos, cshape_pose_models, minimum_jerk_slerp, place_pose_reach, wam_pose_goal,
)
from lfdkit.robots.arm import (
    WAM_TARGET, ArmSimulation, PosePolicy, arm_setup, orientation_error_deg, pose_inverse_kinematics, run_reach,
)
from lfdkit.stats import quaternion as quat


@pytest.fixture(scope="module")
def pose_setup():
    from lfdkit.datasets.dsopt import find_shared_dsopt

    if find_shared_dsopt() is None:
        pytest.skip("ds-opt recordings (shared/data/dsopt beside the checkout) not found")
    setup = arm_setup("wam7")
    q_goal, quat_goal = wam_pose_goal(setup)
    pos, ori, demos = cshape_pose_models(quat_goal, n_components=3, max_iter=60, n_points=40, rng=0)
    return setup, q_goal, quat_goal, pos, ori, demos


def test_minimum_jerk_slerp_endpoints_and_rest():
    rng = np.random.default_rng(1)
    q0, q1 = quat.random_quaternions(2, rng)
    t = np.linspace(0.0, 2.0, 201)
    Q = minimum_jerk_slerp(q0, q1, t)
    assert orientation_error_deg(Q[0], q0) < 1e-6 and orientation_error_deg(Q[-1], q1) < 1e-6
    ang = orientation_error_deg(Q, q0)
    assert np.all(np.diff(ang) >= -1e-9)  # monotone along the geodesic
    step = np.diff(ang)
    assert step[0] < 1e-3 * step.max() and step[-1] < 1e-3 * step.max()  # starts and ends at rest


def test_pose_demos_are_synthetic_orientations_to_the_goal(pose_setup):
    setup, _, quat_goal, _, _, demos = pose_setup
    for d in demos:
        assert d.q.shape == (len(d.t), 4)
        assert orientation_error_deg(d.q[-1], quat_goal) < 1e-6
        assert 20.0 - 1e-6 <= orientation_error_deg(d.q[0], quat_goal) <= 45.0 + 1e-6
    with pytest.raises(ValueError, match="unit quaternion"):
        cshape_pose_demos(np.array([1.0, 1.0, 0.0, 0.0]))


def test_pose_ik_and_angular_velocity_frame(pose_setup):
    setup, q_goal, quat_goal, pos, ori, _ = pose_setup
    task = setup.reduced("full")
    rot = quat.quat_multiply(quat.quat_from_rotvec(np.array([0.0, 0.3, 0.2])), quat_goal)
    q, pres, ares = pose_inverse_kinematics(task, WAM_TARGET + [0.05, 0.1, -0.05], rot, q_goal)
    assert pres < 1e-6 and ares < 1e-4
    # world-frame omega integrated for a short time moves the orientation as the body-frame DS says
    pol = PosePolicy(pos, ori, goal_orientation=quat_goal)
    dt = 1e-4
    w = pol.angular_velocity(rot[None])[0]
    nxt = quat.quat_multiply(quat.quat_from_rotvec(w * dt), rot)
    wb = ori.angular_velocity(quat.quat_multiply(pol._C, rot))
    expected = quat.quat_multiply(rot, quat.quat_from_rotvec(wb * dt))
    assert orientation_error_deg(nxt, expected) < 1e-9
    with pytest.raises(ValueError, match="at least 6 active joints"):
        run_reach(ArmSimulation(arm_setup("wam")), pol, WAM_TARGET, duration=0.01)


def test_pose_reach_ends_within_1cm_and_2deg(pose_setup):
    setup, q_goal, quat_goal, pos, ori, demos = pose_setup
    _, q0s, pres, ares = place_pose_reach(setup, demos.demos[12].x[:1], demos.demos[12].q[:1], WAM_TARGET, q_goal)
    assert pres[0] < 1e-6 and ares[0] < 1e-4
    pol = PosePolicy(pos, ori, scale=2.0, orientation_scale=4.0, goal_orientation=quat_goal)
    r = run_reach(ArmSimulation(setup), pol, WAM_TARGET, duration=3.0, q0=q0s[0], control_dt=0.004, refs="full")
    assert r.orientation_error_deg[0] > 20.0 and np.linalg.norm(r.x[0] - WAM_TARGET) > 0.2
    assert r.final_error < 0.01
    assert r.final_orientation_error_deg < 2.0
    assert r.v_ref.shape == (r.t.size, 6) and r.q.shape == (r.t.size, 7)
