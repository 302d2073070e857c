"""``lfdkit bench dmp-generalization``: Table 5.1 of METU 2010 -- modified DMP vs DMP (optimization, averaging)."""

from __future__ import annotations

import numpy as np

HELP = "Table 5.1: mean/std path distance to test trajectories, modified DMP vs DMP baselines (reaching + LASA)"


def add_arguments(parser) -> None:
    from lfdkit.bench.dmp_common import add_selection_arguments

    parser.add_argument("--actions", default="R,D,L")
    parser.add_argument("--n-basis", type=int, default=20)
    parser.add_argument("--lasa", default="all", help="LASA shapes: all, none, or comma-separated names")
    parser.add_argument("--lasa-refine", default="on", choices=("on", "off"),
                        help="LASA: rollout refinement of the closed-loop DMPs (RolloutRefinement defaults; on by default)")
    parser.add_argument("--lasa-stiffness", type=float, default=0.0,
                        help="LASA: stiffness K of every model (0 = Algorithm 1, default; the recognition bench uses 10)")
    add_selection_arguments(parser)


def _row(errs: dict) -> dict:
    return {k: {"mean": float(np.mean(v)), "std": float(np.std(v))} for k, v in errs.items()}


def run(args) -> dict:
    from lfdkit.datasets.reaching import reaching_test_set, reaching_training_set
    from lfdkit.dmp import DMP
    from lfdkit.bench.dmp_common import fit_reaching_cldmp, path_errors

    methods = ("modified", "optimization", "averaging")
    rec = {"reaching": {}, "units": "cm",
           "published_overall": {"modified": 3.09, "optimization": 4.19, "averaging": 3.99}}  # METU 2010 Table 5.1
    allerr = {m: [] for m in methods}
    for a in [] if args.actions == "none" else args.actions.split(","):
        train = reaching_training_set(a, rng=args.seed)
        test = reaching_test_set(a, rng=args.seed + 1)
        sel = fit_reaching_cldmp(train, args, progress=False)
        model = sel.model
        goal = model.goal_for(np.zeros(3))
        kw = dict(n_basis=args.n_basis, stiffness=float(model.stiffness_[0]), cutoff_hz=10.0)
        opt = DMP(multi="optimization", **kw).fit(train)
        avg = DMP(multi="averaging", **kw).fit(train)
        errs = {"modified": 100 * path_errors(model, test, goal), "optimization": 100 * path_errors(opt, test, goal),
                "averaging": 100 * path_errors(avg, test, goal)}
        rec["reaching"][a] = _row(errs)
        for m in methods:
            allerr[m].extend(errs[m])
        print(f"action {a}: " + "  ".join(f"{m} {np.mean(errs[m]):.2f} +- {np.std(errs[m]):.2f} cm" for m in methods),
              flush=True)
    if not allerr["modified"]:
        rec["lasa"] = _lasa(args)
        return rec
    rec["reaching"]["all"] = _row(allerr)
    best_base = min(rec["reaching"]["all"]["optimization"]["mean"], rec["reaching"]["all"]["averaging"]["mean"])
    rec["reaching"]["improvement_vs_best_baseline"] = 1.0 - rec["reaching"]["all"]["modified"]["mean"] / best_base
    print("all actions: " + "  ".join(f"{m} {rec['reaching']['all'][m]['mean']:.2f} +- {rec['reaching']['all'][m]['std']:.2f}"
                                      for m in methods) + f"  (improvement {100 * rec['reaching']['improvement_vs_best_baseline']:.0f} %)")
    if args.lasa != "none":
        rec["lasa"] = _lasa(args)
    return rec


def _lasa(args) -> dict:
    from lfdkit.datasets import lasa_names, load_lasa
    from lfdkit.dmp import DMP
    from lfdkit.bench.dmp_common import fit_lasa_cldmp, path_errors

    names = lasa_names() if args.lasa == "all" else args.lasa.split(",")
    out = {"units": "mm", "shapes": {}}
    allerr = {"modified": [], "optimization": [], "averaging": []}
    labels = []  # shape of every test demonstration
    for name in names:
        demos = load_lasa(name)
        train, test = demos.select(range(4)), demos.select(range(4, len(demos)))
        model = fit_lasa_cldmp(train, args, stiffness=args.lasa_stiffness if args.lasa_stiffness > 0 else None,
                               refine=args.lasa_refine == "on").model
        kw = dict(n_basis=args.n_basis, stiffness=float(model.stiffness_[0]))
        goal = np.zeros(demos.n_dims)
        errs = {"modified": path_errors(model, test, goal),
                "optimization": path_errors(DMP(multi="optimization", **kw).fit(train), test, goal),
                "averaging": path_errors(DMP(multi="averaging", **kw).fit(train), test, goal)}
        out["shapes"][name] = {k: float(np.mean(v)) for k, v in errs.items()}
        for k in allerr:
            allerr[k].extend(errs[k])
        labels.extend([name] * len(test))
        print(f"LASA {name:>14}: " + "  ".join(f"{k} {np.mean(v):7.2f}" for k, v in errs.items()) + " mm", flush=True)
    out["all"] = _row(allerr)
    single = [i for i, n in enumerate(labels) if not n.startswith("Multi_Models")]
    out["single_pattern"] = _row({k: np.asarray(v)[single] for k, v in allerr.items()})
    out["stiffness"] = "Algorithm 1" if args.lasa_stiffness <= 0 else float(args.lasa_stiffness)
    out["refine"] = args.lasa_refine
    print("LASA all: " + "  ".join(f"{k} {out['all'][k]['mean']:.2f}" for k in allerr) + " mm;  single-pattern shapes: "
          + "  ".join(f"{k} {out['single_pattern'][k]['mean']:.2f}" for k in allerr) + " mm", flush=True)
    return out
