"""Closed-loop DMP: its defaults are relative to the data (units do not matter), and the goal fade
covers the spread of the demonstrated goals."""

import numpy as np
import pytest

from lfdkit.core.demonstration import DemoSet
from lfdkit.datasets import load_lasa
from lfdkit.dmp import ClosedLoopDMP


def _scaled(demos: DemoSet, s: float) -> DemoSet:
    return DemoSet.from_arrays([d.x * s for d in demos], dt=demos.dt, velocities=[d.xdot * s for d in demos])


def test_metres_and_millimetres_give_the_same_model():
    lasa = load_lasa("Angle").select([0, 1, 2, 3]).subsample(2)  # millimetres
    mm, m = _scaled(lasa, 1.0), _scaled(lasa, 1e-3)
    a, b = ClosedLoopDMP(rng=0).fit(mm), ClosedLoopDMP(rng=0).fit(m)
    assert a.stiffness_[0] == b.stiffness_[0]
    x0 = np.stack([d.x[0] for d in mm])
    g = np.stack([d.x[-1] for d in mm])
    ra, rb = a.rollout(x0, g), b.rollout(x0 * 1e-3, g * 1e-3)
    np.testing.assert_allclose(rb.x * 1e3, ra.x, atol=1e-6 * a.extent_)
    np.testing.assert_array_equal(ra.converged, rb.converged)
    fa = np.linalg.norm(ra.x[:, -1] - g, axis=1)
    fb = np.linalg.norm(rb.x[:, -1] - g * 1e-3, axis=1)
    np.testing.assert_allclose(fb * 1e3, fa, rtol=1e-6, atol=1e-9 * a.extent_)
    assert np.isclose(b.extent_ * 1e3, a.extent_) and np.isclose(b.speed_scale_ * 1e3, a.speed_scale_)


def test_fade_radius_is_at_least_the_goal_spread():
    demos = load_lasa("Angle").select([0, 1, 2, 3]).subsample(2)
    m = ClosedLoopDMP(rng=0, max_iter=5).fit(demos)
    assert m.goal_spread_ < 0.01 * m.extent_  # LASA demonstrations share their goal: the fade is goal_fade's
    assert m._shaping()[0] == pytest.approx(0.1 * m.extent_)
    rng = np.random.default_rng(0)
    shifted = DemoSet.from_arrays([d.x + rng.normal(0, 0.3 * m.extent_, 2) for d in demos], dt=demos.dt,
                                  velocities=[d.xdot for d in demos])
    s = ClosedLoopDMP(rng=0, max_iter=5).fit(shifted)
    ends = np.stack([d.x[-1] for d in shifted])
    assert s.goal_spread_ == pytest.approx(np.linalg.norm(ends - ends.mean(axis=0), axis=1).max())
    assert s._shaping()[0] == pytest.approx(max(0.1 * s.extent_, s.goal_spread_))
    params, arrays = s.to_dict()
    assert ClosedLoopDMP.from_dict(params, arrays).goal_spread_ == s.goal_spread_


def test_reaches_the_common_goal_of_spread_out_demonstrations():
    from lfdkit.datasets import load_dataset
    from lfdkit.datasets.dsopt import find_shared_dsopt

    path = find_shared_dsopt("3D-cube-pick.mat")
    if path is None:
        pytest.skip("the ds-opt recordings are not on this machine")
    demos = load_dataset(f"dsopt:{path}")
    model = ClosedLoopDMP(rng=0).fit(demos)
    goal = demos.attractor()
    x0 = np.stack([d.x[0] for d in demos])
    n = int(np.ceil(3 * max(d.duration for d in demos) / demos.dt))
    res = model.rollout(x0, np.repeat(goal[None], len(demos), axis=0), dt=demos.dt, n_steps=n)
    X = demos.stacked("x")
    assert np.all(np.linalg.norm(res.x[:, -1] - goal, axis=1) < 0.01 * (X.max(axis=0) - X.min(axis=0)).max())
