"""Figures of demonstrations, learned vector fields, GMMs and rollouts (matplotlib, headless).

Library code never imports this package; the CLI and the benchmarks do.  The
figures are :class:`matplotlib.figure.Figure` objects with an Agg canvas, made
without ``pyplot``, so they need no display and leave the user's matplotlib
backend alone.  Every function takes an optional ``ax`` (``axes`` for the
stacked time series) and returns the figure; :func:`save_figure` writes and
closes it.
"""

from lfdkit.viz.figures import (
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

__all__ = [
    "plot_demos",
    "plot_streamlines",
    "plot_gmm_ellipses",
    "plot_rollouts",
    "plot_time_series",
    "plot_ds_summary",
    "save_figure",
    "new_figure",
    "ellipse_geometry",
]
