"""Headless matplotlib figures of demonstrations, vector fields, GMMs and rollouts.

Every function builds on :class:`matplotlib.figure.Figure` with an Agg canvas
(never ``pyplot``), so it works without a display and never changes the
user's chosen backend.  Each takes an optional ``ax`` to draw into an existing
axes (of any figure, pyplot's included) and returns the figure drawn on.

Shapes follow the core: a demonstration's positions are ``x`` (N, D); a
first-order system is ``velocity_fn(X (n, D)) -> Xdot (n, D)``; a GMM is
``means`` (K, D) and ``covs`` (K, D, D).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.files import atomic_write, check_output_path
from lfdkit.core.validation import check_array

__all__ = [
    "plot_demos",
    "plot_streamlines",
    "plot_gmm_ellipses",
    "plot_rollouts",
    "plot_time_series",
    "plot_ds_summary",
    "save_figure",
]

DEMO_COLOR = "0.25"
ROLLOUT_COLOR = "tab:red"
ELLIPSE_COLOR = "tab:blue"
ATTRACTOR_STYLE = dict(marker="*", markersize=16, color="gold", markeredgecolor="k", linestyle="none", zorder=5)
START_STYLE = dict(marker="o", markersize=5, markerfacecolor="white", markeredgecolor="k", linestyle="none", zorder=4)


# --- figure plumbing -----------------------------------------------------------
def new_figure(figsize: tuple[float, float] = (6.0, 5.0), **kwargs: Any) -> Figure:
    """A pyplot-free figure with an Agg canvas attached."""
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def _axes(ax: Axes | None, projection: str | None = None, figsize=(6.0, 5.0)) -> tuple[Figure, Axes]:
    if ax is None:
        fig = new_figure(figsize)
        return fig, fig.add_subplot(projection=projection)
    if not isinstance(ax, Axes):
        raise ValueError(f"ax must be a matplotlib Axes, got {type(ax).__name__}")
    if projection == "3d" and ax.name != "3d":
        raise ValueError("3-D data needs an axes made with projection='3d', got a 2-D axes")
    if projection is None and ax.name == "3d":
        raise ValueError("2-D data needs a 2-D axes, got a 3-D axes")
    return ax.get_figure(root=True), ax


def _label(demoset: DemoSet | None) -> tuple[str, str]:
    """(title, unit suffix) of a demo set."""
    if demoset is None:
        return "", ""
    units = f" [{demoset.units}]" if demoset.units else ""
    title = demoset.name or "demonstrations"
    if demoset.units:
        title += f" ({demoset.units})"
    return title, units


def _decorate(ax: Axes, n_dims: int, units: str, title: str, fresh: bool) -> None:
    """Axis labels, title and (2-D) equal aspect; on a user's axes only what it lacks."""
    names = ["x", "y", "z"][:n_dims]
    for i, a in enumerate(names):
        if fresh or not getattr(ax, f"get_{a}label")():
            getattr(ax, f"set_{a}label")(f"x{i + 1}{units}")
    if title and (fresh or not ax.get_title()):
        ax.set_title(title)
    if fresh and n_dims == 2:
        ax.set_aspect("equal", adjustable="datalim")


def _as_trajectories(trajectories: Any, name: str = "trajectories") -> list[np.ndarray]:
    """A list of (T, D) float arrays from a list, an (n, T, D) array or a RolloutResult."""
    if hasattr(trajectories, "x") and not isinstance(trajectories, np.ndarray):
        trajectories = trajectories.x  # RolloutResult: x (n_starts, T, D)
    if isinstance(trajectories, np.ndarray):
        if trajectories.ndim == 2:
            trajectories = [trajectories]
        elif trajectories.ndim != 3:
            raise ValueError(f"{name} must be (T, D), (n, T, D) or a list of (T, D) arrays, got {trajectories.shape}")
    out = [check_array(tr, f"{name}[{i}]", ndim=2, min_rows=1) for i, tr in enumerate(trajectories)]
    if not out:
        raise ValueError(f"{name} must hold at least one trajectory, got none")
    dims = {tr.shape[1] for tr in out}
    if len(dims) != 1:
        raise ValueError(f"all {name} must have the same dimension, got dimensions {sorted(dims)}")
    return out


def _velocity_callable(velocity_fn: Any) -> Callable[[np.ndarray], np.ndarray]:
    if hasattr(velocity_fn, "velocity") and callable(velocity_fn.velocity):
        n_dims = getattr(velocity_fn, "n_dims_", None)
        if n_dims is not None and n_dims != 2:
            raise ValueError(f"plot_streamlines needs a 2-D system (D = 2), got a model with D = {n_dims}")
        return velocity_fn.velocity
    if not callable(velocity_fn):
        raise ValueError(f"velocity_fn must be callable or have .velocity, got {type(velocity_fn).__name__}")
    return velocity_fn


