"""MJCF generation, the tracking controller and closed-loop reaches in MuJoCo."""

import mujoco
import numpy as np
import pytest

from lfdkit.robots.arm.mjcf import build_model, mjcf_from_chain
from lfdkit.core.perturbations import ForcePush, MoveGoal
from lfdkit.robots.arm import (
    ArmSimulation,
    DSPolicy,
    arm_setup,
    inverse_kinematics,
    run_reach,
    settle_time,
    tracking_torque,
)
from lfdkit.robots.dh import wam


class LinearDS:
    """xdot = A (x - x*): a stable linear policy."""

    def __init__(self, rate=3.0, dim=3):
        self.A = -rate * np.eye(dim)
        self.attractor_ = np.zeros(dim)

    def velocity(self, X):
        return (np.asarray(X) - self.attractor_) @ self.A.T


@pytest.fixture(scope="module")
def wam_sim():
    return ArmSimulation(arm_setup("wam"))


def test_mjcf_has_limits_masses_and_lagged_motors():
    chain = wam()
    m = build_model(chain, link_masses=np.arange(1, 8), torque_limits=20.0, actuator_lag=0.02, locked={6: 0.1})
    assert m.nu == 6 and m.nv == 6 and m.na == 6
    np.testing.assert_allclose(m.body_mass[m.body("link1").id : m.body("link1").id + 7], np.arange(1, 8))
    np.testing.assert_allclose(m.jnt_range[0], chain.joint_limits[0])
    np.testing.assert_allclose(m.actuator_forcerange[:, 1], 20.0)
    assert m.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_FILTER
    np.testing.assert_allclose(m.actuator_dynprm[0, 0], 0.02)
    with pytest.raises(ValueError, match="one per joint"):
        mjcf_from_chain(chain, damping=[1.0, 2.0])


def test_controller_tracks_smooth_joint_trajectory(wam_sim):
    """Feed-forward + velocity feedback tracks qdot_ref(t) = 0.5 w cos(w t) (amplitude 1.57 rad/s) within 0.025 rad/s RMS."""
    sim = wam_sim
    sim.reset()
    d, setup = sim.data, sim.setup
    w = 2 * np.pi * 0.5
    errs = []
    for k in range(2000):
        t = d.time
        sim.forward()
        qd_ref = 0.5 * w * np.cos(w * t) * np.ones(5) * min(1.0, t / 0.5)
        qdd_ref = -0.5 * w**2 * np.sin(w * t) * np.ones(5) * min(1.0, t / 0.5)
        q3_ref = -0.5 * w**3 * np.cos(w * t) * np.ones(5) * min(1.0, t / 0.5)
        u = tracking_torque(sim.mass_matrix(), d.qfrc_bias, d.qvel, qd_ref, setup.Kv, qdd_ref, q3_ref,
                            setup.actuator_lag, sim.damping)
        if t > 0.5:
            errs.append(qd_ref - d.qvel)
        sim.step(np.clip(u, -sim.torque_limits, sim.torque_limits))
    assert np.sqrt(np.mean(np.square(errs))) < 0.025


def test_closed_loop_linear_ds_reach_and_target_move(wam_sim):
    setup = wam_sim.setup
    x0 = setup.reduced().kinematics(setup.q_home).position
    target = x0 + np.array([0.0, 0.1, 0.15])
    r = run_reach(wam_sim, DSPolicy(LinearDS()), target, duration=2.0, control_dt=0.01)
    assert r.final_error < 0.01
    moved = run_reach(wam_sim, DSPolicy(LinearDS()), target, duration=3.0, control_dt=0.01,
                      perturbations=[MoveGoal(1.0, target + np.array([0.0, -0.1, 0.0]))])
    np.testing.assert_allclose(moved.target[-1], target + [0, -0.1, 0])
    assert moved.final_error < 0.01
    pushed = run_reach(wam_sim, DSPolicy(LinearDS()), target, duration=3.0, control_dt=0.01,
                       perturbations=[ForcePush(0.5, np.array([0.0, 0.0, 40.0]), 0.1)])
    assert pushed.final_error < 0.01 and settle_time(pushed) < 3.0


