"""``lfdkit fit quat-ds``: orientation DS on unit quaternions (:class:`lfdkit.ds.orientation.QuaternionDS`).

DATA must carry quaternions (a CSV/NPZ recording with ``qw,qx,qy,qz`` /
``demo_i_q``).  The DeepMimic motion-capture sets are reached through
``lfdkit bench quat-ds`` (and :func:`lfdkit.datasets.mocap_orientation.mocap_orientation_demos`).
"""

from __future__ import annotations

import argparse

from lfdkit.core.demonstration import DemoSet
from lfdkit.cli.options import positive_int

HELP = "orientation DS on unit quaternions: sphere GMM + A_k, P under the Lyapunov LMIs (4.43)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--components", type=positive_int, default=3, help="number of Gaussians K (default 3)")
    p.add_argument("--stability-rate", type=float, default=0.01,
                   help="required relative decrease r of V per step, V(q_next) <= (1 - r) V(q) (default 0.01)")
    p.add_argument("--shift", action="store_true", help="shift the demonstrations to a common end orientation")


def fit(demos: DemoSet, args: argparse.Namespace):
    from lfdkit.ds.orientation import QuaternionDS

    return QuaternionDS(n_components=args.components, stability_rate=args.stability_rate, shift_to_attractor=args.shift,
                        rng=args.seed).fit(demos)
