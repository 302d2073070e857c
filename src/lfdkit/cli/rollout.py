"""``lfdkit rollout MODEL``: roll a saved model out from demonstration starts and plot it."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def rollout_command(args: argparse.Namespace) -> int:
    import lfdkit
    from lfdkit.ds.base import FirstOrderDS

    from lfdkit.datasets import load_demos

    model = lfdkit.load(args.model)
    if getattr(args, "frames", None) or getattr(type(model), "_registry_name", "") == "TPGMM":
        from lfdkit.cli.tpgmm import rollout_command_tpgmm

        return rollout_command_tpgmm(model, args.frames, args.controller, args.plot)
    spec = args.data
    training = getattr(model, "training_data_", None) or {}
    if spec is None:
        spec = training.get("data")
        if spec is None:
            raise ValueError("the model file does not record its training data; pass --data DATA")
        demos = load_demos(spec, training.get("demos"), training.get("subsample") or 1,
                           normalize_quaternions=bool(training.get("normalize_quaternions")))
    else:
        demos = load_demos(spec)
    if not isinstance(model, FirstOrderDS):
        if hasattr(model, "rollout_demos"):
            summary = model.rollout_demos(demos)
            trajs = summary.pop("trajectories")
            if args.plot:
                from lfdkit.viz import plot_rollouts, save_figure

                summary["figure"] = str(save_figure(plot_rollouts(trajs, demos), args.plot))
            return _report(summary)
        raise ValueError(f"rollout of a {type(model).__name__} is not supported by this command")
    dt = args.dt or demos.dt
    n_steps = args.steps or int(3 * max(d.duration for d in demos) / dt)
    from lfdkit.core.rollout import StopRule

    x0 = np.stack([d.x[0] for d in demos])
    extent = float(np.ptp(demos.stacked("x"), axis=0).max())
    stop = StopRule(goal_tol=1e-3 * extent)  # each rollout stops within 0.1 % of the workspace of the goal
    res = model.rollout(x0, dt=dt, n_steps=n_steps, stop=stop)
    trajs = res.trajectories()
    err = [float(np.linalg.norm(tr[-1] - model.attractor_)) for tr in trajs]
    print(f"{len(trajs)} rollouts of {type(model).__name__} from the starts of {demos.name}, dt={dt:g} s")
    print(f"final distance to attractor [{demos.units}]: mean {np.mean(err):.4g}, max {np.max(err):.4g}")
    if args.plot:
        path = _plot(model, demos, trajs, res, args.plot)
        print(f"figure -> {path}")
    return 0


def _plot(model, demos, trajs, res, path: str) -> Path:
    from lfdkit.viz import plot_ds_summary, plot_time_series, save_figure

    if demos.n_dims == 2:
        gmm = getattr(model, "gmm_", None)
        fig = plot_ds_summary(demos, model.velocity, trajs, gmm=gmm)
        return save_figure(fig, path)
    from lfdkit.viz import plot_rollouts

    fig = plot_rollouts(trajs, demos)
    out = save_figure(fig, path)
    if hasattr(model, "acceleration") and hasattr(model, "jerk"):
        X = trajs[0]
        t = res.t[: len(X)] - res.t[0]
        fig = plot_time_series(
            t,
            {"velocity": model.velocity(X), "acceleration": model.acceleration(X), "jerk": model.jerk(X)},
            title=f"{type(model).__name__} reference signals along the first rollout",
        )
        p = Path(path)
        save_figure(fig, p.with_name(p.stem + "-signals" + p.suffix))
    return out


def _report(summary: dict) -> int:
    for k, v in summary.items():
        print(f"{k}: {v}")
    return 0
