"""``lfdkit bench dmp-speed``: fit and 1000-step rollout of lfdkit's DMP vs movement-primitives and pydmps."""

from __future__ import annotations

import time

import numpy as np

HELP = "DMP fit/rollout speed against movement-primitives and pydmps (same demo, same basis count)"


def add_arguments(parser) -> None:
    parser.add_argument("--n-basis", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=20)


def _demo():
    t = np.linspace(0.0, 1.0, 1001)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    return t, np.c_[s, 0.5 * np.sin(np.pi * s) + 0.2 * s, 0.3 * s**2]


def _best(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), out


def run(args) -> dict:
    from lfdkit.core.demonstration import Demonstration, DemoSet
    from lfdkit.dmp import DMP

    t, Y = _demo()
    nb, rep = args.n_basis, args.repeats
    demo = Demonstration(t=t, x=Y)
    one = DemoSet((demo,))
    ours = DMP(n_basis=nb, stiffness=100.0).fit(one)
    ours.rollout(n_steps=1000)  # compile (numba cache)
    fit_ours, _ = _best(lambda: DMP(n_basis=nb, stiffness=100.0).fit(one), rep)
    roll_ours, res = _best(lambda: ours.rollout(n_steps=1000), rep)
    err_ours = float(np.mean(np.linalg.norm(res.x[0] - Y, axis=1)))
    rec = {"n_basis": nb, "n_steps": 1000, "fit_s": {"lfdkit": fit_ours}, "rollout_s": {"lfdkit": roll_ours},
           "error": {"lfdkit": err_ours}}
    try:
        from movement_primitives.dmp import DMP as MPDMP  # needs pytransform3d (pinned in the dev extra)

        mp = MPDMP(n_dims=3, execution_time=1.0, dt=0.001, n_weights_per_dim=nb)
        fit_mp, _ = _best(lambda: mp.imitate(t, Y), rep)
        mp.configure(start_y=Y[0], goal_y=Y[-1])
        roll_mp, (_, y_mp) = _best(lambda: mp.open_loop(), max(3, rep // 4))
        rec["fit_s"]["movement_primitives"] = fit_mp
        rec["rollout_s"]["movement_primitives"] = roll_mp
        rec["error"]["movement_primitives"] = float(np.mean(np.linalg.norm(y_mp[: len(Y)] - Y, axis=1)))
        rec["rollout_ratio_movement_primitives"] = roll_mp / roll_ours
    except ImportError as exc:
        rec["movement_primitives_error"] = str(exc)
    try:
        import pydmps

        pd = pydmps.DMPs_discrete(n_dmps=3, n_bfs=nb, dt=0.001)
        fit_pd, _ = _best(lambda: pd.imitate_path(y_des=Y.T), max(3, rep // 4))

        def roll_pd():
            pd.reset_state()
            return pd.rollout(timesteps=1001)[0]

        roll_p, y_pd = _best(roll_pd, max(3, rep // 4))
        rec["fit_s"]["pydmps"] = fit_pd
        rec["rollout_s"]["pydmps"] = roll_p
        rec["error"]["pydmps"] = float(np.mean(np.linalg.norm(y_pd[: len(Y)] - Y, axis=1)))
        rec["rollout_ratio_pydmps"] = roll_p / roll_ours
    except ImportError as exc:
        rec["pydmps_error"] = str(exc)
    print(f"{'library':>22} {'fit [ms]':>10} {'rollout [ms]':>13} {'mean error':>11}")
    for lib in rec["rollout_s"]:
        print(f"{lib:>22} {1e3 * rec['fit_s'][lib]:10.3f} {1e3 * rec['rollout_s'][lib]:13.3f} {rec['error'][lib]:11.2e}")
    for k in ("rollout_ratio_movement_primitives", "rollout_ratio_pydmps"):
        if k in rec:
            print(f"{k}: {rec[k]:.1f}x")
    return rec
