"""Benchmark: lfdkit GMM (EM) and GMR against the ``gmr`` package.

``lfdkit bench gmm [--dataset Angle] [--components 8] [--max-iter 100] [--repeats 5] [--json FILE]``

Data: the LASA motion (default Angle), all 7 demonstrations, positions and the
dataset's velocities stacked into ``[x, xdot]`` (7000 x 4).

Fit (same budget for both): one k-means++ initialisation each (lfdkit: own
k-means++ plus up to 10 Lloyd iterations, timed as part of the fit; gmr:
``from_samples(init_params="kmeans++")``, its k-means++ means and diagonal
covariances), and exactly ``--max-iter`` EM iterations each (lfdkit ``tol=0``,
gmr ``R_diff=0``, so neither stops early).  Repetition ``r`` seeds both with
``r``; the median wall time over ``--repeats`` repetitions is reported.  Both
final models are scored by the *same* function,
:func:`lfdkit.stats.gmm.gmm_logpdf`, on the same data (median mean
log-likelihood per sample).  As an extra, both are also run with their own
default stopping rules (lfdkit ``tol=1e-4`` on the mean log-likelihood, gmr
``R_diff=1e-4`` on the responsibilities), capped at ``--max-iter``, and both
EMs are run from one and the same start (lfdkit's k-means initialisation,
handed to ``gmr.GMM`` as its initial parameters; EM time only), which must give
the same log-likelihood up to lfdkit's ``reg_covar``.  BLAS runs on
``--threads`` threads (default 1, through threadpoolctl) for both libraries, so
that small-matrix threading and a busy machine distort the comparison less.

Prediction: GMR of velocity given position with the lfdkit model of repetition
0, loaded into ``gmr.GMM`` with identical parameters.  lfdkit: conditional
means through :func:`lfdkit.stats.gmr.gmr_mean` on a :class:`GMRPrecomputed`
(precomputation timed separately); gmr: ``GMM.predict([0, 1], X)``.  Per-point
times for a batch of 1000 queries (the first demonstration) and for a single
query, each the median of several timed loops.

``fit_ratio = gmr_fit_s / lfdkit_fit_s`` and ``predict_ratio = gmr_predict_us /
lfdkit_predict_us`` (speed-ups of lfdkit; > 1 means lfdkit is faster).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

HELP = "GMM EM fit and GMR prediction speed: lfdkit vs the gmr package on LASA position-velocity data"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dataset", default="Angle", help="LASA motion name (default Angle)")
    parser.add_argument("--components", type=int, default=8, help="number of Gaussians K (default 8)")
    parser.add_argument("--max-iter", type=int, default=100, help="EM iterations of each fit (default 100)")
    parser.add_argument("--repeats", type=int, default=10, help="fit repetitions, seeds 0..R-1 (default 10)")
    parser.add_argument(
        "--threads", type=int, default=1, help="BLAS threads for both libraries, via threadpoolctl (default 1; 0 = leave)"
    )
    parser.add_argument(
        "--no-default-stopping", action="store_true", help="skip the extra run with default stopping rules"
    )
    parser.add_argument("--no-same-start", action="store_true", help="skip the extra run of both EMs from one start")


def load_position_velocity(name: str) -> np.ndarray:
    """``[x, xdot]`` of all demonstrations of a LASA motion, shape (7 * 1000, 4)."""
    from lfdkit.datasets import load_lasa

    ds = load_lasa(name)
    return np.hstack([ds.stacked("x"), ds.stacked("xdot")])


def _time_call(fn, n_calls: int, n_loops: int = 5) -> float:
    """Median over ``n_loops`` of the mean time of ``n_calls`` calls, in seconds."""
    loops = []
    for _ in range(n_loops):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn()
        loops.append((time.perf_counter() - t0) / n_calls)
    return float(np.median(loops))


def _gmr_loglik(model, X: np.ndarray) -> float:
    """Mean log-likelihood of a ``gmr.GMM`` scored by lfdkit's :func:`gmm_logpdf` (NaN if degenerate)."""
    from lfdkit.stats.gmm import GMMParams, gmm_logpdf

    pri = np.asarray(model.priors, dtype=float)
    covs = np.asarray(model.covariances, dtype=float)
    try:
        params = GMMParams(pri / pri.sum(), model.means, 0.5 * (covs + covs.transpose(0, 2, 1)))
        return float(gmm_logpdf(params, X).mean())
    except ValueError:  # gmr does not regularise: a collapsed component has no density
        return float("nan")


