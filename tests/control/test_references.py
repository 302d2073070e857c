"""Cartesian-to-joint references (SEDS-on-neoDavid thesis, eqs. 5.1-5.10): pseudo-inverse derivatives, null space, ramp-up."""

import warnings

import numpy as np
import pytest
from fd_reference import SAFETY, derivative_reference

from lfdkit.control._kernels import references_single
from lfdkit.control.references import (
    NullSpaceGains,
    SingularJacobianWarning,
    cartesian_to_joint_references,
    joint_references,
    null_space_projection,
    pseudo_inverse,
    pseudo_inverse_derivatives,
    ramp_up,
)
from lfdkit.robots.chains import reduce_chain
from lfdkit.robots.dh import wam

TASK = reduce_chain(wam(0.1), active=[0, 1, 2, 3, 4], rows="position")


def _traj(rng):
    a, b, w = rng.normal(size=(3, 5))
    q = lambda t: a + 0.5 * np.sin(w * t + b)  # noqa: E731
    qd = lambda t: 0.5 * w * np.cos(w * t + b)  # noqa: E731
    qdd = lambda t: -0.5 * w**2 * np.sin(w * t + b)  # noqa: E731
    return q, qd, qdd


def test_pseudo_inverse_and_damping():
    J = np.random.default_rng(0).normal(size=(3, 5))
    np.testing.assert_allclose(pseudo_inverse(J, 0.0), np.linalg.pinv(J), atol=1e-12)
    np.testing.assert_allclose(J @ pseudo_inverse(J), np.eye(3), atol=1e-3)
    np.testing.assert_allclose(pseudo_inverse(J, 0.1), J.T @ np.linalg.inv(J @ J.T + 0.1 * np.eye(3)), atol=1e-12)


def test_singular_jacobian_warns_and_damps():
    J = np.zeros((3, 5))
    J[0, 0] = J[1, 1] = 1.0  # rank 2
    with pytest.warns(SingularJacobianWarning, match="damped"):
        Jp = pseudo_inverse(J, 0.0)
    assert np.isfinite(Jp).all()
    with pytest.raises(ValueError, match="at most as many rows"):
        pseudo_inverse(np.zeros((5, 3)))


@pytest.mark.parametrize("damping", [0.0, 1e-4])
def test_pseudo_inverse_derivatives_match_finite_differences(damping):
    # references and error bounds from fd_reference (Richardson, h = 1e-3); the bound is asserted to lie well
    # inside the fixed tolerances, which are kept
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd, qdd = _traj(rng)
        t = rng.uniform(0, 2)
        k = TASK.kinematics(q(t), qd(t), qdd(t))
        Jp, Jpd, Jpdd = pseudo_inverse_derivatives(k.J, k.J_dot, k.J_ddot, damping)
        P = lambda s: pseudo_inverse(TASK.jacobian(q(s)), damping)  # noqa: E731
        fd1, err1 = derivative_reference(P, t)
        assert SAFETY * err1 < 1e-6 + 1e-5 * np.abs(fd1).max()
        np.testing.assert_allclose(Jpd, fd1, rtol=0, atol=SAFETY * err1)
        np.testing.assert_allclose(Jpd, fd1, rtol=1e-5, atol=1e-6)
        Pd = lambda s: pseudo_inverse_derivatives(  # noqa: E731
            TASK.jacobian(q(s)), TASK.kinematics(q(s), qd(s)).J_dot, None, damping)[1]
        fd2, err2 = derivative_reference(Pd, t)
        assert SAFETY * err2 < 1e-5 + 1e-4 * np.abs(fd2).max()
        np.testing.assert_allclose(Jpdd, fd2, rtol=0, atol=SAFETY * err2)
        np.testing.assert_allclose(Jpdd, fd2, rtol=1e-4, atol=1e-5)


def test_joint_references_reproduce_cartesian_signals():
    """Along a joint trajectory, x-derivatives mapped back through eq. 5.1 give the trajectory's q-derivatives
    up to a null-space component: J qdot_d = xdot and the Cartesian acceleration / jerk are reproduced."""
    rng = np.random.default_rng(2)
    q, qd, qdd = _traj(rng)
    t = 0.3
    k = TASK.kinematics(q(t), qd(t), qdd(t))
    xdot, xddot = k.J @ qd(t), k.J_dot @ qd(t) + k.J @ qdd(t)
    Jp, _, _ = pseudo_inverse_derivatives(k.J, k.J_dot, k.J_ddot, 0.0)
    v, _, _ = joint_references(Jp, None, None, xdot)
    np.testing.assert_allclose(k.J @ v, xdot, atol=1e-12)
    # with J_dot evaluated at (q, qdot_d), the joint acceleration reference reproduces xddot (eq. 5.1b)
    kd = TASK.kinematics(q(t), v)
    _, a, _ = joint_references(Jp, kd.J_dot, None, xdot, xddot)
    np.testing.assert_allclose(kd.J_dot @ v + k.J @ a, xddot, atol=1e-12)


def test_null_space_term_leaves_end_effector_velocity_unchanged():
    rng = np.random.default_rng(3)
    gains = NullSpaceGains()
    q, qd, qdd = _traj(rng)
    t = 0.7
    k = TASK.kinematics(q(t), qd(t), qdd(t))
    xdot = np.array([0.1, -0.2, 0.3])
    with_null = cartesian_to_joint_references(k.J, k.J_dot, k.J_ddot, xdot, q=q(t), qdot=qd(t), gains=gains, damping=0.0)
    without = cartesian_to_joint_references(k.J, k.J_dot, k.J_ddot, xdot, damping=0.0)
    assert np.linalg.norm(with_null.qdot - without.qdot) > 1e-2  # the null-space term does something
    np.testing.assert_allclose(k.J @ with_null.qdot, xdot, atol=1e-12)


