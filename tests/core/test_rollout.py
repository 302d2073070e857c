"""Tests of lfdkit.core.rollout against closed forms."""

import numpy as np
import pytest

from lfdkit.ds.base import FirstOrderDS
from lfdkit.core.rollout import Hold, MoveGoal, Push, RolloutResult, StopRule, rollout


def decay(x, t):
    return -x


def oscillator(x, v, t):
    return -x


# ---- accuracy ------------------------------------------------------------------------------
def test_euler_on_linear_decay_is_the_exact_geometric_sequence():
    dt, n = 0.05, 40
    res = rollout(decay, [1.0, -2.0], dt, n)
    k = np.arange(n + 1)
    np.testing.assert_allclose(res.x[0], np.outer((1 - dt) ** k, [1.0, -2.0]), rtol=1e-12)
    np.testing.assert_allclose(res.xdot[0], -res.x[0], rtol=1e-12)
    np.testing.assert_allclose(res.t, k * dt)
    assert res.xddot is None


def test_rk4_error_shrinks_as_dt_to_the_fourth():
    errors = []
    for dt in (0.2, 0.1, 0.05):
        res = rollout(decay, [1.0], dt, int(round(2.0 / dt)), method="rk4")
        errors.append(abs(res.x[0, -1, 0] - np.exp(-2.0)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 14) & (ratios < 18)), ratios  # 2^4 = 16
    assert errors[-1] < 1e-7


def test_euler_error_shrinks_linearly():
    errors = [abs(rollout(decay, [1.0], dt, int(round(1 / dt))).x[0, -1, 0] - np.exp(-1)) for dt in (0.02, 0.01)]
    assert 1.9 < errors[0] / errors[1] < 2.1


def test_harmonic_oscillator_energy():
    dt, n = 0.01, 1000
    x0, v0 = np.array([1.0, 0.0]), np.array([0.0, 0.5])
    e0 = 0.5 * (x0 @ x0 + v0 @ v0)
    rk = rollout(oscillator, x0, dt, n, order=2, method="rk4", xdot0=v0)
    energy = 0.5 * (np.sum(rk.x[0] ** 2, axis=1) + np.sum(rk.xdot[0] ** 2, axis=1))
    assert np.max(np.abs(energy - e0)) < 1e-9
    np.testing.assert_allclose(rk.x[0, -1], x0 * np.cos(10.0) + v0 * np.sin(10.0), atol=1e-8)
    np.testing.assert_allclose(rk.xddot[0], -rk.x[0], atol=1e-15)
    # explicit Euler multiplies the energy by exactly (1 + dt^2) per step
    eu = rollout(oscillator, x0, dt, n, order=2, method="euler", xdot0=v0)
    energy = 0.5 * (np.sum(eu.x[0] ** 2, axis=1) + np.sum(eu.xdot[0] ** 2, axis=1))
    np.testing.assert_allclose(energy, e0 * (1 + dt**2) ** np.arange(n + 1), rtol=1e-10)


def test_time_driven_policy_uses_t():
    res = rollout(lambda x, t: np.full_like(x, np.cos(t)), [0.0], 0.01, 300, method="rk4", t0=1.0)
    np.testing.assert_allclose(res.x[0, :, 0], np.sin(res.t) - np.sin(1.0), atol=1e-10)


# ---- vectorisation -------------------------------------------------------------------------------
@pytest.mark.parametrize("method, calls_per_step", [("euler", 1), ("rk4", 4)])
def test_many_starts_in_one_call_per_stage(method, calls_per_step):
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    calls = []

    def f(x, t):
        calls.append(x.shape[0])
        return x @ A.T

    x0 = np.random.default_rng(0).normal(size=(5, 2))
    res = rollout(f, x0, 0.01, 50, method=method)
    assert len(calls) == 50 * calls_per_step + 1 and set(calls) == {5}
    for i in range(5):
        single = rollout(lambda x, t: x @ A.T, x0[i], 0.01, 50, method=method)
        np.testing.assert_allclose(res.x[i], single.x[0], rtol=1e-13)
    assert res.x.shape == res.xdot.shape == (5, 51, 2)
    assert np.all(res.n_steps_taken == 50) and not res.converged.any()


# ---- stop rules -------------------------------------------------------------------------------------
def test_velocity_stop_with_patience_freezes_each_start():
    dt, tol, patience = 0.01, 0.1, 4
    x0 = np.array([[1.0], [5.0]])
    res = rollout(decay, x0, dt, 2000, stop=StopRule(velocity_tol=tol, patience=patience))
    # |xdot_k| = x0 (1 - dt)^k < tol first at k*, stop after `patience` such samples
    first = np.ceil(np.log(tol / x0[:, 0]) / np.log(1 - dt)).astype(int)
    np.testing.assert_array_equal(res.n_steps_taken, first + patience - 1)
    assert res.converged.all() and res.x.shape[1] == res.n_steps_taken.max() + 1
    trajs = res.trajectories()
    assert [len(tr) for tr in trajs] == list(res.n_steps_taken + 1)
    np.testing.assert_array_equal(res.x[0, res.n_steps_taken[0]:], trajs[0][-1:].repeat(
        res.x.shape[1] - res.n_steps_taken[0], axis=0))
    np.testing.assert_array_equal(res.final()[:, 0], [trajs[0][-1, 0], trajs[1][-1, 0]])