def _gmm_arrays(gmm: Any) -> tuple[np.ndarray, np.ndarray]:
    """(means, covs) from GMMParams, a fitted GMM (``params_``) or a (means, covs) pair."""
    params = getattr(gmm, "params_", gmm)
    if hasattr(params, "means") and hasattr(params, "covs"):
        return params.means, params.covs
    if isinstance(params, (tuple, list)) and len(params) == 2:
        return params[0], params[1]
    raise ValueError(f"gmm must be GMMParams, a fitted GMM or a (means, covs) pair, got {type(gmm).__name__}")


# --- demonstrations ------------------------------------------------------------
def plot_demos(demoset: DemoSet, ax: Axes | None = None, color: Any = DEMO_COLOR, **line_kw: Any) -> Figure:
    """Plot a set of demonstrations.

    D = 2 draws the paths in the plane, D = 3 in a 3-D axes; any other D draws
    one panel per dimension against time (all dimensions into ``ax`` when one
    is given).  Starts are white circles, the attractor (mean end point) a
    star; the title gives the set's name and units.

    Parameters
    ----------
    demoset : DemoSet
        Demonstrations with positions ``x`` (N_i, D).
    ax : Axes, optional
        Axes to draw into (``projection="3d"`` for D = 3).
    color : color, default dark grey
        Colour of the demonstration lines.
    **line_kw
        Passed to :meth:`Axes.plot` for the demonstration lines.

    Returns
    -------
    fig : Figure
    """
    if not isinstance(demoset, DemoSet):
        raise ValueError(f"plot_demos needs a DemoSet, got {type(demoset).__name__}")
    D = demoset.n_dims
    title, units = _label(demoset)
    kw = dict(color=color, linewidth=1.2) | line_kw
    fresh = ax is None
    if D in (2, 3):
        fig, ax = _axes(ax, "3d" if D == 3 else None)
        for i, demo in enumerate(demoset):
            ax.plot(*demo.x.T, label="demonstrations" if i == 0 else None, **kw)
        starts = np.array([demo.x[0] for demo in demoset])
        ax.plot(*starts.T, label="starts", **START_STYLE)
        ax.plot(*demoset.attractor()[:, None], label="attractor", **ATTRACTOR_STYLE)
        _decorate(ax, D, units, title, fresh)
        ax.legend(loc="best", fontsize="small")
        return fig
    # time-series view
    if ax is not None:
        fig, ax = _axes(ax)
        axes = [ax] * D
    else:
        fig = new_figure((7.0, 1.6 * D + 1.0))
        axes = list(np.atleast_1d(fig.subplots(D, 1, sharex=True, squeeze=False)[:, 0]))
    goal = demoset.attractor()
    t_end = max(demo.t[-1] for demo in demoset)
    for d in range(D):
        a = axes[d]
        for i, demo in enumerate(demoset):
            a.plot(demo.t, demo.x[:, d], label="demonstrations" if (i == 0 and d == 0) else None, **kw)
        a.plot([demo.t[0] for demo in demoset], [demo.x[0, d] for demo in demoset],
               label="starts" if d == 0 else None, **START_STYLE)
        a.plot([t_end], [goal[d]], label="attractor" if d == 0 else None, **ATTRACTOR_STYLE)
        if ax is None:
            a.set_ylabel(f"x{d + 1}{units}")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title)
    axes[0].legend(loc="best", fontsize="small")
    return fig