def test_null_space_projection_derivatives():
    # N' and N'' against Richardson-extrapolated central differences (fd_reference): with the plain central
    # difference at h = 1e-5 the rounding error of N' (delta ~ 1e-10 here, J nearly singular) gives ~1e-5 / 1e-5
    # = 1e-5, the old tolerance, and its exact value depended on the BLAS kernel; the reference below is good to
    # ~5e-7 and its own error bound decides the tolerance
    rng = np.random.default_rng(4)
    q, qd, qdd = _traj(rng)
    t = 0.2

    def N_at(s):
        k = TASK.kinematics(q(s), qd(s), qdd(s))
        Jp, Jpd, Jpdd = pseudo_inverse_derivatives(k.J, k.J_dot, k.J_ddot)
        return null_space_projection(k.J, k.J_dot, k.J_ddot, Jp, Jpd, Jpdd)

    N, Nd, Ndd = N_at(t)
    fd1, err1 = derivative_reference(lambda s: N_at(s)[0], t)
    fd2, err2 = derivative_reference(lambda s: N_at(s)[1], t)
    assert SAFETY * err1 < 1e-6 and SAFETY * err2 < 1e-5
    np.testing.assert_allclose(Nd, fd1, rtol=0, atol=SAFETY * err1)
    np.testing.assert_allclose(Ndd, fd2, rtol=0, atol=SAFETY * err2)
    np.testing.assert_allclose(Nd, fd1, atol=1e-6)
    np.testing.assert_allclose(Ndd, fd2, atol=1e-5)


def test_thesis_gains_and_ramp():
    g = NullSpaceGains()
    np.testing.assert_allclose(g.K, [5, 5, 5, 5, 2])
    np.testing.assert_allclose(g.D, [1, 1, 1, 1, 0.1])
    np.testing.assert_allclose(np.rad2deg(g.q_nominal), [0, 30, 0, 30, 0])
    np.testing.assert_allclose(NullSpaceGains.for_joints(7).K, [5, 5, 5, 5, 2, 2, 2])
    np.testing.assert_allclose(ramp_up([0.0, 0.1, 1 / 6, 1.0], 6.0), [0.0, 0.6, 1.0, 1.0])
    with pytest.raises(ValueError, match="D must have shape"):
        NullSpaceGains(K=[1.0, 2.0], D=[1.0], q_nominal=[0.0, 0.0])


def test_numba_kernel_equals_numpy_references():
    rng = np.random.default_rng(5)
    q, qd, qdd = _traj(rng)
    t = 0.05
    k = TASK.kinematics(q(t), qd(t), qdd(t))
    v, a, j = rng.normal(size=(3, 3))
    g = NullSpaceGains()
    ref = cartesian_to_joint_references(k.J, k.J_dot, k.J_ddot, v, a, j, q(t), qd(t), gains=g, t=t)
    out = references_single(k.J, k.J_dot, k.J_ddot, v, a, j, 3, q(t), qd(t), g.K, g.D, g.q_nominal, True, 1e-4,
                            *[min(1.0, kap * t) for kap in (6.0, 20.0, 50.0)])
    for x, y in zip(out, (ref.qdot, ref.qddot, ref.q3)):
        np.testing.assert_allclose(x, y, atol=1e-10)


def test_torque_command_kernel_matches_references_and_tracking_torque():
    """The fused per-period kernel = references_single (eqs. 5.1-5.6, 5.10) + tracking_torque + clipping."""
    from lfdkit.control import torque_command
    from lfdkit.control._kernels import references_single
    from lfdkit.robots.arm import tracking_torque

    rng = np.random.default_rng(3)
    m, n = 6, 7
    J, Jd, Jdd = rng.normal(size=(3, m, n))
    sig = rng.normal(size=(3, m))
    q, qd = rng.normal(size=(2, n))
    null = np.vstack([np.full(n, 5.0), np.full(n, 1.0), rng.normal(size=n)])
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    bias, Kv, dampj = rng.normal(size=n), np.full(n, 25.0), np.full(n, 0.5)
    lim = np.full(n, 1e6)
    for order in (1, 2, 3):
        scal = np.array([1e-4, 0.7, 0.8, 0.9, 0.01, 0.0])
        out = np.zeros((4, n))
        sat = torque_command(J, Jd, Jdd, sig, order, q, qd, null, True, scal, M, bias, Kv, dampj, lim, out)
        qdr, qddr, q3r = references_single(J, Jd, Jdd, sig[0], sig[1], sig[2], order, q, qd, null[0], null[1], null[2],
                                           True, 1e-4, 0.7, 0.8, 0.9)
        u = tracking_torque(M, bias, qd, qdr, Kv, qddr if order >= 2 else None, q3r if order >= 3 else None, 0.01, dampj)
        np.testing.assert_allclose(out[:3], [qdr, qddr, q3r], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out[3], u, rtol=1e-10, atol=1e-10)
        assert not sat
    small = np.full(n, 1e-3)
    assert torque_command(J, Jd, Jdd, sig, 3, q, qd, null, True, scal, M, bias, Kv, dampj, small, out)
    assert np.all(np.abs(out[3]) <= 1e-3)
