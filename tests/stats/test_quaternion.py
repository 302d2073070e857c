"""Unit-quaternion geometry: round trips, isometries, Frechet mean, conversions vs scipy."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfdkit.stats import quaternion as Q


def _tangent(p, rng, scale=1.0):
    v = rng.standard_normal(p.shape) * scale
    return v - np.sum(v * p, axis=1, keepdims=True) * p


def test_log_exp_round_trip_seeded_loop():
    for seed in range(10):
        rng = np.random.default_rng(seed)
        p = Q.random_quaternions(50, rng)
        q = Q.align_sign(Q.random_quaternions(50, rng), p)
        v = Q.quat_log(p, q)
        assert np.allclose(np.sum(v * p, axis=1), 0.0, atol=1e-12)
        assert np.allclose(Q.quat_exp(p, v), q, atol=1e-10)
        assert np.allclose(np.linalg.norm(v, axis=1), Q.quat_distance(p, q), atol=1e-10)
        # exp then log (norm < pi/2 so the antipodal flip does not change anything)
        w = _tangent(p, rng)
        w *= (np.pi / 2 * 0.99 * rng.uniform(size=(50, 1))) / np.linalg.norm(w, axis=1, keepdims=True)
        assert np.allclose(Q.quat_log(p, Q.quat_exp(p, w)), w, atol=1e-10)


def test_small_angles_are_stable():
    p = Q.quat_identity(1)
    v = np.array([[0.0, 1e-14, 0.0, 0.0]])
    assert np.allclose(Q.quat_log(p, Q.quat_exp(p, v)), v, atol=1e-20)
    assert np.allclose(Q.quat_log(p, p), 0.0)


def test_parallel_transport_is_isometry_and_lands_in_target_tangent_space():
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        p = Q.random_quaternions(40, rng)
        q = Q.align_sign(Q.random_quaternions(40, rng), p)
        a, b = _tangent(p, rng), _tangent(p, rng)
        ta, tb = Q.parallel_transport(p, q, a), Q.parallel_transport(p, q, b)
        assert np.allclose(np.sum(ta * q, axis=1), 0.0, atol=1e-12)
        assert np.allclose(np.sum(ta * tb, axis=1), np.sum(a * b, axis=1), atol=1e-10)
        # log_p(q) transports to -log_q(p); transporting back is the identity
        assert np.allclose(Q.parallel_transport(p, q, Q.quat_log(p, q)), -Q.quat_log(q, p), atol=1e-10)
        assert np.allclose(Q.parallel_transport(q, p, ta), a, atol=1e-10)


def test_frechet_mean_of_symmetric_samples():
    rng = np.random.default_rng(3)
    mu = Q.random_quaternions(1, rng)[0]
    V = _tangent(np.tile(mu, (20, 1)), rng, 0.3)
    samples = np.vstack([Q.quat_exp(mu, V), Q.quat_exp(mu, -V)])
    samples[::3] *= -1.0  # antipodal copies are the same orientations
    est = Q.frechet_mean(samples)
    assert Q.quat_distance(est, mu) < 1e-9
    # a two-point mean is the geodesic midpoint
    a, b = Q.random_quaternions(2, rng)
    mid = Q.slerp(a, b, [0.5])[0]
    assert Q.quat_distance(Q.frechet_mean(np.vstack([a, b])), mid) < 1e-9


def test_conversions_match_scipy_and_round_trip():
    rng = np.random.default_rng(4)
    R = Rotation.random(30, random_state=5)
    q = Q.quat_from_matrix(R.as_matrix())
    assert np.allclose(Q.quat_to_matrix(q), R.as_matrix(), atol=1e-12)
    rv = R.as_rotvec()
    assert np.allclose(Q.quat_to_rotvec(Q.quat_from_rotvec(rv)), rv, atol=1e-10)
    # log coordinates at the identity are half the rotation vector
    assert np.allclose(Q.log_coords(Q.quat_identity(), Q.quat_from_rotvec(rv)), rv / 2, atol=1e-10)
    # tangent coordinates are an isometry and invert
    p = Q.random_quaternions(30, rng)
    u = rng.standard_normal((30, 3))
    v = Q.from_tangent_coords(p, u)
    assert np.allclose(np.sum(v * p, axis=1), 0.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(v, axis=1), np.linalg.norm(u, axis=1))
    assert np.allclose(Q.tangent_coords(p, v), u)
    # Hamilton product composes rotations like scipy (q1 * q2 = apply q2 then q1)
    q1, q2 = Q.random_quaternions(2, rng)
    r12 = Rotation.from_quat(q1, scalar_first=True) * Rotation.from_quat(q2, scalar_first=True)
    assert np.allclose(Q.quat_to_matrix(Q.quat_multiply(q1, q2)), r12.as_matrix())


def test_antipodal_handling_and_continuity():
    rng = np.random.default_rng(6)
    q = Q.random_quaternions(10, rng)
    assert np.allclose(Q.quat_distance(q, -q), 0.0)
    assert np.allclose(Q.quat_distance(q, -q, antipodal=False), np.pi)
    seq = Q.slerp(q[0], q[1], np.linspace(0, 1, 20))
    flipped = seq * np.where(rng.uniform(size=20) < 0.5, -1.0, 1.0)[:, None]
    cont = Q.make_continuous(flipped)
    assert np.all(np.sum(cont[1:] * cont[:-1], axis=1) > 0)
    assert np.allclose(np.abs(np.sum(cont * seq, axis=1)), 1.0)


def test_bad_input():
    with pytest.raises(ValueError, match="unit quaternions"):
        Q.quat_log(Q.quat_identity(), [1.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        Q.quat_exp([np.nan, 0, 0, 0], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="antipodal"):
        Q.parallel_transport(Q.quat_identity(), -Q.quat_identity(), [0, 1.0, 0, 0])
    with pytest.raises(ValueError, match="rotation matrices"):
        Q.quat_from_matrix(np.diag([1.0, 1.0, -1.0]))