# --- vector fields -------------------------------------------------------------
def plot_streamlines(
    velocity_fn: Any,
    bounds: Any,
    density: float = 1.2,
    resolution: int = 60,
    margin: float = 0.1,
    ax: Axes | None = None,
    cmap: str = "viridis",
    colorbar: bool = True,
) -> Figure:
    """Streamlines of a first-order 2-D dynamical system, coloured by speed.

    Parameters
    ----------
    velocity_fn : callable or model
        ``velocity_fn(X (n, 2)) -> Xdot (n, 2)``, or a model with a
        ``velocity`` method (a fitted :class:`~lfdkit.ds.base.FirstOrderDS`).
    bounds : ((xmin, xmax), (ymin, ymax)) or DemoSet
        Plotted region, or a 2-D demo set whose bounding box, widened by
        ``margin`` of its size on each side, is used.
    density : float, default 1.2
        Streamline density (:meth:`Axes.streamplot`).
    resolution : int, default 60
        Grid points per axis at which ``velocity_fn`` is evaluated.
    margin : float, default 0.1
        Relative margin around a demo set's bounding box.
    ax : Axes, optional
    cmap : str, default "viridis"
    colorbar : bool, default True
        Add a speed colour bar.

    Returns
    -------
    fig : Figure

    Raises
    ------
    ValueError
        If the system or the data are not 2-D, the bounds are malformed, or
        ``velocity_fn`` returns a wrong shape or non-finite values.
    """
    units = ""
    if isinstance(bounds, DemoSet):
        if bounds.n_dims != 2:
            raise ValueError(f"plot_streamlines needs 2-D data (D = 2), got a DemoSet with D = {bounds.n_dims}")
        units = bounds.units
        bounds = _bounds_from_data(bounds.stacked("x"), margin)
    lo_hi = check_array(bounds, "bounds", shape=(2, 2))
    if np.any(lo_hi[:, 1] <= lo_hi[:, 0]):
        raise ValueError(f"bounds must be ((xmin, xmax), (ymin, ymax)) with min < max, got {lo_hi.tolist()}")
    fn = _velocity_callable(velocity_fn)
    if int(resolution) != resolution or resolution < 2:
        raise ValueError(f"resolution must be an integer >= 2, got {resolution!r}")
    gx = np.linspace(*lo_hi[0], int(resolution))
    gy = np.linspace(*lo_hi[1], int(resolution))
    GX, GY = np.meshgrid(gx, gy)
    XY = np.column_stack([GX.ravel(), GY.ravel()])
    V = np.asarray(fn(XY), dtype=np.float64)
    if V.shape != XY.shape:
        raise ValueError(
            f"plot_streamlines needs a 2-D system: velocity_fn(X (n, 2)) must return shape {XY.shape}, got {V.shape}"
        )
    if not np.all(np.isfinite(V)):
        raise ValueError("velocity_fn returned non-finite velocities inside the plotted bounds")
    U, W = V[:, 0].reshape(GX.shape), V[:, 1].reshape(GX.shape)
    speed = np.hypot(U, W)
    fig, ax = _axes(ax)
    strm = ax.streamplot(gx, gy, U, W, color=speed, cmap=cmap, density=density, linewidth=0.8, arrowsize=0.8)
    if colorbar:
        fig.colorbar(strm.lines, ax=ax, label=f"speed{f' [{units}/s]' if units else ''}")
    ax.set_xlim(*lo_hi[0])
    ax.set_ylim(*lo_hi[1])
    ax.set_aspect("equal", adjustable="box")
    _decorate(ax, 2, f" [{units}]" if units else "", "", fresh=False)
    return fig


def _bounds_from_data(X: np.ndarray, margin: float) -> np.ndarray:
    lo, hi = X.min(axis=0), X.max(axis=0)
    span = np.maximum(hi - lo, 1e-9 + 1e-6 * np.abs(hi))
    pad = margin * span
    return np.column_stack([lo - pad, hi + pad])


# --- GMM ellipses --------------------------------------------------------------
def ellipse_geometry(cov2: np.ndarray, n_std: float) -> tuple[float, float, float]:
    """Width, height and angle (degrees) of the ``n_std`` ellipse of a 2x2 covariance.

    The ellipse ``{u : u^T S^{-1} u = n_std^2}`` has semi-axes
    ``n_std * sqrt(lambda_i)`` along the eigenvectors of ``S``.
    """
    evals, evecs = np.linalg.eigh(cov2)
    evals = np.clip(evals, 0.0, None)
    major = evecs[:, 1]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    return 2.0 * n_std * float(np.sqrt(evals[1])), 2.0 * n_std * float(np.sqrt(evals[0])), angle


