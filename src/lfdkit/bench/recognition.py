"""``lfdkit bench recognition``: online recognition accuracy and decision time (seed 003 §5.7)."""

from __future__ import annotations

import numpy as np

HELP = "online action recognition: reaching (3 actions x 2 objects) and LASA (30 shapes); accuracy, fraction observed"


def add_arguments(parser) -> None:
    from lfdkit.dmp.experiments import add_selection_arguments

    parser.add_argument("--n-test", type=int, default=50, help="test motions per action and object (reaching)")
    parser.add_argument("--rule", default="predictive", choices=("predictive", "first"),
                        help="predictive: continuations imagined from the current state at every sample (default); "
                             "first: one imagined path from the first state (evidence / margin rules)")
    parser.add_argument("--predictive", type=int, default=10, help="samples of each continuation (predictive rule)")
    parser.add_argument("--temperature", type=float, default=10.0, help="log-likelihood temperature (predictive rule)")
    parser.add_argument("--confidence", type=float, default=0.999, help="posterior at which to decide (predictive rule)")
    parser.add_argument("--metric", default="path", choices=("path", "time"),
                        help="first rule: distance to the nearest imagined point (path) or same time (time)")
    parser.add_argument("--evidence", type=float, default=0.3,
                        help="first rule: accumulated-evidence threshold (unit-free); 0 uses the ratio --margin rule")
    parser.add_argument("--margin", type=float, default=0.5, help="first rule: ratio margin (with --evidence 0)")
    parser.add_argument("--lasa", default="all", help="LASA shapes: all, none, or comma-separated names")
    add_selection_arguments(parser, hidden="5,10,15", restarts=2)


def _summary(results, truths) -> dict:
    ok = [(r.action, r.object) == t for r, t in zip(results, truths)]
    frac = [r.fraction_observed for r in results]
    dec = [r.decided for r in results]
    return {"accuracy": float(np.mean(ok)), "mean_fraction_observed": float(np.mean(frac)),
            "decided": float(np.mean(dec)), "n": len(results),
            "accuracy_decided": float(np.mean([o for o, d in zip(ok, dec) if d])) if any(dec) else float("nan"),
            "median_fraction_observed": float(np.median(frac))}


def _recognizer(library, objects, args, training):
    from lfdkit.recognition import OnlineRecognizer

    if args.rule == "predictive":
        rec = OnlineRecognizer(library, objects, predictive=args.predictive, temperature=args.temperature,
                               confidence=args.confidence, min_steps=3)
        return rec.calibrate(training)
    if args.evidence > 0:
        return OnlineRecognizer(library, objects, metric=args.metric, evidence=args.evidence, min_steps=3)
    return OnlineRecognizer(library, objects, metric=args.metric, margin=args.margin, min_steps=3)


def _settings(args) -> dict:
    if args.rule == "predictive":
        return {"rule": "predictive", "predictive": args.predictive, "temperature": args.temperature,
                "confidence": args.confidence}
    return {"rule": "first", "metric": args.metric, "evidence": args.evidence, "margin": args.margin}


def run(args) -> dict:
    from lfdkit.datasets.reaching import ACTIONS, reaching_test_set, reaching_training_set
    from lfdkit.dmp.experiments import fit_reaching_cldmp
    objects = {"left": np.array([-0.1, 0.0, 0.0]), "right": np.array([0.1, 0.0, 0.0])}
    train = {a: reaching_training_set(a, rng=args.seed) for a in ACTIONS}
    library = {a: fit_reaching_cldmp(train[a], args, progress=False).model for a in ACTIONS}
    rec = _recognizer(library, objects, args, train)
    results, truths = [], []
    for i, a in enumerate(ACTIONS):
        for j, (oname, opos) in enumerate(objects.items()):
            # seeds 100+ were used to choose the rule's settings; these are fresh motions
            test = reaching_test_set(a, n=args.n_test, object_position=opos, rng=200 + 10 * i + j)
            for d in test:
                results.append(rec.recognize(d.x, dt=float(test.dt)))
                truths.append((a, oname))
    out = {"settings": _settings(args), "reaching": _summary(results, truths)}
    if getattr(rec, "sigma_", None) is not None:
        out["reaching"]["sigma_m"] = rec.sigma_
    print(f"reaching (6 classes): accuracy {out['reaching']['accuracy']:.3f}, decided at "
          f"{100 * out['reaching']['mean_fraction_observed']:.1f} % observed on average "
          f"({100 * out['reaching']['decided']:.0f} % decided)", flush=True)
    if args.lasa != "none":
        out["lasa"] = _lasa(args)
    return out


def _lasa(args) -> dict:
    from lfdkit.datasets import lasa_names, load_lasa
    from lfdkit.dmp.experiments import fit_lasa_cldmp

    names = lasa_names() if args.lasa == "all" else args.lasa.split(",")
    data = {n: load_lasa(n) for n in names}
    train = {n: d.select(range(4)).subsample(10) for n, d in data.items()}
    library = {n: fit_lasa_cldmp(d.select(range(4)), args).model for n, d in data.items()}
    rec = _recognizer(library, {"origin": np.zeros(2)}, args, train)
    results, truths = [], []
    for n, d in data.items():
        for demo in d.demos[4:]:
            obs = demo.take(slice(None, None, 10))  # every 10th sample: 100 per motion, like the reaching set
            results.append(rec.recognize(obs.x, dt=float(d.dt) * 10, xdot0=obs.xdot[0]))
            truths.append((n, "origin"))
    out = _summary(results, truths)
    if getattr(rec, "sigma_", None) is not None:
        out["sigma_mm"] = rec.sigma_
    print(f"LASA ({len(names)} classes): accuracy {out['accuracy']:.3f}, decided at "
          f"{100 * out['mean_fraction_observed']:.1f} % observed on average ({100 * out['decided']:.0f} % decided)",
          flush=True)
    return out