def _fit_pair(X: np.ndarray, k: int, max_iter: int, seed: int, default_stopping: bool) -> dict:
    from gmr import GMM as GmrGMM

    from lfdkit.core.validation import ConvergenceWarning
    from lfdkit.stats.gmm import GMM, gmm_logpdf

    tol, r_diff = (1e-4, 1e-4) if default_stopping else (0.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        t0 = time.perf_counter()
        ours = GMM(n_components=k, max_iter=max_iter, tol=tol, n_init=1, rng=seed).fit(X)
        t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    theirs = GmrGMM(k, random_state=seed).from_samples(X, R_diff=r_diff, n_iter=max_iter, init_params="kmeans++")
    t_theirs = time.perf_counter() - t0
    ll_ours = float(gmm_logpdf(ours.params_, X).mean())
    ll_theirs = _gmr_loglik(theirs, X)
    return {
        "model": ours,
        "lfdkit_s": t_ours,
        "gmr_s": t_theirs,
        "lfdkit_ll": ll_ours,
        "gmr_ll": ll_theirs,
        "lfdkit_iter": ours.n_iter_,
    }


def _same_start_pair(X: np.ndarray, k: int, max_iter: int, seed: int) -> dict:
    """Both EMs from lfdkit's k-means initialisation of ``seed``: EM time only, same iterations."""
    from gmr import GMM as GmrGMM

    from lfdkit.stats.gmm import GMM, GMMParams, fit_em, gmm_logpdf

    init = GMM(n_components=k, max_iter=0, rng=seed).fit(X).params_
    t0 = time.perf_counter()
    (pri, mu, cov), _, _, _ = fit_em(
        X, init.priors, init.means, init.covs, max_iter=max_iter, tol=0.0, reg_covar=1e-6, eig_bounds=None
    )
    t_ours = time.perf_counter() - t0
    theirs = GmrGMM(
        k, priors=init.priors.copy(), means=init.means.copy(), covariances=init.covs.copy(), random_state=seed
    )
    t0 = time.perf_counter()
    theirs.from_samples(X, R_diff=0.0, n_iter=max_iter)
    t_theirs = time.perf_counter() - t0
    ll_ours = float(gmm_logpdf(GMMParams(pri, mu, cov), X).mean())
    ll_theirs = _gmr_loglik(theirs, X)
    return {"lfdkit_s": t_ours, "gmr_s": t_theirs, "lfdkit_ll": ll_ours, "gmr_ll": ll_theirs}


def run(args: argparse.Namespace) -> dict:
    threads = int(getattr(args, "threads", 1))
    if threads < 0:
        raise ValueError(f"--threads must be >= 0, got {threads}")
    if threads == 0:
        return _run(args, "default")
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return _run(args, "default")
    with threadpool_limits(limits=threads):
        return _run(args, threads)


def _run(args: argparse.Namespace, threads) -> dict:
    from gmr import GMM as GmrGMM

    from lfdkit.stats.gmr import gmr, gmr_mean, precompute_gmr

    k, max_iter, repeats = int(args.components), int(args.max_iter), int(args.repeats)
    if k < 1 or max_iter < 1 or repeats < 1:
        raise ValueError(f"need --components, --max-iter and --repeats >= 1, got {k}, {max_iter}, {repeats}")
    X = load_position_velocity(args.dataset)
    n, d = X.shape
    half = d // 2
    in_idx, out_idx = list(range(half)), list(range(half, d))

    # warm-up (imports, BLAS threads), not timed
    _fit_pair(X[::10], k, 5, 0, False)

    runs = [_fit_pair(X, k, max_iter, seed, False) for seed in range(repeats)]
    rec = {
        "dataset": f"lasa:{args.dataset}",
        "n_samples": n,
        "n_dims": d,
        "n_components": k,
        "max_iter": max_iter,
        "repeats": repeats,
        "blas_threads": threads,
        "lfdkit_fit_s": float(np.median([r["lfdkit_s"] for r in runs])),
        "gmr_fit_s": float(np.median([r["gmr_s"] for r in runs])),
        "lfdkit_loglik": float(np.median([r["lfdkit_ll"] for r in runs])),
        "gmr_loglik": float(np.nanmedian([r["gmr_ll"] for r in runs])),
        "lfdkit_loglik_per_seed": [r["lfdkit_ll"] for r in runs],
        "gmr_loglik_per_seed": [r["gmr_ll"] for r in runs],
        "lfdkit_fit_s_per_seed": [r["lfdkit_s"] for r in runs],
        "gmr_fit_s_per_seed": [r["gmr_s"] for r in runs],
    }
    rec["fit_ratio"] = rec["gmr_fit_s"] / rec["lfdkit_fit_s"]

    if not args.no_default_stopping:
        conv = [_fit_pair(X, k, max_iter, seed, True) for seed in range(repeats)]
        rec["default_stopping"] = {
            "lfdkit_fit_s": float(np.median([r["lfdkit_s"] for r in conv])),
            "gmr_fit_s": float(np.median([r["gmr_s"] for r in conv])),
            "lfdkit_loglik": float(np.median([r["lfdkit_ll"] for r in conv])),
            "gmr_loglik": float(np.nanmedian([r["gmr_ll"] for r in conv])),
            "lfdkit_n_iter_median": float(np.median([r["lfdkit_iter"] for r in conv])),
        }
        dsr = rec["default_stopping"]
        dsr["fit_ratio"] = dsr["gmr_fit_s"] / dsr["lfdkit_fit_s"]

    if not args.no_same_start:
        same = [_same_start_pair(X, k, max_iter, seed) for seed in range(repeats)]
        rec["same_start"] = {
            "lfdkit_em_s": float(np.median([r["lfdkit_s"] for r in same])),
            "gmr_em_s": float(np.median([r["gmr_s"] for r in same])),
            "lfdkit_loglik": float(np.median([r["lfdkit_ll"] for r in same])),
            "gmr_loglik": float(np.nanmedian([r["gmr_ll"] for r in same])),
            "max_abs_loglik_diff": float(np.nanmax([abs(r["lfdkit_ll"] - r["gmr_ll"]) for r in same])),
        }
        ss = rec["same_start"]
        ss["em_ratio"] = ss["gmr_em_s"] / ss["lfdkit_em_s"]

    # ------------------------------------------------------------ prediction
    params = runs[0]["model"].params_
    theirs = GmrGMM(k, priors=params.priors.copy(), means=params.means.copy(), covariances=params.covs.copy())
    queries = np.ascontiguousarray(X[:1000, :half])
    single = np.ascontiguousarray(queries[:1])
    pre = precompute_gmr(params, in_idx, out_idx)
    rec["lfdkit_precompute_us"] = _time_call(lambda: precompute_gmr(params, in_idx, out_idx), 50) * 1e6
    ours_pred = gmr_mean(pre, queries)
    theirs_pred = theirs.predict(in_idx, queries)
    rec["predict_max_abs_diff"] = float(np.abs(ours_pred - theirs_pred).max())
    nq = queries.shape[0]
    rec["lfdkit_predict_us"] = _time_call(lambda: gmr_mean(pre, queries), 50) * 1e6 / nq
    rec["gmr_predict_us"] = _time_call(lambda: theirs.predict(in_idx, queries), 5) * 1e6 / nq
    rec["predict_ratio"] = rec["gmr_predict_us"] / rec["lfdkit_predict_us"]
    rec["lfdkit_gmr_full_us"] = _time_call(lambda: gmr(pre, queries), 50) * 1e6 / nq
    rec["lfdkit_predict_single_us"] = _time_call(lambda: gmr_mean(pre, single), 500) * 1e6
    rec["gmr_predict_single_us"] = _time_call(lambda: theirs.predict(in_idx, single), 100) * 1e6
    rec["predict_single_ratio"] = rec["gmr_predict_single_us"] / rec["lfdkit_predict_single_us"]
    rec["lfdkit_predict_single_no_precompute_us"] = (
        _time_call(lambda: gmr_mean(params, single, in_idx, out_idx), 200) * 1e6
    )
    _print_table(rec)
    return rec


def _print_table(rec: dict) -> None:
    print(
        f"GMM/GMR benchmark on {rec['dataset']} [x, xdot]: {rec['n_samples']} x {rec['n_dims']}, "
        f"K={rec['n_components']}, {rec['max_iter']} EM iterations, 1 k-means++ init, "
        f"median of {rec['repeats']} seeds"
    )
    rows = [
        ("EM fit [s]", rec["lfdkit_fit_s"], rec["gmr_fit_s"], rec["fit_ratio"]),
        ("mean log-lik (lfdkit scorer)", rec["lfdkit_loglik"], rec["gmr_loglik"], None),
    ]
    if "default_stopping" in rec:
        dsr = rec["default_stopping"]
        rows += [
            ("EM fit, default stopping [s]", dsr["lfdkit_fit_s"], dsr["gmr_fit_s"], dsr["fit_ratio"]),
            ("  mean log-lik", dsr["lfdkit_loglik"], dsr["gmr_loglik"], None),
        ]
    if "same_start" in rec:
        ss = rec["same_start"]
        rows += [
            ("EM only, same start [s]", ss["lfdkit_em_s"], ss["gmr_em_s"], ss["em_ratio"]),
            ("  mean log-lik", ss["lfdkit_loglik"], ss["gmr_loglik"], None),
        ]
    rows += [
        ("GMR mean, batch 1000 [us/point]", rec["lfdkit_predict_us"], rec["gmr_predict_us"], rec["predict_ratio"]),
        (
            "GMR mean, single query [us]",
            rec["lfdkit_predict_single_us"],
            rec["gmr_predict_single_us"],
            rec["predict_single_ratio"],
        ),
    ]
    print(f"{'':34s} {'lfdkit':>12s} {'gmr':>12s} {'speed-up':>9s}")
    for name, a, b, r in rows:
        rs = f"{r:8.1f}x" if r is not None else ""
        print(f"{name:34s} {a:12.4g} {b:12.4g} {rs:>9s}")
    print(
        f"lfdkit GMR with covariances: {rec['lfdkit_gmr_full_us']:.3g} us/point; precompute "
        f"{rec['lfdkit_precompute_us']:.3g} us once; single query without precompute "
        f"{rec['lfdkit_predict_single_no_precompute_us']:.3g} us; "
        f"max |lfdkit - gmr| prediction difference {rec['predict_max_abs_diff']:.2g}"
    )
