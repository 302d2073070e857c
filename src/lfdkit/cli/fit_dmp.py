"""``lfdkit fit dmp DATA --out MODEL``: a classic DMP (Ijspeert et al. 2013; METU 2010 eq. 2.10-2.16)."""

from __future__ import annotations

import argparse
from lfdkit.cli.options import positive_int

HELP = "classic DMP (one demo, or several by averaging/optimization as in the closed-loop DMP thesis, METU 2010)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n-basis", type=positive_int, default=30, help="Gaussian basis functions (default 30)")
    parser.add_argument("--stiffness", type=float, default=None,
                        help="stiffness K; default chosen by Algorithm 1 (K in 2..60 minimising the forcing work)")
    parser.add_argument("--formulation", choices=["metu2010", "ijspeert2013"], default="metu2010",
                        help="forcing K f(s) (metu2010, default) or (g - x0) f(s) (ijspeert2013)")
    parser.add_argument("--multi", choices=["averaging", "optimization"], default="averaging",
                        help="how to combine several demonstrations (default averaging)")
    parser.add_argument("--cutoff-hz", type=float, default=None, help="low-pass the velocities first (Hz)")


def fit(demos, args):
    from lfdkit.dmp import DMP

    return DMP(n_basis=args.n_basis, stiffness=args.stiffness, formulation=args.formulation, multi=args.multi,
               cutoff_hz=args.cutoff_hz).fit(demos)