def plot_gmm_ellipses(
    means: Any,
    covs: Any = None,
    dims: tuple[int, int] = (0, 1),
    n_std: Sequence[float] | float = (1.0, 2.0),
    ax: Axes | None = None,
    color: Any = ELLIPSE_COLOR,
    alpha: float = 0.25,
) -> Figure:
    """Draw each Gaussian component as ``n_std`` standard-deviation ellipses.

    Parameters
    ----------
    means : array_like, shape (K, D), or GMMParams / fitted GMM
        Component means (or a parameter set, with ``covs`` omitted).
    covs : array_like, shape (K, D, D)
        Component covariances (symmetric positive semi-definite).
    dims : (int, int), default (0, 1)
        The two dimensions projected onto the plane (the marginal Gaussian).
    n_std : float or sequence of float, default (1, 2)
        Mahalanobis radii of the drawn ellipses.
    ax : Axes, optional
    color : color
    alpha : float
        Face transparency of the outermost ellipse (inner ones are more opaque).

    Returns
    -------
    fig : Figure
    """
    if covs is None:
        means, covs = _gmm_arrays(means)
    means = check_array(means, "means", ndim=2, min_rows=1)
    K, D = means.shape
    covs = check_array(covs, "covs", shape=(K, D, D))
    dims = tuple(int(d) for d in dims)
    if len(dims) != 2 or len(set(dims)) != 2 or not all(0 <= d < D for d in dims):
        raise ValueError(f"dims must be two different indices in 0..{D - 1}, got {dims}")
    radii = sorted(float(r) for r in np.atleast_1d(n_std))
    if not radii or any(not np.isfinite(r) or r <= 0 for r in radii):
        raise ValueError(f"n_std must be positive numbers, got {n_std!r}")
    idx = np.ix_(dims, dims)
    sub = covs[(slice(None),) + idx]
    if not np.allclose(sub, np.swapaxes(sub, 1, 2), rtol=1e-8, atol=1e-12 * max(1.0, float(np.abs(sub).max()))):
        raise ValueError("covs must be symmetric")
    min_eig = np.linalg.eigvalsh(sub).min(axis=1)
    scale = np.abs(sub).reshape(K, -1).max(axis=1)
    if np.any(min_eig < -1e-9 * np.maximum(scale, 1e-300)):
        k = int(np.argmin(min_eig))
        raise ValueError(f"covs must be positive semi-definite, covs[{k}] has eigenvalue {min_eig[k]:.3g}")
    fig, ax = _axes(ax)
    for k in range(K):
        centre = means[k, list(dims)]
        for j, r in enumerate(reversed(radii)):
            w, h, ang = ellipse_geometry(sub[k], r)
            face_alpha = min(1.0, alpha * (j + 1))
            ax.add_patch(Ellipse(centre, w, h, angle=ang, facecolor=color, edgecolor=color,
                                 alpha=face_alpha, linewidth=1.0, zorder=2))
    ax.plot(means[:, dims[0]], means[:, dims[1]], marker="+", color=color, markersize=8,
            linestyle="none", label="GMM centres", zorder=3)
    ax.autoscale_view()
    return fig


# --- rollouts ------------------------------------------------------------------
def plot_rollouts(
    trajectories: Any,
    demoset: DemoSet | None = None,
    ax: Axes | None = None,
    color: Any = ROLLOUT_COLOR,
) -> Figure:
    """Plot rollouts (reproductions), optionally over the demonstrations.

    Parameters
    ----------
    trajectories : list of ndarray (T_i, D), ndarray (n, T, D) or RolloutResult
        The rolled-out paths, D = 2 or 3.
    demoset : DemoSet, optional
        Demonstrations drawn underneath (dashed grey), same D.
    ax : Axes, optional
    color : color, default red

    Returns
    -------
    fig : Figure
    """
    trajs = _as_trajectories(trajectories)
    D = trajs[0].shape[1]
    if D not in (2, 3):
        raise ValueError(f"plot_rollouts draws 2-D or 3-D paths, got D = {D}")
    if demoset is not None and demoset.n_dims != D:
        raise ValueError(f"rollouts have D = {D} but the demonstrations have D = {demoset.n_dims}")
    fresh = ax is None
    fig, ax = _axes(ax, "3d" if D == 3 else None)
    title, units = _label(demoset)
    if demoset is not None:
        for i, demo in enumerate(demoset):
            ax.plot(*demo.x.T, color="0.6", linestyle="--", linewidth=1.0,
                    label="demonstrations" if i == 0 else None, zorder=1)
        ax.plot(*demoset.attractor()[:, None], label="attractor", **ATTRACTOR_STYLE)
    for i, tr in enumerate(trajs):
        ax.plot(*tr.T, color=color, linewidth=1.6, label="rollouts" if i == 0 else None, zorder=3)
    starts = np.array([tr[0] for tr in trajs])
    ax.plot(*starts.T, label="rollout starts", **(START_STYLE | dict(markeredgecolor=color)))
    _decorate(ax, D, units, f"rollouts: {title}" if title else "rollouts", fresh)
    ax.legend(loc="best", fontsize="small")
    return fig


