"""Tests of lfdkit.core.preprocessing: each step on a signal with a known answer."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from lfdkit.core import preprocessing as pp
from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame


def _set(*demos: Demonstration) -> DemoSet:
    return DemoSet(tuple(demos), name="test", units="m")


def _curve(n=200, dt=0.01, seed=0, d=2) -> Demonstration:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    x = np.cumsum(rng.normal(size=(n, d)), axis=0) * 0.01 + rng.normal(size=d)
    return Demonstration(t=t, x=x)


# --- shift, scale ---------------------------------------------------------------------------


def test_shift_to_origin_ends_at_zero_and_keeps_input():
    ds = pp.differentiate(_set(_curve(seed=0), _curve(seed=1)))
    x_before = ds[0].x.copy()
    out = pp.shift_to_origin(ds)
    for d_in, d_out in zip(ds, out):
        assert np.allclose(d_out.x[-1], 0.0)
        assert np.allclose(d_out.x, d_in.x - d_in.x[-1])
        assert np.array_equal(d_out.xdot, d_in.xdot)
    assert np.array_equal(ds[0].x, x_before)  # input untouched
    assert np.allclose(out.meta["origin_offsets"], [d.x[-1] for d in ds])
    assert np.allclose(out.attractor(), 0.0)
    assert out.meta["preprocessing"][-1] == "shift_to_origin()"


def test_shift_moves_task_frames_of_the_position_dimension():
    demo = _curve()
    frame = TaskFrame(np.eye(2), np.array([1.0, 2.0]), "goal")
    out = pp.shift_to_origin(_set(demo.replace(frames=(frame,))))
    assert np.allclose(out[0].frames[0].b, frame.b - demo.x[-1])
    bad = TaskFrame(np.eye(3), np.zeros(3), "txy")
    with pytest.raises(ValueError, match="cannot move task frame 'txy' of dimension 3"):
        pp.shift_to_origin(_set(demo.replace(frames=(bad,))))


def test_scale():
    ds = pp.differentiate(_set(_curve()))
    out = pp.scale(ds, 5.0)
    assert np.allclose(out[0].x, 5.0 * ds[0].x)
    assert np.allclose(out[0].xdot, 5.0 * ds[0].xdot)
    assert np.allclose(out[0].xddot, 5.0 * ds[0].xddot)
    out = pp.scale(ds, [1.0, -2.0])
    assert np.allclose(out[0].x, ds[0].x * [1.0, -2.0])
    with pytest.raises(ValueError, match="factor must be non-zero"):
        pp.scale(ds, 0.0)
    with pytest.raises(ValueError, match=r"factor must be a number or have shape \(2,\)"):
        pp.scale(ds, [1.0, 2.0, 3.0])


# --- moving average, derivatives ----------------------------------------------------------------


def test_moving_average_keeps_a_linear_ramp_and_its_ends():
    t = np.arange(100) * 0.01
    x = np.column_stack([3.0 * t + 1.0, -t])
    out = pp.moving_average(_set(Demonstration(t=t, x=x, xdot=np.ones_like(x))), window_s=0.15)
    assert np.allclose(out[0].x, x, atol=1e-12)  # symmetric windows: a ramp is a fixed point
    assert out[0].xdot is None and out[0].xddot is None  # stale derivatives dropped


def test_moving_average_window_in_seconds():
    # alternating 0/1 at 100 Hz; a 0.03 s window holds 3 samples: interior means 1/3 or 2/3
    t = np.arange(40) * 0.01
    x = (np.arange(40) % 2).astype(float)[:, None]
    out = pp.moving_average(_set(Demonstration(t=t, x=x)), window_s=0.03)[0].x[:, 0]
    assert np.allclose(out[1:-1], np.where(x[1:-1, 0] == 1, 1 / 3, 2 / 3))
    assert out[0] == x[0, 0] and out[-1] == x[-1, 0]  # window shrinks to one sample at the ends
    # 150 ms at 100 Hz is a 15-sample window: a unit impulse is spread to 1/15 over 15 samples
    imp = np.zeros((60, 1))
    imp[30] = 1.0
    sm = pp.moving_average(_set(Demonstration(t=np.arange(60) * 0.01, x=imp)))[0].x[:, 0]
    assert np.count_nonzero(sm > 1e-15) == 15
    assert np.allclose(sm[23:38], 1 / 15)
    with pytest.raises(ValueError, match="window_s must be finite and > 0"):
        pp.moving_average(_set(_curve()), window_s=0.0)


def test_differentiate_is_exact_on_quadratics_with_uneven_time_steps():
    t = np.cumsum(np.random.default_rng(5).uniform(0.005, 0.02, size=80))
    x = np.column_stack([t**2, 3.0 * t - 0.5 * t**2])
    out = pp.differentiate(_set(Demonstration(t=t, x=x)))[0]
    assert np.allclose(out.xdot, np.column_stack([2 * t, 3.0 - t]), atol=1e-9)
    assert np.allclose(out.xddot, np.tile([2.0, -1.0], (80, 1)), atol=1e-6)
    assert pp.differentiate(_set(Demonstration(t=t, x=x)), accelerations=False)[0].xddot is None


# --- low-pass filter ------------------------------------------------------------------------


def _sine_demo(f_keep=2.0, f_drop=40.0, n=1000, dt=0.001):
    t = np.arange(n) * dt
    v_keep = np.sin(2 * np.pi * f_keep * t)
    v = v_keep + 0.5 * np.sin(2 * np.pi * f_drop * t)
    x = np.zeros((n, 1))  # positions are re-derived, their values only fix x[0]
    return Demonstration(t=t, x=x, xdot=v[:, None]), v_keep


def test_lowpass_keeps_2hz_and_removes_40hz():
    demo, v_keep = _sine_demo()
    ds = _set(demo)
    out = pp.lowpass_velocity(ds, cutoff_hz=10.0)[0]
    assert np.allclose(out.xdot[:, 0], v_keep, atol=1e-10)
    # positions: x0 + integral of the 2 Hz sine (trapezoid rule, dt = 1 ms)
    w = 2 * np.pi * 2.0
    assert np.allclose(out.x[:, 0], (1 - np.cos(w * demo.t)) / w, atol=1e-5)
    assert np.allclose(out.xddot[:, 0], w * np.cos(w * demo.t), atol=5e-3 * w)
    assert np.array_equal(ds[0].xdot[:, 0], demo.xdot[:, 0])  # the unfiltered set is unchanged
    # a cut-off above the Nyquist frequency removes nothing
    same = pp.lowpass_velocity(ds, cutoff_hz=1e4)[0]
    assert np.allclose(same.xdot, demo.xdot, atol=1e-12)


def test_lowpass_reflect_mode_rings_less_on_non_periodic_velocity():
    t = np.arange(500) * 0.002
    v = (1.0 + t)[:, None]  # smooth, but its ends do not meet when wrapped
    ds = _set(Demonstration(t=t, x=np.zeros((500, 1)), xdot=v))
    err_periodic = np.abs(pp.lowpass_velocity(ds, 10.0)[0].xdot - v).max()
    err_reflect = np.abs(pp.lowpass_velocity(ds, 10.0, mode="reflect")[0].xdot - v).max()
    assert err_reflect < 0.5 * err_periodic


def test_lowpass_errors():
    demo, _ = _sine_demo()
    with pytest.raises(ValueError, match="needs velocities.*differentiate"):
        pp.lowpass_velocity(_set(demo.replace(xdot=None)))
    uneven = demo.replace(t=demo.t + 0.0005 * (np.arange(demo.n_samples) % 2))
    with pytest.raises(ValueError, match="uniformly sampled"):
        pp.lowpass_velocity(_set(uneven))
    with pytest.raises(ValueError, match="cutoff_hz must be finite and > 0"):
        pp.lowpass_velocity(_set(demo), cutoff_hz=-1.0)
    with pytest.raises(ValueError, match="mode must be 'periodic' or 'reflect'"):
        pp.lowpass_velocity(_set(demo), mode="wrap")


# --- truncation, downsampling ------------------------------------------------------------------


def _speed_profile_demo():
    """Speeds: 10 x 0, 5 x 0.05, 30 x 1.0, 10 x 0.05, 5 x 0.005, 10 x 0 (along x)."""
    speed = np.concatenate([np.zeros(10), np.full(5, 0.05), np.ones(30), np.full(10, 0.05),
                            np.full(5, 0.005), np.zeros(10)])
    n = speed.size
    t = np.arange(n) * 0.01
    v = np.column_stack([speed, np.zeros(n)])
    return Demonstration(t=t, x=np.column_stack([np.cumsum(speed) * 0.01, np.zeros(n)]), xdot=v)


def test_truncate_motionless_thresholds():
    demo = _speed_profile_demo()
    out = pp.truncate_motionless(_set(demo), start_speed=0.1, end_speed=0.01)[0]
    # first speed > 0.1 at sample 15; last speed > 0.01 at sample 54
    assert out.n_samples == 40
    assert np.array_equal(out.t, demo.t[15:55])
    # the METU 2010 thresholds, 0.05 both ways (strictly above): keeps only the 1.0 part
    out = pp.truncate_motionless(_set(demo), start_speed=0.04, end_speed=0.05)[0]
    assert np.array_equal(out.t, demo.t[10:45])


def test_truncate_motionless_errors():
    demo = _speed_profile_demo()
    with pytest.raises(ValueError, match="needs velocities.*differentiate"):
        pp.truncate_motionless(_set(demo.replace(xdot=None)))
    with pytest.raises(ValueError, match=r"demo 1: the speed never exceeds start_speed=0\.6"):
        pp.truncate_motionless(_set(demo, demo.replace(xdot=demo.xdot * 0.5)), start_speed=0.6)
    one_peak = demo.replace(xdot=np.where(np.arange(demo.n_samples)[:, None] == 20, 1.0, 0.0) * [1.0, 0.0])
    with pytest.raises(ValueError, match="only 1 samples would remain.*at least 2"):
        pp.truncate_motionless(_set(one_peak), start_speed=0.5, end_speed=0.5)
    with pytest.raises(ValueError, match="start_speed must be finite and >= 0"):
        pp.truncate_motionless(_set(demo), start_speed=-0.1)


def test_downsample_counts_and_keeps_the_last_point():
    ds = _set(_curve(n=1000), _curve(n=1001, seed=2), _curve(n=150, seed=3))
    out = pp.downsample(ds, n_points=300)
    assert [d.n_samples for d in out] == [334, 335, 150]  # stride 3 (+ the last sample), whole
    assert np.array_equal(out[0].x, ds[0].x[::3])  # 999 = 3 * 333 is hit
    assert np.array_equal(out[1].x[:-1], ds[1].x[::3]) and np.array_equal(out[1].x[-1], ds[1].x[-1])
    assert np.array_equal(out[2].x, ds[2].x)
    assert out.dt == pytest.approx(0.03)
    assert pp.downsample(ds, n_points=300, keep_last=False)[1].n_samples == 334
    assert pp.downsample(ds, n_points=100)[0].n_samples == 101  # stride 10, 999 not hit -> +1
    with pytest.raises(ValueError, match="n_points must be an integer >= 2"):
        pp.downsample(ds, n_points=1)


def test_drop_near_attractor_truncate_and_inside():
    s = np.linspace(1.0, 0.0, 101)
    line = Demonstration(t=np.arange(101) * 0.01, x=np.column_stack([s, np.zeros(101)]))
    ds = pp.shift_to_origin(_set(line, line))
    out = pp.drop_near_attractor(ds, radius=0.25, demo_indices=[1])
    assert out[0].n_samples == 101  # not chosen
    assert np.all(np.linalg.norm(out[1].x, axis=1) > 0.25)
    assert out[1].n_samples == 75  # 1.00 .. 0.26
    assert np.allclose(out.meta["attractor"], 0.0)
    # a path that dips into the ball and leaves again: "truncate" stops at the dip, "inside" skips it
    way = np.array([[1.0, 0.0], [0.1, 0.0], [0.0, 1.0], [0.0, 0.0]])
    u = np.linspace(0, 3, 101)
    x = np.column_stack([np.interp(u, [0, 1, 2, 3], way[:, k]) for k in range(2)])
    dip = _set(Demonstration(t=np.arange(101) * 0.01, x=x))
    r = 0.3
    inside = np.linalg.norm(x, axis=1) <= r
    first_in = int(np.argmax(inside))
    trunc = pp.drop_near_attractor(dip, radius=r)[0]
    assert trunc.n_samples == first_in
    kept = pp.drop_near_attractor(dip, radius=r, mode="inside")[0]
    assert kept.n_samples == int((~inside).sum()) > first_in
    with pytest.raises(ValueError, match="demo 0 would keep 0 samples"):
        pp.drop_near_attractor(ds, radius=5.0)
    with pytest.raises(ValueError, match=r"demo_indices must be integers in 0\.\.1"):
        pp.drop_near_attractor(ds, radius=0.1, demo_indices=[2])


# --- DTW alignment --------------------------------------------------------------------------


def test_dtw_align_recovers_a_time_warped_copy():
    rng = np.random.default_rng(7)
    ref = Demonstration(t=np.arange(50) * 0.02, x=np.cumsum(rng.normal(size=(50, 2)), axis=0))
    reps = rng.integers(1, 4, size=50)
    idx = np.repeat(np.arange(50), reps)
    warped = Demonstration(t=np.arange(idx.size) * 0.01, x=ref.x[idx])
    out = pp.dtw_align(_set(ref, warped), reference=0)
    assert [d.n_samples for d in out] == [50, 50]
    assert np.array_equal(out[1].t, ref.t)
    assert np.array_equal(out[1].x, ref.x)
    assert np.array_equal(out[0].x, ref.x)
    assert out.meta["dtw_reference"] == 0


def test_dtw_align_smooth_warp_and_medoid():
    s = np.linspace(0, 1, 120)
    f = lambda u: np.column_stack([np.cos(2 * u), np.sin(3 * u)])  # noqa: E731
    ref = Demonstration(t=s * 1.2, x=f(s))
    slow = Demonstration(t=np.linspace(0, 2, 200), x=f(np.linspace(0, 1, 200) ** 2))
    out = pp.dtw_align(_set(slow, ref), reference=1)
    step = np.abs(np.diff(ref.x, axis=0)).max()
    assert np.abs(out[0].x - ref.x).max() < 2 * step
    assert out[0].xdot is None
    # medoid: three parallel copies, the middle one is closest to the others
    base = _curve(n=40)
    three = _set(*(base.replace(x=base.x + [0.0, k]) for k in (0.0, 5.0, 1.0)))
    assert pp.dtw_align(three, reference="medoid").meta["dtw_reference"] == 2
    with pytest.raises(ValueError, match="reference must be a demo index in 0..2 or 'medoid'"):
        pp.dtw_align(three, reference=3)
    with pytest.raises(ValueError, match="reference must be a demo index or 'medoid'"):
        pp.dtw_align(three, reference="mean")


# --- pipeline -------------------------------------------------------------------------------


def test_pipeline_equals_the_steps_in_order():
    ds = _set(_curve(n=500, seed=0), _curve(n=400, seed=1))
    steps = [
        pp.shift_to_origin,
        partial(pp.moving_average, window_s=0.05),
        pp.differentiate,
        partial(pp.downsample, n_points=100),
    ]
    prep = pp.Pipeline(steps)
    out = prep(ds)
    manual = ds
    for s in steps:
        manual = s(manual)
    for a, b in zip(out, manual):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.xdot, b.xdot)
    assert len(out.meta["preprocessing"]) == 4
    assert repr(prep) == (
        "Pipeline([shift_to_origin, moving_average(window_s=0.05), differentiate, downsample(n_points=100)])"
    )
    assert len(prep + pp.Pipeline([pp.differentiate])) == 5


def test_pipeline_errors():
    with pytest.raises(ValueError, match="pipeline step 1 must be callable"):
        pp.Pipeline([pp.differentiate, 3])
    with pytest.raises(ValueError, match=r"pipeline step 0 \(<lambda>\) must return a DemoSet, got list"):
        pp.Pipeline([lambda d: list(d)])(_set(_curve()))
    with pytest.raises(ValueError, match="Pipeline expects a DemoSet, got ndarray"):
        pp.Pipeline([])(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="differentiate expects a DemoSet"):
        pp.differentiate(_curve())
