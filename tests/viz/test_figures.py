"""Figures: the expected artists are drawn, errors are clear, files are written."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse

from lfdkit import DemoSet
from lfdkit.viz import (
    ellipse_geometry,
    new_figure,
    plot_demos,
    plot_ds_summary,
    plot_gmm_ellipses,
    plot_rollouts,
    plot_streamlines,
    plot_time_series,
    save_figure,
)


def _demoset(d=2, n_demos=3, n=40, seed=0, units="mm") -> DemoSet:
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)[:, None]
    pos = [(1.0 - s) ** 2 * rng.uniform(1.0, 5.0, size=d) for _ in range(n_demos)]
    return DemoSet.from_arrays(pos, dt=0.01, name="toy", units=units)


def _sink(X):
    """xdot = -x: a linear stable system with its attractor at 0."""
    return -np.asarray(X)


def _labelled_lines(ax, label):
    return [ln for ln in ax.get_lines() if ln.get_label() == label]


# --- plot_demos ------------------------------------------------------------------
def test_plot_demos_2d():
    ds = _demoset()
    fig = plot_demos(ds)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert len(ax.get_lines()) == len(ds) + 2  # paths, start markers, attractor
    np.testing.assert_array_equal(ax.get_lines()[1].get_xydata(), ds[1].x)
    (starts,) = _labelled_lines(ax, "starts")
    np.testing.assert_allclose(starts.get_xydata(), [d.x[0] for d in ds])
    (star,) = _labelled_lines(ax, "attractor")
    assert star.get_marker() == "*"
    np.testing.assert_allclose(star.get_xydata()[0], ds.attractor())
    assert ax.get_title() == "toy (mm)" and ax.get_xlabel() == "x1 [mm]"


def test_plot_demos_3d():
    ds = _demoset(d=3)
    fig = plot_demos(ds)
    ax = fig.axes[0]
    assert ax.name == "3d" and ax.get_zlabel() == "x3 [mm]"
    assert len(ax.get_lines()) == len(ds) + 2


@pytest.mark.parametrize("d", [1, 5])
def test_plot_demos_other_dimensions_plot_each_dimension_over_time(d):
    ds = _demoset(d=d, n_demos=2)
    fig = plot_demos(ds)
    assert len(fig.axes) == d
    for k, ax in enumerate(fig.axes):
        assert len(ax.get_lines()) == len(ds) + 2
        np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(), ds[0].t)
        np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), ds[0].x[:, k])
    assert fig.axes[-1].get_xlabel() == "t [s]"


def test_plot_demos_into_a_given_axes():
    fig = new_figure()
    ax = fig.add_subplot()
    ax.set_title("mine")
    assert plot_demos(_demoset(), ax=ax) is fig
    assert ax.get_title() == "mine"  # a user's title is kept
    with pytest.raises(ValueError, match="needs an axes made with projection='3d'"):
        plot_demos(_demoset(d=3), ax=ax)
    ax3 = fig.add_subplot(projection="3d")
    with pytest.raises(ValueError, match="2-D data needs a 2-D axes"):
        plot_demos(_demoset(), ax=ax3)
    with pytest.raises(ValueError, match="needs a DemoSet"):
        plot_demos(np.zeros((5, 2)))


# --- plot_streamlines ------------------------------------------------------------
def test_streamlines_follow_the_field_and_are_coloured_by_speed():
    fig = plot_streamlines(_sink, ((-2.0, 2.0), (-1.0, 3.0)), resolution=30, density=0.8)
    ax = fig.axes[0]
    (lines,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    segs = lines.get_segments()
    assert len(segs) > 50
    starts = np.array([s[0] for s in segs])
    steps = np.array([s[-1] - s[0] for s in segs])
    moving = np.linalg.norm(steps, axis=1) > 1e-9  # streamplot also emits a few zero-length pieces
    starts, steps = starts[moving], steps[moving]
    # each little segment points along -x (the flow of xdot = -x)
    cos = np.sum(steps * -starts, axis=1) / (np.linalg.norm(steps, axis=1) * np.linalg.norm(starts, axis=1) + 1e-12)
    assert np.mean(cos > 0.9) > 0.95
    speed = np.asarray(lines.get_array())
    assert speed.min() >= 0 and speed.max() <= np.hypot(2.0, 3.0) + 1e-9
    assert len(fig.axes) == 2  # the speed colour bar
    assert ax.get_xlim() == (-2.0, 2.0) and ax.get_ylim() == (-1.0, 3.0)


def test_streamlines_bounds_from_a_demoset_and_a_model():
    ds = _demoset()
    model = SimpleNamespace(n_dims_=2, velocity=_sink)
    fig = plot_streamlines(model, ds, margin=0.1, resolution=20, colorbar=False)
    ax = fig.axes[0]
    X = ds.stacked("x")
    span = X.max(0) - X.min(0)
    np.testing.assert_allclose(ax.get_xlim(), [X[:, 0].min() - 0.1 * span[0], X[:, 0].max() + 0.1 * span[0]])
    np.testing.assert_allclose(ax.get_ylim(), [X[:, 1].min() - 0.1 * span[1], X[:, 1].max() + 0.1 * span[1]])
    assert len(fig.axes) == 1 and ax.get_xlabel() == "x1 [mm]"


def test_streamlines_refuse_non_2d_systems():
    with pytest.raises(ValueError, match="plot_streamlines needs 2-D data .D = 2., got a DemoSet with D = 3"):
        plot_streamlines(_sink, _demoset(d=3))
    with pytest.raises(ValueError, match="needs a 2-D system .D = 2., got a model with D = 3"):
        plot_streamlines(SimpleNamespace(n_dims_=3, velocity=_sink), ((0, 1), (0, 1)))
    with pytest.raises(ValueError, match=r"must return shape \(400, 2\), got \(400, 3\)"):
        plot_streamlines(lambda X: np.zeros((len(X), 3)), ((0, 1), (0, 1)), resolution=20)
    with pytest.raises(ValueError, match="non-finite velocities"):
        plot_streamlines(lambda X: np.full(np.shape(X), np.nan), ((0, 1), (0, 1)), resolution=5)
    with pytest.raises(ValueError, match=r"bounds must have shape \(2, 2\)"):
        plot_streamlines(_sink, ((0, 1, 2), (0, 1, 2)))
    with pytest.raises(ValueError, match="min < max"):
        plot_streamlines(_sink, ((1, 0), (0, 1)))
    with pytest.raises(ValueError, match="velocity_fn must be callable"):
        plot_streamlines(42, ((0, 1), (0, 1)))


# --- plot_gmm_ellipses -----------------------------------------------------------
def _rotated_cov(rng, d=2):
    A = rng.normal(size=(d, d))
    return A @ A.T + 0.1 * np.eye(d)


def test_ellipses_lie_on_the_mahalanobis_contours():
    rng = np.random.default_rng(4)
    means = rng.normal(size=(3, 2))
    covs = np.stack([_rotated_cov(rng) for _ in range(3)])
    fig = plot_gmm_ellipses(means, covs, n_std=(1, 2))
    ax = fig.axes[0]
    ellipses = [p for p in ax.patches if isinstance(p, Ellipse)]
    assert len(ellipses) == 6
    for k in range(3):
        for r, e in zip((2.0, 1.0), ellipses[2 * k : 2 * k + 2]):  # outer first
            theta = np.linspace(0.0, 2.0 * np.pi, 64)
            pts = e.get_patch_transform().transform(np.column_stack([np.cos(theta), np.sin(theta)]))
            u = pts - means[k]
            m2 = np.einsum("ni,ij,nj->n", u, np.linalg.inv(covs[k]), u)
            np.testing.assert_allclose(np.sqrt(m2), r, rtol=1e-6)
    (centres,) = _labelled_lines(ax, "GMM centres")
    np.testing.assert_allclose(centres.get_xydata(), means)


def test_ellipse_geometry_closed_form():
    w, h, ang = ellipse_geometry(np.diag([4.0, 1.0]), 2.0)
    assert (w, h) == (8.0, 4.0) and abs(ang) % 180 == pytest.approx(0.0)
    w, h, ang = ellipse_geometry(np.diag([1.0, 9.0]), 1.0)
    assert (w, h) == (6.0, 2.0) and abs(ang) % 180 == pytest.approx(90.0)


def test_ellipses_of_a_joint_gmm_use_the_marginal():
    rng = np.random.default_rng(5)
    covs = np.stack([_rotated_cov(rng, 4) for _ in range(2)])
    means = rng.normal(size=(2, 4))
    params = SimpleNamespace(means=means, covs=covs)
    gmm = SimpleNamespace(params_=params)
    for fig in (plot_gmm_ellipses(params, n_std=1), plot_gmm_ellipses(gmm, n_std=1, dims=(2, 3))):
        assert len([p for p in fig.axes[0].patches if isinstance(p, Ellipse)]) == 2
    e = plot_gmm_ellipses(means, covs, dims=(2, 3), n_std=1).axes[0].patches[0]
    w, h, _ = ellipse_geometry(covs[0][np.ix_([2, 3], [2, 3])], 1.0)
    assert (e.width, e.height) == pytest.approx((w, h))
    np.testing.assert_allclose(e.center, means[0, 2:])


def test_ellipses_reject_bad_input():
    covs = np.stack([np.eye(2)] * 2)
    means = np.zeros((2, 2))
    with pytest.raises(ValueError, match=r"covs must have shape \(2, 2, 2\)"):
        plot_gmm_ellipses(means, np.eye(2))
    with pytest.raises(ValueError, match="positive semi-definite, covs\\[1\\]"):
        plot_gmm_ellipses(means, np.stack([np.eye(2), np.diag([1.0, -1.0])]))
    with pytest.raises(ValueError, match="symmetric"):
        plot_gmm_ellipses(means, np.stack([np.eye(2), [[1.0, 0.5], [0.0, 1.0]]]))
    with pytest.raises(ValueError, match="two different indices in 0..1"):
        plot_gmm_ellipses(means, covs, dims=(0, 2))
    with pytest.raises(ValueError, match="two different indices"):
        plot_gmm_ellipses(means, covs, dims=(1, 1))
    with pytest.raises(ValueError, match="n_std must be positive"):
        plot_gmm_ellipses(means, covs, n_std=(1, -2))
    with pytest.raises(ValueError, match="gmm must be GMMParams"):
        plot_gmm_ellipses("gmm")


# --- plot_rollouts ---------------------------------------------------------------
def test_rollouts_over_demos():
    ds = _demoset()
    trajs = [d.x[::2] + 0.1 for d in ds]
    fig = plot_rollouts(trajs, ds)
    ax = fig.axes[0]
    assert len(_labelled_lines(ax, "rollouts")) == 1  # labelled once
    red = [ln for ln in ax.get_lines() if ln.get_color() == "tab:red"]
    assert len(red) == len(trajs)
    np.testing.assert_array_equal(red[2].get_xydata(), trajs[2])
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == len(ds)
    (starts,) = _labelled_lines(ax, "rollout starts")
    np.testing.assert_allclose(starts.get_xydata(), [t[0] for t in trajs])


def test_rollouts_accept_arrays_and_rollout_results():
    x = np.random.default_rng(6).normal(size=(4, 25, 3))
    for trajs in (x, SimpleNamespace(x=x), list(x)):
        ax = plot_rollouts(trajs).axes[0]
        assert ax.name == "3d"
        assert len([ln for ln in ax.get_lines() if ln.get_color() == "tab:red"]) == 4
    assert len(plot_rollouts(x[0, :, :2]).axes[0].get_lines()) == 2  # one path + its start


def test_rollouts_reject_bad_input():
    with pytest.raises(ValueError, match="2-D or 3-D paths, got D = 4"):
        plot_rollouts([np.zeros((5, 4))])
    with pytest.raises(ValueError, match="rollouts have D = 3 but the demonstrations have D = 2"):
        plot_rollouts([np.zeros((5, 3))], _demoset())
    with pytest.raises(ValueError, match=r"same dimension, got dimensions \[2, 3\]"):
        plot_rollouts([np.zeros((5, 2)), np.zeros((5, 3))])
    with pytest.raises(ValueError, match="at least one trajectory"):
        plot_rollouts([])
    with pytest.raises(ValueError, match=r"trajectories\[0\] must be finite"):
        plot_rollouts([np.full((3, 2), np.nan)])


# --- plot_time_series ------------------------------------------------------------
def test_time_series_one_panel_per_signal():
    t = np.linspace(0, 1, 50)
    sig = {
        "velocity": np.column_stack([t, t**2]),
        "acceleration": np.column_stack([1 + 0 * t, 2 * t]),
        "jerk": 2 + 0 * t,
    }
    fig = plot_time_series(t, sig, title="signals")
    assert len(fig.axes) == 3
    assert [ax.get_ylabel() for ax in fig.axes] == ["velocity", "acceleration", "jerk"]
    assert [len(ax.get_lines()) for ax in fig.axes] == [2, 2, 1]
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), t**2)
    assert fig.axes[0].get_title() == "signals" and fig.axes[-1].get_xlabel() == "t [s]"


def test_time_series_reject_bad_input():
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match=r"signals\['v'\] must have shape \(10, D\) to match t, got \(9, 2\)"):
        plot_time_series(t, {"v": np.zeros((9, 2))})
    with pytest.raises(ValueError, match="non-empty mapping"):
        plot_time_series(t, {})
    with pytest.raises(ValueError, match=r"one Axes per signal \(1\), got 2"):
        fig = new_figure()
        plot_time_series(t, {"v": t}, axes=fig.subplots(2, 1))


# --- plot_ds_summary -------------------------------------------------------------
def test_ds_summary_has_streamlines_demos_rollouts_and_ellipses():
    ds = _demoset()
    trajs = [d.x for d in ds]
    gmm = SimpleNamespace(params_=SimpleNamespace(means=np.zeros((2, 4)), covs=np.stack([np.eye(4)] * 2)))
    fig = plot_ds_summary(ds, _sink, trajs, gmm=gmm, density=0.5)
    ax = fig.axes[0]
    assert any(isinstance(c, LineCollection) for c in ax.collections)  # streamplot
    assert len([p for p in ax.patches if isinstance(p, Ellipse)]) == 2 * 2
    assert len(_labelled_lines(ax, "demonstrations")) == 1
    assert len([ln for ln in ax.get_lines() if ln.get_color() == "tab:red"]) == len(trajs)
    assert ax.get_title() == "toy (mm)"
    assert ax.get_legend() is not None


def test_ds_summary_3d_and_errors():
    ds = _demoset(d=3)
    ax = plot_ds_summary(ds, _sink, [d.x for d in ds]).axes[0]
    assert ax.name == "3d" and len(ax.get_lines()) == len(ds) + 2 + len(ds) + 1
    with pytest.raises(ValueError, match="2-D or 3-D systems, got D = 4"):
        plot_ds_summary(_demoset(d=4), _sink, None)


# --- save_figure -----------------------------------------------------------------
def test_save_figure_writes_a_png(tmp_path):
    path = save_figure(plot_demos(_demoset()), tmp_path / "a" / "b" / "demos", dpi=50)
    assert path == tmp_path / "a" / "b" / "demos.png"
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    pdf = save_figure(plot_demos(_demoset()), tmp_path / "demos.pdf")
    assert pdf.read_bytes()[:4] == b"%PDF"
    with pytest.raises(ValueError, match="needs a matplotlib Figure"):
        save_figure("fig", tmp_path / "x.png")


def test_save_figure_closes_pyplot_figures(tmp_path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plot_demos(_demoset(), ax=ax)
    assert fig.number in plt.get_fignums()
    save_figure(fig, tmp_path / "p.png", dpi=40)
    assert fig.number not in plt.get_fignums()
    assert (tmp_path / "p.png").stat().st_size > 0
