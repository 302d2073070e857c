"""Hyper-parameter selection of SEDS: K by BIC and the automatic stability rate.

* ``n_components="bic"``: the number of Gaussians minimising the Bayesian information
  criterion (Schwarz 1978) of a GMM over ``[x, x_dot]``, ``K = 1..max_components`` (the
  LASA protocol of Figueroa & Billard 2018 selects K for SEDS this way, up to 15).
* ``stability_rate="auto"``: the SEDS stability condition ``A_k + A_k^T <= -2 eps I``
  (Khansari-Zadeh & Billard 2011) gives ``dV/dt <= -2 eps V`` for ``V = |x - x*|^2``, but a
  small ``eps`` lets far-away starts spiral in too slowly to reach the attractor in finite
  time.  The rates :data:`AUTO_RATES` are tried in turn and the smallest kept whose model
  brings every test start of the enlarged workspace to the attractor within
  :data:`AUTO_HORIZON` times the longest demonstration's duration.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.ds.seds import model as _m

__all__ = ["AUTO_RATES", "AUTO_HORIZON", "AUTO_CHECK_STARTS", "bic_n_components", "reach_fraction", "reaches"]

AUTO_RATES = (1e-3, 1e-2, 0.02, 0.05, 0.1, 0.2)
"""Stability rates ``eps`` tried in turn by ``stability_rate="auto"`` (normalised units)."""

AUTO_HORIZON = 10.0
"""``stability_rate="auto"``: every test start must reach the attractor within this many
times the longest demonstration's duration (explicit Euler at the data's time step)."""

AUTO_CHECK_STARTS = 1000
"""Random starts (plus the box's corners) of the ``stability_rate="auto"`` reach test."""


def bic_n_components(demos: DemoSet, max_components: int = 15, rng: Any = None,
                     progress: bool = False) -> tuple[int, dict[int, float]]:
    """K of lowest BIC of a GMM over ``[x, x_dot]``, ``K = 1..max_components``.

    Parameters
    ----------
    demos : DemoSet
        With velocities.
    max_components : int
        Candidates ``1..max_components`` (capped by the number of samples).
    rng : None, int or Generator
    progress : bool
        Progress bar over the candidates.

    Returns
    -------
    k : int
    bic_scores : dict of int to float
        BIC of every K tried.
    """
    from lfdkit.stats.gmm import GMM

    if isinstance(max_components, bool) or not isinstance(max_components, (int, np.integer)) or max_components < 1:
        raise ValueError(f"max_components must be an integer >= 1, got {max_components!r}")
    if not demos.has_velocities:
        raise ValueError("bic_n_components needs velocities (lfdkit.core.preprocessing.differentiate)")
    Z = np.hstack([demos.stacked("x"), demos.stacked("xdot")])
    gmm = GMM(n_components="bic", max_components=min(int(max_components), Z.shape[0]), rng=rng,
              progress=progress).fit(Z)
    return int(gmm.n_components_), {int(k): float(v) for k, v in gmm.bic_scores_.items()}


def reaches(terms: _m.SEDSTerms, X: np.ndarray, dt: float, n_steps: int, tol: float) -> np.ndarray:
    """Which of the shifted starts ``X`` (n, D) come within ``tol`` of the origin in ``n_steps`` Euler steps.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    X = np.array(X, dtype=np.float64)
    done = np.linalg.norm(X, axis=1) < tol
    idx = np.flatnonzero(~done)
    x = X[idx]
    buf = np.empty_like(x)
    for _ in range(n_steps):
        if not idx.size:
            break
        x += dt * _m.velocity_fast(x, terms, buf[: len(x)])
        hit = np.einsum("nd,nd->n", x, x) < tol * tol
        if hit.any():
            done[idx[hit]] = True
            idx, x = idx[~hit], x[~hit]
    return done


def reach_fraction(terms: _m.SEDSTerms, box: np.ndarray, attractor: np.ndarray, demos: DemoSet,
                   rng: np.random.Generator) -> float:
    """Fraction of test starts that reach the attractor in time (the ``stability_rate="auto"`` test).

    Starts: :data:`AUTO_CHECK_STARTS` uniform in ``box`` (2, D) plus its ``2^D`` corners
    (up to D = 10); explicit Euler at the data's time step for :data:`AUTO_HORIZON` times the
    longest demonstration's duration; reached when within 1 % of the training positions'
    largest extent of the attractor.
    """
    D = box.shape[1]
    starts = rng.uniform(box[0], box[1], size=(AUTO_CHECK_STARTS, D))
    if D <= 10:
        corners = np.array(np.meshgrid(*box.T, indexing="ij")).reshape(D, -1).T
        starts = np.vstack([starts, corners])
    dt = float(demos.dt) if demos.dt else float(np.median(np.diff(demos[0].t)))
    n_steps = int(np.ceil(AUTO_HORIZON * max(d.duration for d in demos) / dt))
    X = demos.stacked("x")
    tol = 0.01 * float(np.max(X.max(axis=0) - X.min(axis=0)))
    return float(np.mean(reaches(terms, starts - attractor, dt, n_steps, tol)))
