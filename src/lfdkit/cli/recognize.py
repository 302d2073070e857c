"""``lfdkit recognize --library MODEL... --observed DATA``: online action recognition (METU 2010 §5.7).

Wire into ``lfdkit.cli.main`` with ``add_parser(subparsers)``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from lfdkit.cli.options import positive_int


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("recognize", help="recognise observed motions online with learned DMP models")
    p.add_argument("--library", nargs="+", required=True, metavar="MODEL",
                   help="model files; the action name is the file stem or NAME=FILE")
    p.add_argument("--observed", required=True, metavar="DATA", help="DATA with the observed motions")
    p.add_argument("--demos", default=None, help="1-based indices of the observed motions to recognise (default: all)")
    p.add_argument("--subsample", type=int, default=1, help="observe every N-th sample (default 1)")
    p.add_argument("--object", action="append", default=None, metavar="NAME=X,Y[,Z]",
                   help="candidate object/goal (repeatable; default: the origin)")
    p.add_argument("--threshold", type=float, default=float("inf"), help="largest accepted mean path error")
    p.add_argument("--margin", type=float, default=0.5, help="runner-up error must be (1+margin) x larger")
    p.add_argument("--metric", default="path", choices=("path", "time"),
                   help="distance to the nearest imagined point (path, default) or the same-time point (time)")
    p.add_argument("--evidence", type=float, default=0.3,
                   help="accumulated-evidence threshold (unit-free, default 0.3); 0 uses the --margin rule")
    p.add_argument("--predictive", type=positive_int, default=0, metavar="H",
                   help="predictive rule: continuations of H samples from the current state (needs --sigma); 0 = off")
    p.add_argument("--sigma", type=float, default=None,
                   help="predictive rule: error scale per coordinate (data units; OnlineRecognizer.fit on training data "
                        "gives it)")
    p.add_argument("--temperature", type=float, default=10.0, help="predictive rule: log-likelihood temperature")
    p.add_argument("--confidence", type=float, default=0.999, help="predictive rule: posterior at which to decide")
    p.add_argument("--calibrate", nargs="+", default=None, metavar="NAME=DATA",
                   help="predictive rule: training data of each action (e.g. Angle=lasa:Angle); sets the error "
                        "scales from the models' own residuals (OnlineRecognizer.fit) instead of --sigma")
    p.add_argument("--calibrate-demos", default=None, metavar="DEMOS",
                   help="1-based demo indices of every --calibrate set, e.g. 1,2,3,4 (default: all)")
    p.add_argument("--calibrate-subsample", type=positive_int, default=1, metavar="N",
                   help="keep every N-th sample of the --calibrate sets (default 1)")
    p.add_argument("--first-weight", type=float, default=0.0,
                   help="predictive rule: weight of the evidence of the path imagined from the first state "
                        "(0 = off; lfdkit bench recognition uses 0.5 on LASA; needs --calibrate)")
    p.add_argument("--first-library", nargs="+", default=None, metavar="MODEL",
                   help="predictive rule: models imagining the first-state path, NAME=FILE or FILE with the "
                        "action as stem (e.g. open-loop DMPs; default: the --library models)")
    p.add_argument("--log-margin", type=float, default=0.0,
                   help="predictive rule: decide when the best log-likelihood leads the runner-up by this much "
                        "(0 = use --confidence)")
    p.add_argument("--shrinkage", type=float, default=1.0,
                   help="predictive rule: per-action error scales shrunk towards the pooled one (1 = pooled only; "
                        "below 1 needs --calibrate)")
    p.set_defaults(func=cmd_recognize)
    return p


def cmd_recognize(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.recognition import OnlineRecognizer

    from lfdkit.datasets import load_demos

    library = _named_models(args.library, "--library")
    first_library = _named_models(args.first_library, "--first-library") if args.first_library else None
    training = {}
    for item in args.calibrate or []:
        name, sep, spec = item.partition("=")
        if not sep or not name or name not in library:
            raise ValueError(f"--calibrate takes NAME=DATA with NAME one of the library's actions {sorted(library)}, "
                             f"got {item!r}")
        training[name] = load_demos(spec, args.calibrate_demos, args.calibrate_subsample)
    demos = load_demos(args.observed, args.demos, args.subsample)
    objects = {}
    for item in args.object or []:
        name, _, coords = item.partition("=")
        try:
            objects[name] = np.array([float(c) for c in coords.split(",")])
        except ValueError:
            raise ValueError(f"--object must look like NAME=X,Y[,Z], got {item!r}") from None
    if not objects:
        objects = {"origin": np.zeros(demos.n_dims)}
    if args.predictive > 0 and args.sigma is None and not training:
        raise ValueError("--predictive needs --sigma (the error scale of the continuations, data units) or --calibrate")
    if (args.first_weight > 0 or args.shrinkage < 1.0) and not training:
        raise ValueError("--first-weight and --shrinkage below 1 need --calibrate (training data of every action)")
    if training and args.predictive <= 0:
        raise ValueError("--calibrate, --first-weight, --log-margin and --shrinkage belong to the predictive rule: "
                         "add --predictive H")
    rec = OnlineRecognizer(library=library, objects=objects, threshold=args.threshold, margin=args.margin,
                           metric=args.metric,
                           evidence=args.evidence if args.evidence > 0 else None,
                           predictive=args.predictive if args.predictive > 0 else None, sigma=args.sigma,
                           temperature=args.temperature, confidence=args.confidence, first_weight=args.first_weight,
                           log_margin=args.log_margin if args.log_margin > 0 else None, shrinkage=args.shrinkage,
                           first_library=first_library)
    rec.fit(training or None)
    if training:
        print(f"calibrated on {sum(len(d) for d in training.values())} demonstrations: sigma {rec.sigma_:.4g}, "
              f"first-state sigma {rec.sigma_first_:.4g} ({demos.units})")
    numbers = [int(k) for k in args.demos.split(",") if k.strip()] if args.demos else range(1, len(demos) + 1)
    for i, d in zip(numbers, demos):
        r = rec.recognize(d.x, dt=float(demos.dt), xdot0=None if d.xdot is None else d.xdot[0])
        state = f"decided at {100 * r.fraction_observed:.0f}% observed" if r.decided else "undecided (best at the end)"
        print(f"demo {i}: {r.action} -> {r.object}  confidence {r.confidence:.2f}  {state}")
    return 0


def _named_models(items: list[str], flag: str) -> dict:
    """``NAME=FILE`` or ``FILE`` (the action is the file stem) -> {name: loaded model}."""
    import lfdkit

    out = {}
    for item in items:
        name, _, path = item.rpartition("=")
        name = name or Path(path).stem
        if name in out:
            raise ValueError(f"{flag} names action {name!r} twice")
        out[name] = lfdkit.load(path)
    return out
