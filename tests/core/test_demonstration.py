"""Demonstration / DemoSet / TaskFrame: every bad input is refused, the operations do what they say."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit import Demonstration, DemoSet, TaskFrame


def _demo(n=10, d=2, seed=0, **kw) -> Demonstration:
    rng = np.random.default_rng(seed)
    return Demonstration(t=np.arange(n) * 0.1, x=rng.normal(size=(n, d)), **kw)


def _unit_q(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.fixture
def demos() -> DemoSet:
    rng = np.random.default_rng(1)
    pos = [np.cumsum(rng.normal(size=(n, 2)), axis=0) for n in (12, 9, 15)]
    vel = [rng.normal(size=p.shape) for p in pos]
    return DemoSet.from_arrays(pos, dt=0.05, velocities=vel, name="toy", units="mm")


# --- TaskFrame ---------------------------------------------------------------------
def test_task_frame_accepts_fixed_and_moving_frames():
    f = TaskFrame(np.eye(2), [1, 2], "start")
    assert not f.is_moving and f.A.dtype == np.float64 and f.b.tolist() == [1.0, 2.0]
    g = TaskFrame(np.tile(np.eye(3), (5, 1, 1)), np.zeros((5, 3)), "moving")
    assert g.is_moving


@pytest.mark.parametrize(
    "A, b, message",
    [
        (np.eye(2)[0], np.zeros(2), r"A must have shape \(d, d\) or \(N, d, d\)"),
        (np.ones((2, 3)), np.zeros(2), r"A must have shape \(d, d\) or \(N, d, d\)"),
        (np.ones((2, 2, 2, 2)), np.zeros(2), r"A must have shape \(d, d\) or \(N, d, d\)"),
        (np.eye(2), np.zeros(3), r"b must have shape \(2,\) to match A"),
        (np.eye(2), np.zeros((1, 2)), r"b must have shape \(2,\) to match A"),
        (np.tile(np.eye(2), (4, 1, 1)), np.zeros(2), r"b must have shape \(4, 2\) to match A"),
        (np.tile(np.eye(2), (4, 1, 1)), np.zeros((3, 2)), "A has 4 time steps but b has 3"),
        (np.array([[1.0, np.nan], [0, 1]]), np.zeros(2), "A must be finite"),
        (np.eye(2), [0.0, np.inf], "b must be finite"),
        ("abc", np.zeros(2), "A must be a numeric array"),
    ],
)
def test_task_frame_rejects(A, b, message):
    with pytest.raises(ValueError, match=message):
        TaskFrame(A, b, "f")


# --- Demonstration: bad input ------------------------------------------------------
@pytest.mark.parametrize(
    "t, x, message",
    [
        (np.arange(5.0), np.ones((5, 2, 2)), r"x must have shape \(N, D\)"),
        (np.arange(1.0), np.ones((1, 2)), "at least 2 samples, got 1"),
        (np.arange(0.0), np.ones((0, 2)), "at least 2 samples, got 0"),
        (np.arange(0.0), np.ones(0), "at least 2 samples, got 0"),
        (np.arange(5.0), np.ones((5, 0)), "at least one dimension"),
        (0.0, 3.0, r"x must have shape \(N, D\)"),
        (
            np.arange(5.0),
            [[1.0, 2.0]] * 4 + [[np.nan, 0.0]],
            r"x must be finite, got 1 NaN and 0 inf values \(first at index \(4, 0\)\)",
        ),
        (np.arange(5.0), [[1.0, np.inf]] * 5, "x must be finite, got 0 NaN and 5 inf"),
        (np.arange(4.0), np.ones((5, 2)), "t must have 5 time stamps"),
        (np.arange(6.0), np.ones((5, 2)), "t must have 5 time stamps"),
        (np.arange(10.0).reshape(5, 2), np.ones((5, 2)), r"t must have shape \(n,\)"),
        ([0.0, 0.1, 0.1, 0.3, 0.4], np.ones((5, 2)), r"t must be strictly increasing, got t\[1\]=0.1 followed by"),
        ([0.0, 0.2, 0.1, 0.3, 0.4], np.ones((5, 2)), r"t\[1\]=0.2 followed by t\[2\]=0.1"),
        ([0.0, np.nan, 0.2, 0.3, 0.4], np.ones((5, 2)), "t must be finite"),
        (np.arange(5.0), [["a", "b"]] * 5, "x must be a numeric array"),
        (np.arange(5.0), np.ones((5, 2)) * (1 + 1j), "x must be real"),
    ],
)
def test_demonstration_rejects_positions_and_time(t, x, message):
    with pytest.raises(ValueError, match=message):
        Demonstration(t=t, x=x)


@pytest.mark.parametrize("name", ["xdot", "xddot"])
@pytest.mark.parametrize(
    "value, message",
    [
        (np.ones((5, 3)), r"must have shape \(5, 2\) like x, got shape \(5, 3\)"),
        (np.ones((4, 2)), r"must have shape \(5, 2\) like x, got shape \(4, 2\)"),
        (np.ones(5), r"must have shape \(5, 2\) like x, got shape \(5,\)"),
        (np.ones((5, 2, 1)), r"must have shape \(5, 2\) like x"),
        (np.full((5, 2), np.nan), "must be finite, got 10 NaN"),
    ],
)
def test_demonstration_rejects_derivatives(name, value, message):
    with pytest.raises(ValueError, match=f"{name} {message}"):
        Demonstration(t=np.arange(5.0), x=np.ones((5, 2)), **{name: value})


@pytest.mark.parametrize(
    "q, message",
    [
        (np.ones((5, 4)), r"q must hold unit quaternions \(\|q\| = 1 within 1e-06\), got \|q\[0\]\| = 2 \(5 of 5 rows"),
        (np.vstack([_unit_q(4), [[1.0, 2e-3, 0, 0]]]), r"got \|q\[4\]\| = 1\.000002 \(1 of 5 rows are not unit\)"),
        (_unit_q(5)[:, :3], r"q must have shape \(n, 4\)"),
        (_unit_q(4), r"q must have shape \(5, 4\) \(one quaternion per sample\)"),
        (np.vstack([_unit_q(4), [[np.nan, 0, 0, 0]]]), "q must be finite"),
    ],
)
def test_demonstration_rejects_quaternions(q, message):
    with pytest.raises(ValueError, match=message):
        Demonstration(t=np.arange(5.0), x=np.ones((5, 2)), q=q)


def test_quaternions_within_tolerance_are_accepted():
    q = _unit_q(5) * (1 + 5e-7)
    demo = Demonstration(t=np.arange(5.0), x=np.ones((5, 2)), q=q)
    np.testing.assert_array_equal(demo.q, q)


@pytest.mark.parametrize(
    "frames, message",
    [
        ((np.eye(2),), "frames must be TaskFrame objects, got ndarray"),
        (TaskFrame(np.eye(2), np.zeros(2)), "frames must be a sequence of TaskFrame objects, got TaskFrame"),
        (3, "frames must be a sequence of TaskFrame objects, got int"),
        (
            (TaskFrame(np.tile(np.eye(2), (4, 1, 1)), np.zeros((4, 2)), "cone"),),
            "moving frame 'cone' has 4 steps, the demonstration has 5",
        ),
    ],
)
def test_demonstration_rejects_frames(frames, message):
    with pytest.raises(ValueError, match=message):
        Demonstration(t=np.arange(5.0), x=np.ones((5, 2)), frames=frames)


# --- Demonstration: behaviour ------------------------------------------------------
def test_demonstration_cleans_its_input():
    demo = Demonstration(t=[0, 1, 2], x=[1, 2, 3], xdot=[0, 0, 0])  # ints and 1-D
    assert demo.x.shape == (3, 1) and demo.xdot.shape == (3, 1)
    assert demo.x.dtype == demo.t.dtype == np.float64
    assert (demo.n_samples, demo.n_dims, len(demo), demo.duration) == (3, 1, 3, 2.0)


def test_demonstration_is_frozen():
    demo = _demo()
    with pytest.raises(AttributeError):
        demo.x = np.zeros((10, 2))


def test_replace_validates_again():
    demo = _demo()
    moved = demo.replace(x=demo.x + 1.0)
    np.testing.assert_allclose(moved.x, demo.x + 1.0)
    assert moved is not demo
    with pytest.raises(ValueError, match="t must have 10 time stamps"):
        demo.replace(t=np.arange(3.0))


def test_take_slices_every_field_and_moving_frames():
    n = 10
    A = np.tile(np.eye(2), (n, 1, 1)) * np.arange(1, n + 1)[:, None, None]
    moving = TaskFrame(A, np.arange(2 * n).reshape(n, 2), "m")
    fixed = TaskFrame(np.eye(2), np.ones(2), "f")
    demo = _demo(n, xdot=np.arange(2 * n).reshape(n, 2), xddot=-np.ones((n, 2)), q=_unit_q(n), frames=(moving, fixed))
    for index in (slice(2, 8, 3), np.array([0, 4, 9]), np.arange(n) % 2 == 0):
        part = demo.take(index)
        np.testing.assert_array_equal(part.t, demo.t[index])
        np.testing.assert_array_equal(part.x, demo.x[index])
        np.testing.assert_array_equal(part.xdot, demo.xdot[index])
        np.testing.assert_array_equal(part.xddot, demo.xddot[index])
        np.testing.assert_array_equal(part.q, demo.q[index])
        np.testing.assert_array_equal(part.frames[0].A, moving.A[index])
        np.testing.assert_array_equal(part.frames[0].b, moving.b[index])
        assert part.frames[1] is fixed
    with pytest.raises(ValueError, match="strictly increasing"):
        demo.take(np.array([3, 1, 2]))
    with pytest.raises(ValueError, match="at least 2 samples"):
        demo.take(slice(0, 1))


# --- DemoSet: bad input ------------------------------------------------------------
def test_demoset_rejects_bad_members():
    with pytest.raises(ValueError, match="needs at least one demonstration, got 0"):
        DemoSet(())
    with pytest.raises(ValueError, match=r"demos\[1\] must be a Demonstration, got ndarray"):
        DemoSet((_demo(), np.zeros((3, 2))))
    with pytest.raises(ValueError, match="demos must be a sequence of Demonstration objects, got Demonstration"):
        DemoSet(_demo())
    with pytest.raises(ValueError, match=r"same dimension, got dimensions \[2, 3\]"):
        DemoSet((_demo(d=2), _demo(d=3), _demo(d=2)))


@pytest.mark.parametrize("dt", [0.0, -0.1, np.nan, np.inf, "fast"])
def test_demoset_rejects_bad_dt(dt):
    with pytest.raises(ValueError, match="dt must be"):
        DemoSet((_demo(),), dt=dt)


def test_demoset_default_dt_is_the_median_step():
    a = Demonstration(t=[0.0, 0.1, 0.2, 0.3], x=np.zeros((4, 2)))
    b = Demonstration(t=[0.0, 0.1, 0.5], x=np.zeros((3, 2)))
    assert DemoSet((a, b)).dt == pytest.approx(0.1)
    assert isinstance(DemoSet((a,), dt=1).dt, float)


@pytest.mark.parametrize(
    "indices, message",
    [
        ([], "must be in 0..2 and not empty, got \\[\\]"),
        ([0, 3], "must be in 0..2 and not empty, got \\[0, 3\\]"),
        ([-4], "must be in 0..2"),
        ([0.5], "must be integers in 0..2, got \\[0.5\\]"),
        ([1.0], "must be integers"),
        (["1"], "must be integers"),
        ([True, False], "sequence of integers"),
        (np.array([True, False, True]), "sequence of integers"),
        (1, "sequence of integers in 0..2, got 1"),
        ("01", "sequence of integers"),
        ((i for i in [0, 7]), "not empty, got \\[0, 7\\]"),
    ],
)
def test_select_rejects(demos, indices, message):
    with pytest.raises(ValueError, match=message):
        demos.select(indices)


@pytest.mark.parametrize("step", [0, -1, 1.5, np.nan, np.inf, None, "2", True])
def test_subsample_rejects(demos, step):
    with pytest.raises(ValueError, match="subsample step must be an integer >= 1"):
        demos.subsample(step)


def test_subsample_too_coarse_leaves_too_few_samples(demos):
    with pytest.raises(ValueError, match="at least 2 samples"):
        demos.subsample(10)  # the 9-sample demo would keep only 1 sample


def test_stacked_rejects_unknown_and_missing_fields(demos):
    with pytest.raises(ValueError, match="field_name must be one of"):
        demos.stacked("velocity")
    with pytest.raises(ValueError, match="not every demonstration has 'xddot'; derive it first"):
        demos.stacked("xddot")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(positions=[np.zeros((5, 2))], dt=0.0), "dt must be finite and > 0"),
        (dict(positions=[np.zeros((5, 2))], dt=-1.0), "dt must be finite and > 0"),
        (dict(positions=np.zeros((5, 2)), dt=0.1), r"got one 2-D array of shape \(5, 2\); wrap"),
        (
            dict(positions=[np.zeros((5, 2))] * 2, dt=0.1, velocities=[np.zeros((5, 2))]),
            r"one array per demonstration \(2\), got 1",
        ),
        (dict(positions=[np.zeros((5, 2)), np.zeros((5, 3))], dt=0.1), r"same dimension, got dimensions \[2, 3\]"),
        (dict(positions=[np.zeros((5, 2))], dt=0.1, velocities=[np.zeros((4, 2))]), r"xdot must have shape \(5, 2\)"),
        (dict(positions=[np.zeros((1, 2))], dt=0.1), r"positions\[0\] needs at least 2 samples, got 1"),
        (dict(positions=[3.0], dt=0.1), r"positions\[0\] needs at least 2 samples, got 0"),
        (dict(positions=[[[0.0, np.nan], [1.0, 1.0]]], dt=0.1), r"positions\[0\] must be finite"),
        (dict(positions=[], dt=0.1), "needs at least one demonstration"),
    ],
)
def test_from_arrays_rejects(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DemoSet.from_arrays(**kwargs)


# --- DemoSet: behaviour ------------------------------------------------------------
def test_from_arrays_builds_time_and_velocities():
    rng = np.random.default_rng(3)
    pos = [rng.normal(size=(7, 3)), rng.normal(size=(4, 3))]
    vel = [rng.normal(size=(7, 3)), rng.normal(size=(4, 3))]
    ds = DemoSet.from_arrays(pos, dt=0.02, velocities=vel, name="n", units="m")
    assert (len(ds), ds.n_dims, ds.n_samples, ds.dt, ds.name, ds.units) == (2, 3, 11, 0.02, "n", "m")
    np.testing.assert_allclose(ds[1].t, [0.0, 0.02, 0.04, 0.06])
    np.testing.assert_array_equal(ds[0].x, pos[0])
    np.testing.assert_array_equal(ds[1].xdot, vel[1])
    assert ds.has_velocities
    assert not DemoSet.from_arrays(pos, dt=0.02).has_velocities
    stacked3 = DemoSet.from_arrays(np.stack([pos[0], pos[0]]), dt=0.02)  # an (n_demos, N, D) array
    assert len(stacked3) == 2 and stacked3.n_samples == 14


def test_select_keeps_order_and_allows_negative_indices(demos):
    sub = demos.select([2, 0])
    assert [d.n_samples for d in sub] == [15, 12]
    assert sub[0] is demos[2] and sub.name == demos.name and sub.dt == demos.dt
    assert demos.select(np.array([-1]))[0] is demos[2]
    assert [d.n_samples for d in demos.select(range(3))] == [12, 9, 15]


def test_subsample_keeps_first_sample_and_scales_dt(demos):
    sub = demos.subsample(3)
    assert sub.dt == pytest.approx(3 * demos.dt)
    for full, part in zip(demos, sub):
        np.testing.assert_array_equal(part.x, full.x[::3])
        np.testing.assert_array_equal(part.xdot, full.xdot[::3])
        np.testing.assert_allclose(part.t, full.t[::3])
    assert demos.subsample(1).n_samples == demos.n_samples
    assert demos.subsample(np.int64(2)).n_samples == 6 + 5 + 8


def test_stacked_and_attractor(demos):
    X = demos.stacked("x")
    V = demos.stacked("xdot")
    assert X.shape == V.shape == (36, 2)
    np.testing.assert_array_equal(X[12:21], demos[1].x)
    np.testing.assert_array_equal(demos.stacked("t")[:12], demos[0].t)
    ends = np.array([d.x[-1] for d in demos])
    np.testing.assert_allclose(demos.attractor(), ends.mean(axis=0))
    assert demos.end_spread() == pytest.approx(np.linalg.norm(ends - ends.mean(axis=0), axis=1).max())


def test_map_and_sequence_protocol(demos):
    shifted = demos.map(lambda d, s: d.replace(x=d.x - s), 2.0)
    for a, b in zip(demos, shifted):
        np.testing.assert_allclose(b.x, a.x - 2.0)
    assert len(list(iter(demos))) == len(demos) == 3
    np.testing.assert_allclose(shifted.attractor(), demos.attractor() - 2.0)
