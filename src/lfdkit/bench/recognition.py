"""``lfdkit bench recognition``: online recognition accuracy and decision time (seed 003 §5.7)."""

from __future__ import annotations

import numpy as np

HELP = "online action recognition: reaching (3 actions x 2 objects) and LASA (30 shapes); accuracy, fraction observed"


def add_arguments(parser) -> None:
    from lfdkit.dmp.experiments import add_selection_arguments

    parser.add_argument("--n-test", type=int, default=50, help="test motions per action and object (reaching)")
    parser.add_argument("--metric", default="path", choices=("path", "time"),
                        help="per-sample distance: nearest imagined point (path) or same time (time)")
    parser.add_argument("--evidence", type=float, default=0.3,
                        help="accumulated-evidence threshold (unit-free); 0 uses the ratio --margin rule")
    parser.add_argument("--margin", type=float, default=0.5, help="ratio rule margin (with --evidence 0)")
    parser.add_argument("--lasa", default="all", help="LASA shapes: all, none, or comma-separated names")
    add_selection_arguments(parser, hidden="5,10,15", restarts=2)


def _summary(results, truths) -> dict:
    ok = [(r.action, r.object) == t for r, t in zip(results, truths)]
    return {"accuracy": float(np.mean(ok)), "mean_fraction_observed": float(np.mean([r.fraction_observed for r in results])),
            "decided": float(np.mean([r.decided for r in results])), "n": len(results)}


def _recognizer(library, objects, args):
    from lfdkit.recognition import OnlineRecognizer

    if args.evidence > 0:
        return OnlineRecognizer(library, objects, metric=args.metric, evidence=args.evidence, min_steps=3)
    return OnlineRecognizer(library, objects, metric=args.metric, margin=args.margin, min_steps=3)


def run(args) -> dict:
    from lfdkit.datasets.reaching import ACTIONS, reaching_test_set, reaching_training_set
    from lfdkit.dmp.experiments import fit_reaching_cldmp
    objects = {"left": np.array([-0.1, 0.0, 0.0]), "right": np.array([0.1, 0.0, 0.0])}
    library = {a: fit_reaching_cldmp(reaching_training_set(a, rng=args.seed), args, progress=False).model for a in ACTIONS}
    rec = _recognizer(library, objects, args)
    results, truths = [], []
    for i, a in enumerate(ACTIONS):
        for j, (oname, opos) in enumerate(objects.items()):
            # seeds 100+ were used to choose --evidence; these are fresh motions
            test = reaching_test_set(a, n=args.n_test, object_position=opos, rng=200 + 10 * i + j)
            for d in test:
                results.append(rec.recognize(d.x, dt=float(test.dt)))
                truths.append((a, oname))
    out = {"reaching": _summary(results, truths)}
    print(f"reaching (6 classes): accuracy {out['reaching']['accuracy']:.3f}, decided at "
          f"{100 * out['reaching']['mean_fraction_observed']:.1f} % observed on average", flush=True)
    if args.lasa != "none":
        out["lasa"] = _lasa(args)
    return out


def _lasa(args) -> dict:
    from lfdkit.datasets import lasa_names, load_lasa
    from lfdkit.dmp.experiments import fit_lasa_cldmp

    names = lasa_names() if args.lasa == "all" else args.lasa.split(",")
    data = {n: load_lasa(n) for n in names}
    library = {n: fit_lasa_cldmp(d.select(range(4)), args).model for n, d in data.items()}
    rec = _recognizer(library, {"origin": np.zeros(2)}, args)
    results, truths = [], []
    for n, d in data.items():
        for demo in d.demos[4:]:
            obs = demo.take(slice(None, None, 10))  # every 10th sample: 100 per motion, like the reaching set
            results.append(rec.recognize(obs.x, dt=float(d.dt) * 10, xdot0=obs.xdot[0]))
            truths.append((n, "origin"))
    out = _summary(results, truths)
    print(f"LASA ({len(names)} classes): accuracy {out['accuracy']:.3f}, decided at "
          f"{100 * out['mean_fraction_observed']:.1f} % observed on average", flush=True)
    return out
