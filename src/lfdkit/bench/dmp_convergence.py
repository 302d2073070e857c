"""``lfdkit bench dmp-convergence``: Fig. 5.4 of METU 2010 -- diverged rollouts of 1000 random starts vs training-set size."""

from __future__ import annotations

import numpy as np

HELP = "Fig. 5.4: diverged closed-loop DMP rollouts (1000 random starts, >5 cm after 1.5 s) vs training size"


def add_arguments(parser) -> None:
    from lfdkit.bench.dmp_common import add_selection_arguments

    parser.add_argument("--sizes", default="15,30,45,60,75,90,105,120,135", help="training-set sizes")
    parser.add_argument("--actions", default="R,D,L")
    parser.add_argument("--n-starts", type=int, default=1000)
    parser.add_argument("--dead-zone", type=float, default=0.0, help="forcing off within this radius (m) of the goal")
    # 27 selections: a reduced Algorithm 2 grid (sizes 5, 10, 15 x 2 restarts) keeps the run in minutes
    add_selection_arguments(parser, hidden="5,10,15", n_init=2)


def run(args) -> dict:
    from lfdkit.datasets.reaching import random_starts, reaching_training_set
    from lfdkit.bench.dmp_common import fit_reaching_cldmp
    from lfdkit.dmp import final_distance

    rng = np.random.default_rng(args.seed)
    records = []
    starts = random_starts(args.n_starts, rng)
    for a in args.actions.split(","):
        full = reaching_training_set(a, rng=args.seed)
        order = rng.permutation(len(full))
        for size in [int(s) for s in args.sizes.split(",")]:
            idx = np.sort(order[:size])
            train = full.select(idx).replace(meta={**full.meta, "objects": full.meta["objects"][idx]})
            sel = fit_reaching_cldmp(train, args, progress=False)
            model = sel.model
            res = model.rollout(starts, model.goal_for(np.zeros(3)), dt=0.01, duration=1.5, dead_zone=args.dead_zone)
            d = final_distance(res)
            diverged = int(np.sum(res.diverged | ~np.isfinite(d) | (d > 0.05)))
            records.append({"action": a, "train_size": size, "diverged": diverged,
                            "median_final_distance_m": float(np.nanmedian(d)),
                            "hidden": int(model.n_hidden), "stiffness": float(model.stiffness_[0])})
            print(f"action {a} train {size:4d}: diverged {diverged:4d} / {args.n_starts}  (hidden {model.n_hidden})",
                  flush=True)
    return {"records": records, "n_starts": args.n_starts, "threshold_m": 0.05, "horizon_s": 1.5,
            "dead_zone_m": args.dead_zone, "hidden_sizes": args.hidden, "n_init": args.n_init,
            "ridge": args.ridge}
