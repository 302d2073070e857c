"""Both DMP kinds roll out into one RolloutResult: shapes, goals per start, converged / diverged flags."""

import numpy as np
import pytest

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.estimator import clone
from lfdkit.core.perturbations import Hold, MoveGoal, Push
from lfdkit.core.rollout import RolloutResult
from lfdkit.dmp import DMP, ClosedLoopDMP, final_distance


def _demos(n=4, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    out = []
    for _ in range(n):
        x0 = np.array([rng.uniform(0.8, 1.2), rng.uniform(-0.3, 0.3)])
        out.append(Demonstration(t=t, x=x0[None] * (1 - s[:, None]) + np.c_[np.zeros_like(s), 0.3 * np.sin(np.pi * s)]))
    return DemoSet(tuple(out), dt=0.01)


@pytest.fixture(scope="module")
def models():
    demos = _demos()
    dmp = DMP(n_basis=15, stiffness=25.0).fit(demos)
    cl = ClosedLoopDMP(n_hidden=5, stiffness=25.0, cutoff_hz=None, max_iter=30, rng=0).fit(demos)
    return dmp, cl


def _rollouts(models, **kw):
    dmp, cl = models
    starts = np.array([[1.0, 0.1], [0.9, -0.2], [1.1, 0.0]])
    goals = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, -0.1]])
    return (dmp.rollout(x0=starts, goal=goals, n_steps=400, **kw), cl.rollout(starts, goals, n_steps=400, **kw)), goals


def test_both_kinds_return_a_rollout_result_with_per_start_goals(models):
    (rd, rc), goals = _rollouts(models)
    for res in (rd, rc):
        assert isinstance(res, RolloutResult)
        assert res.x.shape == res.xdot.shape == res.xddot.shape == res.goals.shape == (3, 401, 2)
        assert res.t.shape == (401,) and res.t[1] == pytest.approx(0.01)
        np.testing.assert_array_equal(res.goals, np.broadcast_to(goals[:, None], (3, 401, 2)))
        np.testing.assert_array_equal(res.n_steps_taken, 400)
        assert not res.diverged.any()
        assert res.converged.all()  # 4 s is plenty: every start ends at its goal
        assert np.all(final_distance(res) < 0.01 * models[0].extent_)


def test_converged_is_false_when_stopped_short_and_goal_moves_are_recorded(models):
    dmp, cl = models
    for model, kw in ((dmp, {"x0": np.array([1.0, 0.1])}), (cl, {"x0": np.array([1.0, 0.1])})):
        goal = np.zeros(2)
        short = model.rollout(goal=goal, n_steps=10, **kw)
        assert not short.converged.any() and not short.diverged.any()
        assert short.converged[0] == (final_distance(short)[0] <= 0.01 * model.extent_)
        assert model.rollout(goal=goal, n_steps=10, goal_tol=10.0, **kw).converged.all()
        moved = model.rollout(goal=goal, n_steps=600, perturbations=[MoveGoal(1.0, [0.2, 0.1]), Hold(0.2, 0.1)], **kw)
        k = int(round(1.0 / 0.01))
        np.testing.assert_array_equal(moved.goals[0, :k], 0.0)
        np.testing.assert_array_equal(moved.goals[0, k:], np.broadcast_to([0.2, 0.1], (601 - k, 2)))
        assert moved.converged[0] and np.linalg.norm(moved.final()[0] - [0.2, 0.1]) < 0.01
        with pytest.raises(ValueError, match="a DMP rollout takes Hold and MoveGoal"):
            model.rollout(goal=goal, n_steps=10, perturbations=[Push(0.1, [0.1, 0.0])], **kw)


def test_a_diverging_start_is_frozen_and_flagged(models):
    dmp = clone(models[0]).fit(_demos())
    dmp.weights_ = np.full_like(dmp.weights_, 1e307)  # K f overflows at once
    res = dmp.rollout(x0=np.array([[1.0, 0.1]]), goal=np.zeros(2), n_steps=50)
    assert res.diverged[0] and not res.converged[0]
    k = res.n_steps_taken[0]
    assert k < 50 and np.all(np.isfinite(res.x))
    np.testing.assert_array_equal(res.x[0, k:], np.broadcast_to(res.x[0, k], res.x[0, k:].shape))


def test_constructors_only_store_and_params_round_trip():
    m = DMP(stiffness=-1.0, formulation="nonsense")  # validated in fit, not here
    assert m.get_params()["stiffness"] == -1.0 and "formulation='nonsense'" in repr(m)
    with pytest.raises(ValueError, match="formulation must be one of"):
        m.fit(_demos(1))
    cl = ClosedLoopDMP(n_hidden=0, ridge=3.0)
    assert clone(cl).get_params() == cl.get_params()
    with pytest.raises(ValueError, match="n_hidden"):
        cl.fit(_demos())
    with pytest.raises(TypeError):
        DMP(30)  # keyword-only


def test_objects_set_the_goal_offset_of_both_kinds():
    demos = _demos()
    objects = np.array([[0.05, 0.0]] * len(demos))  # the goal (origin) lies 5 cm left of each object
    dmp = DMP(n_basis=15, stiffness=25.0).fit(demos, objects=objects)
    cl = ClosedLoopDMP(n_hidden=5, stiffness=25.0, cutoff_hz=None, max_iter=5, rng=0).fit(demos, objects=objects)
    np.testing.assert_allclose(dmp.goal_offset_, [-0.05, 0.0], atol=1e-12)
    np.testing.assert_allclose(cl.goal_for(np.array([1.0, 1.0])), [0.95, 1.0], atol=1e-12)
    # only the closed-loop DMP runs as a closed-loop robot policy; a phase-driven DMP is refused
    from lfdkit.robots.arm import policy_for

    with pytest.raises(ValueError, match="not a policy lfdkit can run"):
        policy_for(dmp)
    assert policy_for(cl) is not None