@pytest.mark.skipif(
    __import__("lfdkit.datasets.dsopt", fromlist=["x"]).find_shared_dsopt() is None,
    reason="ds-opt recordings (shared/data/dsopt beside the checkout) not found",
)
def test_closed_loop_seds_reach_ends_within_1cm(wam_sim):
    from lfdkit.bench.robot_fixtures import cshape_seds, place_reach

    model, demos = cshape_seds(n_components=3, max_iter=60, n_points=40)
    setup = wam_sim.setup
    target = np.array([0.5, 0.0, 0.55])
    starts, q0s, res = place_reach(setup, demos.demos[0].x[:1], target)
    assert res[0] < 1e-4
    r = run_reach(wam_sim, DSPolicy(model, scale=5.0), target, duration=2.5, q0=q0s[0], control_dt=0.002, refs="full")
    assert r.final_error < 0.01
    assert r.peak_speed > 0.5  # it did move fast


def test_bad_inputs(wam_sim):
    with pytest.raises(ValueError, match="task space"):
        run_reach(wam_sim, DSPolicy(LinearDS(dim=2)), np.zeros(3))
    with pytest.raises(ValueError, match="target must have 3"):
        run_reach(wam_sim, DSPolicy(LinearDS()), np.zeros(2))
    with pytest.raises(ValueError, match="refs must be"):
        run_reach(wam_sim, DSPolicy(LinearDS()), np.zeros(3), refs="position")
    task = wam_sim.setup.reduced()
    q, residual = inverse_kinematics(task, np.array([3.0, 0.0, 0.0]), wam_sim.setup.q_home)
    assert residual > 1.5  # out of reach: the residual says how far


def test_matplotlib_frames_and_gif(wam_sim, tmp_path):
    from lfdkit.viz.render import render_frames, save_gif

    setup = wam_sim.setup
    x0 = setup.reduced().kinematics(setup.q_home).position
    r = run_reach(wam_sim, DSPolicy(LinearDS()), x0 + [0, 0.05, 0.05], duration=0.2, control_dt=0.01)
    frames, backend = render_frames(wam_sim, r, fps=10, width=160, height=120, backend="matplotlib")
    assert backend == "matplotlib" and len(frames) == 3 and frames[0].shape == (120, 160, 3)
    path = save_gif(frames, tmp_path / "a.gif", fps=10)
    assert path.stat().st_size > 0


def test_reach_accepts_only_robot_perturbations(wam_sim):
    from lfdkit.core.perturbations import Push

    with pytest.raises(ValueError, match="MoveGoal or ForcePush"):
        run_reach(wam_sim, DSPolicy(LinearDS()), np.zeros(3), duration=0.01, perturbations=[Push(0.0, np.zeros(3))])
    with pytest.raises(ValueError, match="new_goal"):
        run_reach(wam_sim, DSPolicy(LinearDS()), np.zeros(3), duration=0.01, perturbations=[MoveGoal(0.0, np.zeros(2))])


@pytest.mark.skipif(
    __import__("lfdkit.datasets.dsopt", fromlist=["x"]).find_shared_dsopt() is None,
    reason="ds-opt recordings (shared/data/dsopt beside the checkout) not found",
)
def test_ds_policy_matches_the_public_seds_derivatives():
    from lfdkit.bench.robot_fixtures import cshape_seds

    model, _ = cshape_seds(n_components=3, max_iter=30, n_points=40)
    target = np.array([0.5, 0.0, 0.55])
    policy = DSPolicy(model, scale=3.0)
    x = target + np.array([0.05, -0.1, 0.2])
    out = policy.step(x, None, 0.0, 1e-3, target, order=3)
    ref = model.derivatives(x - target + model.attractor_, 3)
    for k in range(3):
        np.testing.assert_allclose(out[k], 3.0 ** (k + 1) * ref[k], rtol=1e-10, atol=1e-12)
