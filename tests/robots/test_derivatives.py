"""J_dot and J_ddot against finite differences along random joint trajectories, MuJoCo's mj_jacDot, numba kernel."""

import mujoco
import numpy as np
import pytest

from lfdkit.robots.kernels import kinematics_single
from lfdkit.robots.chains import icub_arm
from lfdkit.robots.derivatives import chain_kinematics, jacobian_ddot, jacobian_dot
from lfdkit.robots.dh import DHChain, wam
from lfdkit.robots.arm.mjcf import build_model


def _trajectory(n, rng):
    a, b, c, w = rng.normal(size=(4, n))
    q = lambda t: a + b * t + 0.5 * np.sin(w * t) + 0.2 * c * t**2  # noqa: E731
    qd = lambda t: b + 0.5 * w * np.cos(w * t) + 0.4 * c * t  # noqa: E731
    qdd = lambda t: -0.5 * w**2 * np.sin(w * t) + 0.4 * c  # noqa: E731
    return q, qd, qdd


@pytest.mark.parametrize("chain", [wam(0.1), icub_arm("right"),
                                   DHChain(np.random.default_rng(5).normal(size=(6, 4)), convention="modified")],
                         ids=["wam", "icub", "modified"])
def test_jdot_jddot_match_finite_differences(chain):
    rng = np.random.default_rng(0)
    h = 1e-5
    for _ in range(3):
        q, qd, qdd = _trajectory(chain.n_joints, rng)
        t = rng.uniform(0, 1)
        k = chain_kinematics(chain, q(t), qd(t), qdd(t))
        fd_dot = (chain.jacobian(q(t + h)) - chain.jacobian(q(t - h))) / (2 * h)
        np.testing.assert_allclose(k.J_dot, fd_dot, atol=1e-7)
        fd_ddot = (jacobian_dot(chain, q(t + h), qd(t + h)) - jacobian_dot(chain, q(t - h), qd(t - h))) / (2 * h)
        np.testing.assert_allclose(k.J_ddot, fd_ddot, atol=1e-6)


def test_batched_equals_loop_and_rows():
    chain = wam()
    rng = np.random.default_rng(2)
    Q, Qd, Qdd = rng.normal(size=(3, 4, 7))
    Jdd = jacobian_ddot(chain, Q, Qd, Qdd, rows="position")
    assert Jdd.shape == (4, 3, 7)
    for i in range(4):
        np.testing.assert_allclose(Jdd[i], jacobian_ddot(chain, Q[i], Qd[i], Qdd[i])[:3], atol=1e-13)
    with pytest.raises(ValueError, match="shape of q"):
        jacobian_dot(chain, Q, Qd[:, :6])
    with pytest.raises(ValueError, match="rows must be"):
        chain_kinematics(chain, Q[0], rows="speed")


def test_jdot_matches_mujoco_jacdot():
    chain = wam(0.1)
    m = build_model(chain)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    q, qd = rng.normal(size=(2, 7))
    d.qpos[:], d.qvel[:] = q, qd
    mujoco.mj_forward(m, d)
    jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
    mujoco.mj_jacDot(m, d, jp, jr, d.site_xpos[m.site("tool").id], m.site_bodyid[m.site("tool").id])
    np.testing.assert_allclose(np.vstack([jp, jr]), jacobian_dot(chain, q, qd), atol=1e-10)


def test_numba_kernel_equals_numpy():
    for chain in (wam(0.1), DHChain(np.random.default_rng(6).normal(size=(5, 4)), convention="modified")):
        rng = np.random.default_rng(1)
        q, qd, qdd = rng.normal(size=(3, chain.n_joints))
        T, J, Jd, Jdd = kinematics_single(chain.table, chain.convention == "modified", chain.base, chain.tool, q, qd, qdd, 2)
        k = chain_kinematics(chain, q, qd, qdd)
        np.testing.assert_allclose(T, k.pose, atol=1e-13)
        np.testing.assert_allclose(J, k.J, atol=1e-13)
        np.testing.assert_allclose(Jd, k.J_dot, atol=1e-12)
        np.testing.assert_allclose(Jdd, k.J_ddot, atol=1e-11)
