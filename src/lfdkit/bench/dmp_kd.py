"""``lfdkit bench dmp-kd``: Algorithm 1 / Fig. 5.3 of METU 2010 -- forcing work vs K per reaching action (published: 10, 26, 10)."""

from __future__ import annotations

HELP = "Algorithm 1 (Fig. 5.3): forcing-term work vs K for the synthetic reaching actions R, D, L"


def add_arguments(parser) -> None:
    parser.add_argument("--plot", default=None, help="PNG of the work curves")
    parser.add_argument("--seed", type=int, default=0)


def run(args) -> dict:
    from lfdkit.datasets.reaching import ACTIONS, reaching_training_set
    from lfdkit.dmp import select_stiffness

    rec = {"published_stiffness": {"R": 10, "D": 26, "L": 10}, "stiffness": {}, "curves": {}}  # METU 2010 Fig. 5.3
    for a in ACTIONS:
        sel = select_stiffness(reaching_training_set(a, rng=args.seed))
        rec["stiffness"][a] = sel.stiffness
        rec["curves"][a] = {"stiffness": sel.stiffness_values.tolist(), "work": sel.work.tolist()}
        print(f"action {a}: K = {sel.stiffness:g} (METU 2010: {rec['published_stiffness'][a]}), D = {sel.damping:.3g}")
    if args.plot:
        from lfdkit.viz import new_figure, save_figure

        fig = new_figure()
        ax = fig.add_subplot(111)
        for a in ACTIONS:
            c = rec["curves"][a]
            ax.plot(c["stiffness"], c["work"], marker=".", label=f"{a} (K={rec['stiffness'][a]:g})")
        ax.set_xlabel("K")
        ax.set_ylabel("total average work of the forcing term")
        ax.legend()
        rec["figure"] = str(save_figure(fig, args.plot))
    return rec
