"""``lfdkit recognize --library MODEL... --observed DATA``: online action recognition (seed 003 §5.7).

Wire into ``lfdkit.cli.main`` with ``add_parser(subparsers)``.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("recognize", help="recognise observed motions online with learned DMP models")
    p.add_argument("--library", nargs="+", required=True, metavar="MODEL",
                   help="model files; the action name is the file stem or NAME=FILE")
    p.add_argument("--observed", required=True, metavar="DATA", help="DATA with the observed motions")
    p.add_argument("--object", action="append", default=None, metavar="NAME=X,Y[,Z]",
                   help="candidate object/goal (repeatable; default: the origin)")
    p.add_argument("--threshold", type=float, default=float("inf"), help="largest accepted mean path error")
    p.add_argument("--margin", type=float, default=0.5, help="runner-up error must be (1+margin) x larger")
    p.add_argument("--metric", default="path", choices=("path", "time"),
                   help="distance to the nearest imagined point (path, default) or the same-time point (time)")
    p.add_argument("--evidence", type=float, default=0.3,
                   help="accumulated-evidence threshold (unit-free, default 0.3); 0 uses the --margin rule")
    p.add_argument("--predictive", type=int, default=0, metavar="H",
                   help="predictive rule: continuations of H samples from the current state (needs --sigma); 0 = off")
    p.add_argument("--sigma", type=float, default=None,
                   help="predictive rule: error scale per coordinate (data units; OnlineRecognizer.calibrate gives it)")
    p.add_argument("--temperature", type=float, default=10.0, help="predictive rule: log-likelihood temperature")
    p.add_argument("--confidence", type=float, default=0.999, help="predictive rule: posterior at which to decide")
    p.set_defaults(func=cmd_recognize)
    return p


def cmd_recognize(args: argparse.Namespace) -> int:
    import numpy as np

    import lfdkit
    from lfdkit.recognition import OnlineRecognizer

    from .main import load_demos

    library = {}
    for item in args.library:
        name, _, path = item.rpartition("=")
        library[name or Path(path).stem] = lfdkit.load(path)
    demos = load_demos(args.observed)
    objects = {}
    for item in args.object or []:
        name, _, coords = item.partition("=")
        try:
            objects[name] = np.array([float(c) for c in coords.split(",")])
        except ValueError:
            raise ValueError(f"--object must look like NAME=X,Y[,Z], got {item!r}") from None
    if not objects:
        objects = {"origin": np.zeros(demos.n_dims)}
    if args.predictive > 0 and args.sigma is None:
        raise ValueError("--predictive needs --sigma (the error scale of the continuations, data units)")
    rec = OnlineRecognizer(library, objects, threshold=args.threshold, margin=args.margin, metric=args.metric,
                           evidence=args.evidence if args.evidence > 0 else None,
                           predictive=args.predictive if args.predictive > 0 else None, sigma=args.sigma,
                           temperature=args.temperature, confidence=args.confidence)
    for i, d in enumerate(demos):
        r = rec.recognize(d.x, dt=float(demos.dt), xdot0=None if d.xdot is None else d.xdot[0])
        state = f"decided at {100 * r.fraction_observed:.0f}% observed" if r.decided else "undecided (best at the end)"
        print(f"demo {i + 1}: {r.action} -> {r.object}  confidence {r.confidence:.2f}  {state}")
    return 0
