"""``lfdkit fit dmp DATA --out MODEL``: a classic DMP (seed 003 eq. 2.10-2.16)."""

from __future__ import annotations

import argparse

HELP = "classic DMP (one demo, or several by averaging/optimization as in seed 003 §5.5)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n-basis", type=int, default=30, help="Gaussian basis functions (default 30)")
    parser.add_argument("--K", type=float, default=None, help="stiffness; default chosen by Algorithm 1 (2..60)")
    parser.add_argument("--formulation", choices=["seed", "ijspeert2013"], default="seed",
                        help="forcing K f(s) (seed, default) or (g - x0) f(s) (Ijspeert et al. 2013)")
    parser.add_argument("--multi", choices=["averaging", "optimization"], default="averaging",
                        help="how to combine several demonstrations (default averaging)")
    parser.add_argument("--cutoff-hz", type=float, default=None, help="low-pass the velocities first (Hz)")


def fit(demos, args):
    from lfdkit.dmp import DMP, fit_dmp_averaging, fit_dmp_optimization, select_stiffness

    K = args.K if args.K is not None else select_stiffness(demos, cutoff_hz=args.cutoff_hz).K
    kw = dict(n_basis=args.n_basis, K=K, formulation=args.formulation, cutoff_hz=args.cutoff_hz)
    if len(demos) == 1:
        return DMP(**kw).fit(demos)
    if args.multi == "optimization":
        return fit_dmp_optimization(demos, **kw)[0]
    return fit_dmp_averaging(demos, **kw)
