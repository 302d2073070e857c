"""``lfdkit fit lpvds``: LPV-DS with a QLF, P-QLF or polynomial Lyapunov function, or CLF-DM (WSAQF)."""

from __future__ import annotations

import argparse

from lfdkit.core.demonstration import DemoSet

HELP = ("LPV-DS xdot = sum_k gamma_k(x) A_k (x - x*), globally stable (QLF / P-QLF SDPs), CLF-DM "
        "(GMR + learned WSAQF Lyapunov function), or 'auto' selection")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--components", type=int, default=None,
                   help="number of local linear systems K (default 12), or GMR components for clfdm (default 10)")
    p.add_argument("--lyapunov", default="pqlf", choices=["qlf", "pqlf", "poly", "clfdm", "auto"],
                   help="Lyapunov function: qlf, pqlf (default), poly (learned polynomial + projection), "
                        "clfdm (GMR stabilised by a learned WSAQF, CLF-DM), or auto (the candidate with the "
                        "smallest training/perturbed DTWD, as in the LASA benchmark)")
    p.add_argument("--clustering", default="phase", choices=["phase", "directional", "em"],
                   help="clustering of the mixing weights (default phase)")
    p.add_argument("--eps", type=float, default=1e-3, help="guaranteed exponential rate of V (default 1e-3)")
    p.add_argument("--poly-degree", type=int, default=2, help="monomial degree of the polynomial V (default 2)")
    p.add_argument("--wsaqf-terms", type=int, default=4, help="asymmetric terms of the CLF-DM Lyapunov function (default 4)")


def fit(demos: DemoSet, args: argparse.Namespace):
    from lfdkit.core.preprocessing import differentiate
    from lfdkit.ds import CLFDM, LPVDS
    from lfdkit.ds.lpvds.selection import fit_select_by_training_dtw

    if not demos.has_velocities:
        demos = differentiate(demos)
    if args.lyapunov == "auto":
        return fit_select_by_training_dtw(demos, rng=args.seed)
    if args.lyapunov == "clfdm":
        k = 10 if args.components is None else args.components
        return CLFDM(n_components=k, n_terms=args.wsaqf_terms, rng=args.seed).fit(demos)
    k = 12 if args.components is None else args.components
    return LPVDS(n_components=k, lyapunov=args.lyapunov, clustering=args.clustering, eps=args.eps,
                 poly_degree=args.poly_degree, rng=args.seed).fit(demos)
