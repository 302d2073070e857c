"""``lfdkit bench dmp-robustness``: Fig. 3.2/3.3 vs 5.9/5.10 of METU 2010 -- holds and restarts, DMP vs modified DMP."""

from __future__ import annotations

import numpy as np

HELP = "robustness (Fig. 3.2/3.3, 5.9/5.10): hold the end-effector, restart from demo points; DMP vs modified DMP"


def add_arguments(parser) -> None:
    from lfdkit.bench.dmp_common import add_selection_arguments

    parser.add_argument("--action", default="R")
    parser.add_argument("--plot", default=None, help="PNG prefix for the figures")
    add_selection_arguments(parser, hidden="5,10,15", n_init=2)


def _deviation(path: np.ndarray, ref: np.ndarray) -> float:
    """Mean distance from each point of ``path`` to the nearest point of ``ref`` (spatial deviation)."""
    d = np.linalg.norm(path[:, None, :] - ref[None, :, :], axis=2)
    return float(d.min(axis=1).mean())


def run(args) -> dict:
    from lfdkit.datasets.reaching import reaching_training_set
    from lfdkit.core.demonstration import DemoSet
    from lfdkit.core.perturbations import Hold
    from lfdkit.dmp import DMP
    from lfdkit.bench.dmp_common import fit_reaching_cldmp

    train = reaching_training_set(args.action, rng=args.seed)
    cl = fit_reaching_cldmp(train, args, progress=False).model
    demo = train[0]
    goal = cl.goal_for(np.zeros(3))
    dmp = DMP(n_basis=20, stiffness=float(cl.stiffness_[0]), cutoff_hz=10.0).fit(DemoSet((demo,), dt=train.dt),
                                                                                 goals=goal[None])
    dt, T = 0.01, 300
    models = {"dmp": lambda **kw: dmp.rollout(goal=goal, dt=dt, n_steps=T, **kw).x[0],
              "modified": lambda **kw: cl.rollout(kw.pop("x0", demo.x[0]), goal, dt=dt, n_steps=T, **kw).x[0]}
    ref = {m: f(x0=demo.x[0]) for m, f in models.items()}
    rec = {"action": args.action, "units": "cm", "hold": {}, "restart": {}}
    paths = {"hold": {}, "restart": {}}
    for m, f in models.items():
        rec["hold"][m] = {}
        for start in (0.2, 0.4):
            for dur in (0.2, 0.5, 1.0):
                p = f(x0=demo.x[0], perturbations=[Hold(start, dur)])
                rec["hold"][m][f"t{start}_d{dur}"] = 100 * _deviation(p, ref[m])
                paths["hold"][(m, start, dur)] = p
        rec["restart"][m] = {}
        v = np.gradient(demo.x, demo.t, axis=0)
        for k in (20, 40, 60):
            for vel in ("own", "zero"):
                p = f(x0=demo.x[k], xdot0=v[k] if vel == "own" else np.zeros(3))
                rec["restart"][m][f"k{k}_{vel}"] = 100 * _deviation(p, ref[m])
                paths["restart"][(m, k, vel)] = p
    for kind in ("hold", "restart"):
        for m in models:
            vals = list(rec[kind][m].values())
            rec[kind][m]["mean"] = float(np.mean(vals))
        print(f"{kind:>8}: mean deviation from the unperturbed path  DMP {rec[kind]['dmp']['mean']:.2f} cm, "
              f"modified DMP {rec[kind]['modified']['mean']:.2f} cm")
    if args.plot:
        from lfdkit.viz import new_figure, save_figure

        for kind in ("hold", "restart"):
            fig = new_figure(figsize=(10, 4.5))
            for i, m in enumerate(models):
                ax = fig.add_subplot(1, 2, i + 1)
                ax.plot(ref[m][:, 0], ref[m][:, 2], "k-", lw=2, label="unperturbed")
                for key, p in paths[kind].items():
                    if key[0] == m:
                        ax.plot(p[:, 0], p[:, 2], lw=1, label=str(key[1:]))
                ax.set_title(f"{m} DMP: {kind}")
                ax.set_xlabel("x [m] (left/right)")
                ax.set_ylabel("z [m] (distance)")
                ax.legend(fontsize=6)
            rec[f"figure_{kind}"] = str(save_figure(fig, f"{args.plot}-{kind}.png"))
    return rec
