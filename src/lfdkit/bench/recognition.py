"""``lfdkit bench recognition``: online recognition accuracy and decision time (METU 2010 §5.7)."""

from __future__ import annotations

import numpy as np

LASA_STIFFNESS = 10.0
LASA_FIRST_WEIGHT = 0.5
LASA_LOG_MARGIN = 2.5
LASA_SHRINKAGE = 0.25
"""LASA settings: stiffness of the closed-loop DMPs and the predictive rule's options, chosen by
leave-one-out on the training demonstrations 1-4 (models trained on three, the fourth recognised;
never on the test demonstrations 5-7).  Per-action noise scales shrunk a quarter of the way to the
pooled one (shrinkage 0.25), first-state weight 0.5 and log margin 2.5: leave-one-out accuracy
0.900 at 29.8 % observed (the earlier pooled setting, shrinkage 1 / first weight 1 / margin 3:
0.883 at 36.4 %), the most accurate grid point deciding before 30 % on average.

The first-state path is imagined by an open-loop DMP per shape (``--lasa-first-model``,
default ``dmp-optimization``: the single-demonstration DMP that best reproduces the
training set, METU 2010 §5.5, 20 basis functions, the same K), the continuations by the closed-loop DMP.
Chosen by the same leave-one-out on demos 1-4 with the settings above: first-state path by
the closed-loop DMP 0.900 at 29.8 % observed, by DMP averaging 0.950 at 22.3 %, by DMP
optimization 0.967 at 21.7 %.  The rollout refinement of the closed-loop DMPs
(``--lasa-refine on``) gives the same leave-one-out accuracy, 0.967, deciding at 18.0 %; it is off by
default (no accuracy gain on the leave-one-out)."""

LASA_FIRST_MODELS = ("dmp-optimization", "dmp-averaging", "cldmp")

HELP = "online action recognition: reaching (3 actions x 2 objects) and LASA (30 shapes); accuracy, fraction observed"


def add_arguments(parser) -> None:
    from lfdkit.bench.dmp_common import add_selection_arguments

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
    parser.add_argument("--lasa-stiffness", type=float, default=LASA_STIFFNESS,
                        help="LASA: stiffness K of the closed-loop DMPs (0 = Algorithm 1, which picks K = 2 on most shapes)")
    parser.add_argument("--lasa-first-weight", type=float, default=LASA_FIRST_WEIGHT,
                        help="LASA, predictive rule: weight of the first-state rollout evidence (0 = off)")
    parser.add_argument("--lasa-log-margin", type=float, default=LASA_LOG_MARGIN,
                        help="LASA, predictive rule: log-likelihood margin over the runner-up to decide "
                             "(0 = use --confidence like the reaching part)")
    parser.add_argument("--lasa-shrinkage", type=float, default=LASA_SHRINKAGE,
                        help="LASA, predictive rule: per-shape noise scales shrunk towards the pooled one "
                             "(0 = each shape's own, 1 = pooled only)")
    parser.add_argument("--lasa-refine", default="off", choices=("on", "off"),
                        help="LASA: rollout refinement of the closed-loop DMPs (RolloutRefinement defaults; off by default)")
    parser.add_argument("--lasa-first-model", default=LASA_FIRST_MODELS[0], choices=LASA_FIRST_MODELS,
                        help="LASA, predictive rule: model imagining the path from the first observed state "
                             "(default dmp-optimization; cldmp = the closed-loop DMP of the library)")
    add_selection_arguments(parser, hidden="5,10,15", n_init=2)


def _summary(results, truths) -> dict:
    ok = [(r.action, r.object) == t for r, t in zip(results, truths)]
    frac = [r.fraction_observed for r in results]
    dec = [r.decided for r in results]
    return {"accuracy": float(np.mean(ok)), "mean_fraction_observed": float(np.mean(frac)),
            "decided": float(np.mean(dec)), "n": len(results),
            "accuracy_decided": float(np.mean([o for o, d in zip(ok, dec) if d])) if any(dec) else float("nan"),
            "median_fraction_observed": float(np.median(frac))}


def _recognizer(library, objects, args, training, first_weight=0.0, log_margin=0.0, shrinkage=1.0, first_library=None):
    from lfdkit.recognition import OnlineRecognizer

    if args.rule == "predictive":
        rec = OnlineRecognizer(library=library, objects=objects, predictive=args.predictive,
                               temperature=args.temperature, confidence=args.confidence, min_steps=3,
                               first_weight=first_weight, log_margin=log_margin if log_margin > 0 else None,
                               shrinkage=shrinkage, first_library=first_library)
        return rec.fit(training)
    if args.evidence > 0:
        return OnlineRecognizer(library=library, objects=objects, metric=args.metric, evidence=args.evidence,
                                min_steps=3).fit()
    return OnlineRecognizer(library=library, objects=objects, metric=args.metric, margin=args.margin,
                            min_steps=3).fit()