def test_all_together_waits_for_the_slowest():
    x0 = np.array([[1.0], [5.0]])
    alone = rollout(decay, x0, 0.01, 2000, stop=StopRule(velocity_tol=0.1, patience=4))
    together = rollout(decay, x0, 0.01, 2000, stop=StopRule(velocity_tol=0.1, patience=4, all_together=True))
    assert np.all(together.n_steps_taken == alone.n_steps_taken.max())
    assert together.converged.all()
    np.testing.assert_allclose(together.x[0, -1, 0], (1 - 0.01) ** together.n_steps_taken[0])


def test_goal_tolerance_and_unconverged_starts():
    goal = np.array([1.0, 1.0])
    res = rollout(lambda x, t: goal - x, [[0.0, 0.0], [1.0, 1.0]], 0.1, 20,
                  stop=StopRule(goal_tol=0.5), goal=goal)
    # start 1 is on the goal; start 0 reaches |goal - x| = sqrt(2) 0.9^k < 0.5 at k = 10
    np.testing.assert_array_equal(res.n_steps_taken, [10, 0])
    assert res.converged.all()
    short = rollout(lambda x, t: goal - x, [0.0, 0.0], 0.1, 5, stop=StopRule(goal_tol=0.5), goal=goal)
    assert short.n_steps_taken[0] == 5 and not short.converged[0]


def test_diverging_policy_is_frozen_and_flagged():
    def f(x, t):
        v = x.copy()
        v[np.abs(x[:, 0]) > 10] = np.nan
        return v

    res = rollout(f, [[1.0], [-0.0]], 0.5, 100, stop=StopRule(velocity_tol=1e-3))
    assert res.diverged.tolist() == [True, False]
    assert not res.converged[0] and res.converged[1]
    assert np.all(np.isfinite(res.x))
    assert res.x[0, res.n_steps_taken[0], 0] > 10


# ---- perturbations -------------------------------------------------------------------------------
def test_hold_keeps_x_fixed_while_time_passes():
    dt = 0.01
    res = rollout(decay, [1.0], dt, 300, perturbations=[Hold(t_start=1.0, duration=0.5)])
    held = (res.t >= 1.0 - 1e-12) & (res.t < 1.5 - 1e-12)
    assert held.sum() == 50
    x = res.x[0, :, 0]
    assert np.all(x[held] == x[100])
    assert np.all(res.xdot[0, held] == 0.0)
    # before and after: plain Euler decay, the hold only delays it by 50 steps
    np.testing.assert_allclose(x[:101], (1 - dt) ** np.arange(101), rtol=1e-12)
    np.testing.assert_allclose(x[150:], (1 - dt) ** (np.arange(150, 301) - 50), rtol=1e-12)


def test_hold_matters_for_a_time_driven_policy_and_zeroes_velocity():
    # a phase-driven second-order policy: the held time is lost, velocity restarts at 0
    res = rollout(lambda x, v, t: np.ones_like(x), [0.0], 0.01, 200, order=2, xdot0=[1.0],
                  perturbations=[Hold(0.5, 0.5)])
    k0, k1 = 50, 100
    assert np.all(res.x[0, k0:k1 + 1, 0] == res.x[0, k0, 0])
    assert np.all(res.xdot[0, k0:k1, 0] == 0.0)
    assert res.xdot[0, k1 + 1, 0] == pytest.approx(0.01)


def test_hold_does_not_trigger_velocity_stop():
    res = rollout(decay, [1.0], 0.01, 200, stop=StopRule(velocity_tol=0.5, patience=3),
                  perturbations=[Hold(0.1, 0.5)])
    assert res.n_steps_taken[0] > 60  # stopped only after the hold ended, when |x| < 0.5


def test_push_offsets_the_state_once():
    dt = 0.1
    res = rollout(decay, [[1.0, 0.0], [2.0, 0.0]], dt, 20, perturbations=[Push(t=1.0, offset=[0.0, 3.0])])
    k = 10
    np.testing.assert_allclose(res.x[:, k, 1], 3.0)
    np.testing.assert_allclose(res.x[:, k - 1, 1], 0.0)
    np.testing.assert_allclose(res.x[:, k:, 1], 3.0 * (1 - dt) ** np.arange(11)[None, :].repeat(2, 0))
    v = rollout(oscillator, [0.0], dt, 20, order=2, perturbations=[Push(0.5, [0.0], velocity_offset=[2.0])])
    assert v.xdot[0, 5, 0] == pytest.approx(2.0) and v.xdot[0, 4, 0] == 0.0


def test_move_goal_shifts_an_attractor_relative_ds():
    g0, g1 = np.array([0.0, 0.0]), np.array([2.0, -1.0])
    ds = lambda x, t: -2.0 * (x - g0)  # noqa: E731 - a DS learned with attractor g0
    res = rollout(ds, [[1.0, 1.0], [-1.0, 0.5]], 0.01, 1000, goal=g0, perturbations=[MoveGoal(2.0, g1)],
                  stop=StopRule(goal_tol=1e-3))
    assert res.converged.all()
    np.testing.assert_allclose(res.final(), [g1, g1], atol=1e-3)
    assert np.linalg.norm(res.x[0, 199] - g0) < 0.05  # close to the old goal before the move