# --- time series ---------------------------------------------------------------
def plot_time_series(
    t: Any,
    signals: Mapping[str, Any],
    title: str = "",
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """Stacked panels of signals over time (e.g. velocity, acceleration, jerk).

    Parameters
    ----------
    t : array_like, shape (T,)
        Time stamps shared by all signals.
    signals : mapping of str to array_like, shape (T,) or (T, D)
        One panel per entry, one line per column, in the mapping's order.
    title : str
        Title of the top panel.
    axes : sequence of Axes, optional
        One axes per signal to draw into (instead of a new figure).

    Returns
    -------
    fig : Figure
    """
    t = check_array(t, "t", ndim=1, min_rows=1)
    if not isinstance(signals, Mapping) or not signals:
        raise ValueError("signals must be a non-empty mapping name -> (T, D) array")
    arrays = {}
    for name, s in signals.items():
        s = check_array(s, f"signals[{name!r}]")
        if s.ndim == 1:
            s = s[:, None]
        if s.ndim != 2 or s.shape[0] != t.shape[0]:
            raise ValueError(f"signals[{name!r}] must have shape ({t.shape[0]}, D) to match t, got {s.shape}")
        arrays[name] = s
    n = len(arrays)
    if axes is None:
        fig = new_figure((7.0, 1.8 * n + 1.0))
        axes = list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    else:
        axes = list(axes)
        if len(axes) != n:
            raise ValueError(f"axes must hold one Axes per signal ({n}), got {len(axes)}")
        fig = axes[0].get_figure(root=True)
    for a, (name, s) in zip(axes, arrays.items()):
        for d in range(s.shape[1]):
            a.plot(t, s[:, d], linewidth=1.0, label=f"dim {d + 1}" if s.shape[1] > 1 else None)
        a.set_ylabel(name)
        a.grid(True, alpha=0.3)
        if s.shape[1] > 1:
            a.legend(loc="upper right", fontsize="x-small", ncol=min(s.shape[1], 4))
    axes[-1].set_xlabel("t [s]")
    if title:
        axes[0].set_title(title)
    return fig


# --- summary -------------------------------------------------------------------
def plot_ds_summary(
    demoset: DemoSet,
    velocity_fn: Any,
    rollouts: Any = None,
    gmm: Any = None,
    title: str | None = None,
    density: float = 1.2,
) -> Figure:
    """One figure of a learned first-order DS: streamlines, demonstrations, rollouts, GMM.

    Parameters
    ----------
    demoset : DemoSet
        Training demonstrations, D = 2 (for D = 3 the streamlines are left out).
    velocity_fn : callable or model
        As in :func:`plot_streamlines`.
    rollouts : trajectories, optional
        As in :func:`plot_rollouts`.
    gmm : GMMParams, fitted GMM or (means, covs), optional
        Components drawn as 1- and 2-sigma ellipses (D = 2 only).
    title : str, optional
        Defaults to the demo set's name.
    density : float
        Streamline density.

    Returns
    -------
    fig : Figure
    """
    if not isinstance(demoset, DemoSet):
        raise ValueError(f"plot_ds_summary needs a DemoSet, got {type(demoset).__name__}")
    D = demoset.n_dims
    if D not in (2, 3):
        raise ValueError(f"plot_ds_summary draws 2-D or 3-D systems, got D = {D}")
    fig = new_figure((7.5, 6.0))
    ax = fig.add_subplot(projection="3d" if D == 3 else None)
    if D == 2:
        plot_streamlines(velocity_fn, demoset, density=density, ax=ax)
        if gmm is not None:
            plot_gmm_ellipses(*_gmm_arrays(gmm), ax=ax)
    plot_demos(demoset, ax=ax)
    if rollouts is not None:
        plot_rollouts(rollouts, ax=ax)
    ax.set_title(title if title is not None else (_label(demoset)[0] or "dynamical system"))
    ax.legend(loc="best", fontsize="small")
    return fig


# --- files ---------------------------------------------------------------------
def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (PNG when the name has no suffix) and close it.

    Parent folders are created; a folder, a device or an unwritable folder raises ``ValueError``
    (:func:`lfdkit.core.files.check_output_path`).  The file is written through
    :func:`lfdkit.core.files.atomic_write` (a temporary file beside ``path``, then ``os.replace``),
    so a save that fails part-way leaves the previous file as it was.  Returns the written path.
    """
    if not isinstance(fig, Figure):
        raise ValueError(f"save_figure needs a matplotlib Figure, got {type(fig).__name__}")
    path = check_output_path(path, suffix=None if Path(path).suffix else ".png")
    fmt = path.suffix[1:].lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise ValueError(f"cannot save a figure as {path.suffix!r}; use one of {sorted(supported)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        fig.savefig(fh, format=fmt, dpi=dpi, bbox_inches="tight")
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close(fig)
    return path