def _settings(args) -> dict:
    if args.rule == "predictive":
        return {"rule": "predictive", "predictive": args.predictive, "temperature": args.temperature,
                "confidence": args.confidence}
    return {"rule": "first", "metric": args.metric, "evidence": args.evidence, "margin": args.margin}


def run(args) -> dict:
    from lfdkit.datasets.reaching import ACTIONS, reaching_test_set, reaching_training_set
    from lfdkit.bench.dmp_common import fit_reaching_cldmp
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
    from lfdkit.bench.dmp_common import fit_lasa_cldmp

    names = lasa_names() if args.lasa == "all" else args.lasa.split(",")
    data = {n: load_lasa(n) for n in names}
    train = {n: d.select(range(4)).subsample(10) for n, d in data.items()}
    library = {n: fit_lasa_cldmp(d.select(range(4)), args,
                                 stiffness=args.lasa_stiffness if args.lasa_stiffness > 0 else None,
                                 refine=args.lasa_refine == "on").model for n, d in data.items()}
    first_library = _first_library(data, library, args.lasa_first_model)
    rec = _recognizer(library, {"origin": np.zeros(2)}, args, train, first_weight=args.lasa_first_weight,
                      log_margin=args.lasa_log_margin, shrinkage=args.lasa_shrinkage, first_library=first_library)
    results, truths = [], []
    for n, d in data.items():
        for demo in d.demos[4:]:
            obs = demo.take(slice(None, None, 10))  # every 10th sample: 100 per motion, like the reaching set
            results.append(rec.recognize(obs.x, dt=float(d.dt) * 10, xdot0=obs.xdot[0]))
            truths.append((n, "origin"))
    out = _summary(results, truths)
    if args.rule == "predictive":
        out["settings"] = {"stiffness": args.lasa_stiffness, "first_weight": args.lasa_first_weight, "log_margin": args.lasa_log_margin,
                           "shrinkage": args.lasa_shrinkage, "first_model": args.lasa_first_model,
                           "refine": args.lasa_refine}
    if getattr(rec, "sigma_", None) is not None:
        out["sigma_mm"] = rec.sigma_
        out["sigma_first_mm"] = rec.sigma_first_
    multi = [(r.action, r.object) == t for r, t in zip(results, truths) if t[0].startswith("Multi_Models")]
    if multi:  # their demonstrations 5-7 mostly start where demonstrations 1-4 never went
        out["accuracy_multi_models"] = float(np.mean(multi))
        single = [(r.action, r.object) == t for r, t in zip(results, truths) if not t[0].startswith("Multi_Models")]
        out["accuracy_single_pattern"] = float(np.mean(single))
    out["nearest_demo_accuracy_full_motion"] = nearest_demo_accuracy(data)
    out["wrong"] = [f"{t[0]} -> {r.action} at {100 * r.fraction_observed:.0f} %" for r, t in zip(results, truths)
                    if (r.action, r.object) != t]
    print(f"LASA ({len(names)} classes): accuracy {out['accuracy']:.3f}, decided at "
          f"{100 * out['mean_fraction_observed']:.1f} % observed on average ({100 * out['decided']:.0f} % decided); "
          f"offline nearest training demonstration (whole motion) {out['nearest_demo_accuracy_full_motion']:.3f}",
          flush=True)
    return out


def _first_library(data: dict, library: dict, kind: str) -> dict | None:
    """Per-shape models imagining the first-state path (``--lasa-first-model``), trained on demos 1-4."""
    from lfdkit.dmp import DMP

    if kind == "cldmp":
        return None
    multi = "optimization" if kind == "dmp-optimization" else "averaging"
    return {n: DMP(n_basis=20, stiffness=float(library[n].stiffness_[0]), multi=multi).fit(d.select(range(4)))
            for n, d in data.items()}


def nearest_demo_accuracy(data: dict, n_train: int = 4) -> float:
    """Offline reference for the LASA protocol: each test demonstration (index >= ``n_train``), *whole*,
    labelled with the shape of the training demonstration (index < ``n_train``, any shape) at the
    smallest time-aligned mean distance (:func:`~lfdkit.dmp.mean_path_error`; a shorter training
    demonstration holds its last point).

    No model and no early decision: what the training demonstrations alone tell apart.  On LASA it is
    0.889 (80 of 90): the Multi_Models shapes hold two patterns each, and demos 5-7 of three of them
    follow a pattern that none of their demos 1-4 shows.
    """
    from lfdkit.dmp import mean_path_error

    train = [(n, d.demos[j].x) for n, d in data.items() for j in range(min(n_train, len(d.demos)))]
    ok = []
    for n, d in data.items():
        for demo in d.demos[n_train:]:
            errs = [mean_path_error(y, demo.x) for _, y in train]
            ok.append(train[int(np.argmin(errs))][0] == n)
    return float(np.mean(ok))
