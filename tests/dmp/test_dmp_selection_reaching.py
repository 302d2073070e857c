"""Algorithm 1 (K, D) on synthetic spring-damper data; the synthetic reaching generator."""

import numpy as np
import pytest

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.datasets.reaching import (
    START_REGION, minimum_jerk_via, reaching_test_set, reaching_training_set, training_starts,
)
from lfdkit.dmp import select_stiffness


def _spring_damper_demos(K0, starts, T=2.0, dt=0.005):
    w = np.sqrt(K0)
    t = np.arange(int(T / dt) + 1) * dt
    demos = []
    for x0 in starts:
        e = (1 + w * t) * np.exp(-w * t)  # critically damped from rest, goal 0
        v = -(w**2) * t * np.exp(-w * t)
        demos.append(Demonstration(t=t, x=np.outer(e, x0), xdot=np.outer(v, x0)))
    return DemoSet(tuple(demos), dt=dt)


@pytest.mark.parametrize("K0", [10.0, 26.0])
def test_algorithm1_finds_the_generating_stiffness(K0):
    demos = _spring_damper_demos(K0, [np.array([0.3, -0.2]), np.array([-0.1, 0.4]), np.array([0.2, 0.2])])
    sel = select_stiffness(demos, cutoff_hz=None, goals=np.zeros((3, 2)))
    assert sel.stiffness == K0
    assert sel.damping == pytest.approx(2 * np.sqrt(K0))
    assert sel.stiffness_values.shape == sel.work.shape == (30,)
    assert sel.work.min() < 0.05 * np.median(sel.work)


def test_minimum_jerk_via_point_properties():
    t = np.linspace(0, 1.2, 1201)
    p0, via, g = np.array([0.3, 0.1, 0.4]), np.array([0.1, 0.2, 0.1]), np.zeros(3)
    x = minimum_jerk_via(p0, via, g, 0.55, 1.2, t)
    np.testing.assert_allclose(x[0], p0, atol=1e-12)
    np.testing.assert_allclose(x[-1], g, atol=1e-12)
    np.testing.assert_allclose(x[550], via, atol=1e-12)
    v = np.gradient(x, t, axis=0)
    assert np.max(np.abs(v[0])) < 1e-3 and np.max(np.abs(v[-1])) < 1e-3
    jerk = np.gradient(np.gradient(v, t, axis=0), t, axis=0)
    assert np.max(np.abs(np.diff(jerk[540:560], axis=0))) < 0.5  # no jump at the via point (C4)


def test_reaching_sets_follow_the_protocol():
    tr = reaching_training_set("R", n_repeats=5, rng=0)
    assert len(tr) == 135 and tr.units == "m" and tr.dt == 0.01 and tr.meta["synthetic"]
    assert training_starts().shape == (27, 3)
    durations = np.array([d.duration for d in tr])
    assert durations.min() >= 1.0 - 1e-9 and durations.max() <= 1.4 + 1e-9
    te = reaching_test_set("L", n=50, rng=1)
    starts = np.stack([d.x[0] for d in te])
    assert len(te) == 50
    assert np.all(starts >= START_REGION[:, 0] - 0.01) and np.all(starts <= START_REGION[:, 1] + 0.01)
    # the styles differ: R passes right of the object, L left
    mid_r = np.mean([d.x[len(d.x) * 3 // 4, 0] for d in reaching_training_set("R", n_repeats=1)])
    mid_l = np.mean([d.x[len(d.x) * 3 // 4, 0] for d in reaching_training_set("L", n_repeats=1)])
    assert mid_r > 0.05 and mid_l < -0.05
    with pytest.raises(ValueError, match="unknown reaching action"):
        reaching_training_set("X")
