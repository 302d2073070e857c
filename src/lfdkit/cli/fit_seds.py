"""``lfdkit fit seds``: a globally stable SEDS dynamical system (seed 000 §4)."""

from __future__ import annotations

import argparse

import numpy as np

from lfdkit.core.demonstration import DemoSet

HELP = "SEDS: stable GMM dynamical system xdot = sum_k h_k(x) A_k (x - x*), trained by Levenberg-Marquardt or IPOPT"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--components", default="5", help="number of Gaussians K, or 'bic' (default 5)")
    p.add_argument("--max-components", type=int, default=15, help="largest K tried with 'bic' (default 15)")
    p.add_argument("--objective", choices=("mse", "likelihood"), default="mse", help="cost (default mse)")
    p.add_argument("--eig-lower", type=float, default=None, help="lower bound on the covariance eigenvalues")
    p.add_argument("--eig-upper", type=float, default=None, help="upper bound on the covariance eigenvalues")
    p.add_argument("--restarts", type=int, default=4, help="random restarts, the best is kept (default 4)")
    p.add_argument("--jobs", type=int, default=1, help="parallel restarts (default 1; -1 all cores)")
    p.add_argument("--max-iter", type=int, default=None,
                   help="solver iterations per restart (default: LM 500 / IPOPT 2000)")
    p.add_argument("--solver", choices=("auto", "lm", "ipopt", "trust-constr"), default="auto",
                   help="auto (default): Levenberg-Marquardt without eigenvalue bounds, IPOPT with them")
    p.add_argument("--stability-margin", default=None,
                   help="eps of A_k + A_k^T <= -2 eps I (normalised units), or 'auto' (default: the estimator's)")
    p.add_argument("--regularization", type=float, default=None,
                   help="ridge weight on the A_k (normalised units; default: the estimator's)")
    p.add_argument("--speed-weighting", type=float, default=0.0,
                   help="0..1 blend of plain (0) and speed-normalised (1) velocity MSE (default 0; LM solver only)")
    p.add_argument("--preprocess", choices=("none", "seed"), default="none",
                   help="'seed': shift, 150 ms smoothing, differentiation, truncation, 300 points (seed 000 §5.1.3)")


def fit(demos: DemoSet, args: argparse.Namespace):
    from lfdkit.core.preprocessing import differentiate, shift_to_origin
    from lfdkit.ds.seds import SEDS, bic_n_components, seed_preprocessing

    data_attractor = demos.attractor()  # where the raw demonstrations end, in the data's frame
    if args.preprocess == "seed":
        demos = seed_preprocessing()(demos)
    if not demos.has_velocities:
        demos = differentiate(demos)
    if demos.end_spread() > 1e-2 * max(float(np.ptp(demos.stacked("x"), axis=0).max()), 1e-12):
        demos = shift_to_origin(demos)
        print("demonstrations end at different points: shifted each to end at the origin (shift_to_origin)")
    if args.components == "bic":
        k = bic_n_components(demos, args.max_components, rng=args.seed, progress=True)
        print(f"BIC chose K = {k}")
    else:
        try:
            k = int(args.components)
        except ValueError:
            raise ValueError(f"--components must be an integer or 'bic', got {args.components!r}") from None
    bounds = None if args.eig_lower is None and args.eig_upper is None else (args.eig_lower, args.eig_upper)
    opts = None if args.max_iter is None else {"max_iter": args.max_iter}
    margin = args.stability_margin
    if margin is not None and margin != "auto":
        try:
            margin = float(margin)
        except ValueError:
            raise ValueError(f"--stability-margin must be a number or 'auto', got {margin!r}") from None
    model = SEDS(k, objective=args.objective, eig_bounds=bounds, n_restarts=args.restarts, solver=args.solver,
                 solver_options=opts, n_jobs=args.jobs, rng=args.seed, stability_margin=margin,
                 regularization=args.regularization,
                 speed_weighting=getattr(args, "speed_weighting", 0.0)).fit(demos)
    if "origin_offsets" in demos.meta:
        # trained on demonstrations shifted to end at the origin: express the model in the data's
        # frame so that `velocity(x)` and rollouts take raw positions (a translation keeps stability)
        model.attractor_ = np.asarray(model.attractor_, dtype=float) + data_attractor
        print(f"attractor in the data's frame: {np.array2string(model.attractor_, precision=4)}")
    stab = model.check_stability(100_000)
    print(f"SEDS K={k}: cost {model.cost_:.4g} ({model.solver_status_}, {model.n_iter_} iterations, "
          f"{model.fit_time_:.1f} s); Lyapunov check on 1e5 states: {stab['n_violations']} violations, "
          f"worst dV/dt / |x|^2 = {stab['worst']:.3g}")
    return model
