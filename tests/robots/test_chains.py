"""D-H chains: FK and Jacobians against MuJoCo (mj_jacSite) and finite differences; tables and joint selection."""

import mujoco
import numpy as np
import pytest

from lfdkit.robots.chains import ICUB_RIGHT_ARM_TABLE, chain_from_table, get_robot, icub_arm, reduce_chain
from lfdkit.robots.dh import DHChain, wam
from lfdkit.robots.arm.mjcf import build_model

CHAINS = {
    "wam": lambda: wam(0.1),
    "icub-right": lambda: icub_arm("right"),
    "icub-left": lambda: icub_arm("left"),
    "modified": lambda: DHChain(np.random.default_rng(3).normal(size=(6, 4)) * 0.3, convention="modified"),
}


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_fk_and_jacobian_match_mujoco(name):
    chain = CHAINS[name]()
    m = build_model(chain)
    d = mujoco.MjData(m)
    sid = m.site("tool").id
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-2, 2, chain.n_joints)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        T = chain.forward_kinematics(q)
        np.testing.assert_allclose(d.site_xpos[sid], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(d.site_xmat[sid].reshape(3, 3), T[:3, :3], atol=1e-12)
        np.testing.assert_allclose(np.vstack([jp, jr]), chain.jacobian(q), atol=1e-12)


@pytest.mark.parametrize("name", ["wam", "icub-right"])
def test_position_jacobian_matches_finite_differences(name):
    chain = CHAINS[name]()
    q = np.random.default_rng(1).uniform(-1, 1, chain.n_joints)
    h = 1e-6
    fd = np.column_stack([
        (chain.forward_kinematics(q + h * e)[:3, 3] - chain.forward_kinematics(q - h * e)[:3, 3]) / (2 * h)
        for e in np.eye(chain.n_joints)
    ])
    np.testing.assert_allclose(chain.jacobian(q)[:3], fd, atol=1e-8)


def test_icub_table_conversion():
    chain = icub_arm("right")
    assert chain.n_joints == 7
    # row 2 of Table B.1: d = -143.3 mm, r = -23.264 mm, theta = 59 deg, alpha = 90 deg
    np.testing.assert_allclose(chain.table[2], [-0.023264, np.pi / 2, -0.1433, np.deg2rad(59)])
    np.testing.assert_allclose(chain.tool[:3, 3], [0, 0, -0.1373])
    same = chain_from_table({"d": ICUB_RIGHT_ARM_TABLE[:, 0], "a": ICUB_RIGHT_ARM_TABLE[:, 1],
                             "theta": ICUB_RIGHT_ARM_TABLE[:, 2], "alpha": ICUB_RIGHT_ARM_TABLE[:, 3]},
                            length_unit="mm", angle_unit="deg")
    q = np.linspace(-0.5, 0.5, 7)
    np.testing.assert_allclose(same.forward_kinematics(q), chain.forward_kinematics(q), atol=1e-14)


def test_user_table_errors(tmp_path):
    with pytest.raises(ValueError, match="missing \\['alpha'\\]"):
        chain_from_table({"d": [0.1], "r": [0.2], "theta": [0.0]})
    with pytest.raises(ValueError, match="4 columns"):
        chain_from_table(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="row 0, column 'r'"):
        chain_from_table([[0.1, np.nan, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0]])
    with pytest.raises(ValueError, match="q must have shape"):
        wam().jacobian(np.zeros(6))
    p = tmp_path / "arm.csv"
    p.write_text("d_mm,r_mm,theta_deg,alpha_deg\n0,100,0,90\n0,200,0,0\n")
    c = get_robot(str(p))
    np.testing.assert_allclose(c.forward_kinematics(np.zeros(2))[:3, 3], [0.3, 0, 0], atol=1e-12)
    with pytest.raises(ValueError, match="robot must be one of"):
        get_robot("no-such-robot")


def test_reduced_chain_locks_joints_and_selects_rows():
    chain = wam()
    q_locked = np.array([0, 0, 0, 0, 0, 0.3, -0.2])
    red = reduce_chain(chain, active=[0, 1, 2, 3, 4], q_locked=q_locked, rows="position")
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    full = np.r_[q, 0.3, -0.2]
    np.testing.assert_allclose(red.forward_kinematics(q), chain.forward_kinematics(full))
    J = red.jacobian(q)
    assert J.shape == (3, 5)
    np.testing.assert_allclose(J, chain.jacobian(full)[:3, :5])
    with pytest.raises(ValueError, match="active joints"):
        red.jacobian(np.zeros(7))
    with pytest.raises(ValueError, match="distinct joint indices"):
        reduce_chain(chain, active=[0, 0, 9])
