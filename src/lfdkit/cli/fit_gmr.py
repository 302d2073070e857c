"""``lfdkit fit gmr``: GMR velocity field (no stability guarantee)."""

from __future__ import annotations

import argparse

from lfdkit.core.demonstration import DemoSet
from lfdkit.cli.options import positive_int

HELP = "GMM/GMR velocity field xdot = E[xdot | x] (unconstrained baseline)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--components", default="8", help="number of Gaussians K, or 'bic' (default 8)")
    p.add_argument("--max-components", type=positive_int, default=15, help="largest K tried with 'bic' (default 15)")
    p.add_argument("--n-init", type=positive_int, default=1, help="EM restarts (default 1)")


def fit(demos: DemoSet, args: argparse.Namespace):
    from lfdkit.core.preprocessing import differentiate
    from lfdkit.ds import GMRDS

    k = args.components if args.components == "bic" else _int(args.components)
    if not demos.has_velocities:
        demos = differentiate(demos)
    return GMRDS(n_components=k, max_components=args.max_components, n_init=args.n_init, rng=args.seed).fit(demos)


def _int(s: str) -> int:
    try:
        return int(s)
    except ValueError:
        raise ValueError(f"--components must be an integer or 'bic', got {s!r}") from None
