"""D-H chains: forward kinematics, geometric Jacobian (finite differences), the WAM table."""

import numpy as np
import pytest

from lfdkit.robots import DHChain, wam


def _rot_log(Rm):
    """Rotation vector of a small rotation matrix."""
    return 0.5 * np.array([Rm[2, 1] - Rm[1, 2], Rm[0, 2] - Rm[2, 0], Rm[1, 0] - Rm[0, 1]])


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_jacobian_matches_finite_differences(convention):
    chain = DHChain(wam().table, "wam", convention=convention)
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, chain.n_joints)
    J = chain.jacobian(q)
    T0 = chain.forward_kinematics(q)
    eps = 1e-6
    for i in range(chain.n_joints):
        dq = np.zeros(chain.n_joints)
        dq[i] = eps
        Tp, Tm = chain.forward_kinematics(q + dq), chain.forward_kinematics(q - dq)
        assert np.allclose((Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), J[:3, i], atol=1e-7)
        w = _rot_log(Tp[:3, :3] @ T0[:3, :3].T) / eps
        assert np.allclose(w, J[3:, i], atol=1e-5)


def test_wam_zero_configuration_and_batching():
    chain = wam()
    T = chain.forward_kinematics(np.zeros(7))
    assert np.allclose(T[:3, 3], [0.0, 0.0, 0.55 + 0.3 + 0.06])  # straight up
    assert np.allclose(T[:3, :3], np.eye(3), atol=1e-12)
    q = np.random.default_rng(1).uniform(-1, 1, (4, 3, 7))
    Jb = chain.jacobian(q)
    assert Jb.shape == (4, 3, 6, 7)
    assert np.allclose(Jb[2, 1], chain.jacobian(q[2, 1]))
    assert np.allclose(chain.forward_kinematics(q)[3, 2], chain.forward_kinematics(q[3, 2]))
    peg = wam(tool_length=0.1)
    assert np.allclose(peg.forward_kinematics(np.zeros(7))[2, 3], 1.01)


def test_standard_dh_link_transform_by_hand():
    a, alpha, d, th = 0.3, 0.7, 0.2, 0.4
    chain = DHChain(np.array([[a, alpha, d, 0.0]]), "one")
    Rz = np.array([[np.cos(th), -np.sin(th), 0, 0], [np.sin(th), np.cos(th), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    Tz = np.eye(4)
    Tz[2, 3] = d
    Tx = np.eye(4)
    Tx[0, 3] = a
    Rx = np.array([[1, 0, 0, 0], [0, np.cos(alpha), -np.sin(alpha), 0], [0, np.sin(alpha), np.cos(alpha), 0], [0, 0, 0, 1]])
    assert np.allclose(chain.forward_kinematics(np.array([th])), Rz @ Tz @ Tx @ Rx)
    mod = DHChain(np.array([[a, alpha, d, 0.0]]), "one", convention="modified")
    assert np.allclose(mod.forward_kinematics(np.array([th])), Rx @ Tx @ Rz @ Tz)


def test_bad_input():
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 7\)"):
        wam().jacobian(np.zeros(6))
    with pytest.raises(ValueError, match="convention"):
        DHChain(np.zeros((2, 4)), convention="craig")