def test_move_goal_passes_goal_to_a_goal_aware_policy():
    seen = []

    def ds(x, t, goal):
        seen.append(goal[0].copy())
        return goal - x

    res = rollout(ds, [0.0], 0.05, 400, method="rk4", goal=[1.0], perturbations=[MoveGoal(5.0, [-3.0])])
    assert seen[0] == 1.0 and seen[-1] == -3.0
    assert res.final()[0, 0] == pytest.approx(-3.0 + 4.0 * np.exp(-15.0), abs=1e-8)
    assert res.x[0, 100, 0] == pytest.approx(1.0 - np.exp(-5.0), abs=1e-8)


def test_first_order_ds_rollout_uses_the_integrator():
    class Linear(FirstOrderDS):
        n_dims_ = 2
        attractor_ = np.zeros(2)

        def _velocity(self, X):
            return -X

    res = Linear().rollout([1.0, 1.0], dt=0.1, n_steps=10)
    assert isinstance(res, RolloutResult)
    np.testing.assert_allclose(res.x[0, -1], 0.9**10)


# ---- validation ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(x0=np.zeros((2, 2, 2))), "x0 must have shape"),
        (dict(dt=0.0), "dt must be finite and > 0"),
        (dict(n_steps=0), "n_steps must be an integer >= 1"),
        (dict(method="leapfrog"), "method must be one of"),
        (dict(order=3), "order must be 1 or 2"),
        (dict(xdot0=[0.0, 0.0]), "xdot0 is only used with order=2"),
        (dict(stop=StopRule(goal_tol=0.1)), "goal_tol needs the goal"),
        (dict(perturbations=[MoveGoal(0.5, [1.0, 1.0])]), "pass the initial goal"),
        (dict(perturbations=["push"]), "must be a Hold, Push or MoveGoal"),
        (dict(perturbations=[Push(0.1, [1.0, 2.0, 3.0])]), r"offset must have shape \(2,\) or \(1, 2\)"),
        (dict(goal=[1.0]), r"goal must have shape \(2,\)"),
    ],
)
def test_invalid_arguments(kwargs, match):
    args = dict(f=decay, x0=[1.0, 1.0], dt=0.1, n_steps=5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        rollout(**args)


def test_policy_with_wrong_output_shape():
    with pytest.raises(ValueError, match=r"policy must return shape \(1, 2\)"):
        rollout(lambda x, t: x[:, :1], [1.0, 1.0], 0.1, 5)


def test_stop_rule_validation():
    with pytest.raises(ValueError, match="needs velocity_tol or goal_tol"):
        StopRule()
    with pytest.raises(ValueError, match="patience must be an integer >= 1"):
        StopRule(velocity_tol=0.1, patience=0)
    with pytest.raises(ValueError, match="Hold.duration must be finite and > 0"):
        Hold(0.0, -1.0)


def test_memory_is_bounded_before_the_rollout_starts():
    from lfdkit.core.rollout import MAX_ROLLOUT_BYTES, rollout_bytes

    assert MAX_ROLLOUT_BYTES == 2 * 2**30
    assert rollout_bytes(9, 3, 2, 2) == 2 * 2 * 10 * 3 * 2 * 8
    # 1e12 steps would be 3e4 GiB: refused with the figure, before any allocation (was a MemoryError)
    with pytest.raises(ValueError, match=r"a rollout of 1000000000001 samples x 1 starts x 2 dimensions would take "
                                         r"5.96e\+04 GiB, over the limit of 2 GiB \(max_bytes\)"):
        rollout(decay, [1.0, 1.0], 0.1, 10**12)
    with pytest.raises(ValueError, match="3 samples x 1 starts x 2 dimensions would take"):
        rollout(decay, [1.0, 1.0], 0.1, 2, max_bytes=100)
    with pytest.raises(ValueError, match="max_bytes must be a number > 0"):
        rollout(decay, [1.0, 1.0], 0.1, 2, max_bytes=-1)
    res = rollout(decay, [1.0, 1.0], 0.1, 2, max_bytes=2 * 2 * 3 * 2 * 8)  # exactly at the cap
    assert res.x.shape == (1, 3, 2)
    second = lambda x, v, t: -x - v  # noqa: E731  three arrays for order 2
    with pytest.raises(ValueError, match="would take"):
        rollout(second, [1.0, 1.0], 0.1, 2, order=2, max_bytes=2 * 2 * 3 * 2 * 8)


def test_a_goal_that_does_not_match_the_starts_names_x0():
    with pytest.raises(ValueError, match=r"goal must have shape \(2,\) or \(2, 2\) \(like x0: 2 start\(s\) of 2 dimension\(s\)\)"):
        rollout(decay, [[1.0, 1.0], [0.5, 0.5]], 0.1, 5, goal=[[0.0, 0.0]] * 3)
