"""``lfdkit walk learn`` / ``lfdkit walk play``: humanoid walking by imitation in low-dimensional subspaces (Chalodhorn et al. 2007, 2010).

Wire into :mod:`lfdkit.cli.main` with ``walk.add_parser(sub)``; each sub-command
sets ``func`` to a function ``(args) -> int``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

HELP = "learn a humanoid walk from human motion capture (eigenposes + NARX gyro predictor, Chalodhorn et al. 2007/2010)"


def _preset_names() -> list[str]:
    from lfdkit.subspace.walk import PRESETS

    return sorted(PRESETS)


def _default_preset() -> str:
    from lfdkit.subspace.walk import DEFAULT_PRESET

    return DEFAULT_PRESET


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``walk learn`` and ``walk play`` to an argparse sub-parser collection."""
    p = subparsers.add_parser("walk", help=HELP, description=HELP)
    wsub = p.add_subparsers(dest="walk_command", metavar="ACTION")
    wsub.required = True

    lp = wsub.add_parser("learn", help="retarget a clip, learn a stable gait with motion scaling, write DIR")
    lp.add_argument("--clip", default="walk", help="DeepMimic clip name (walk, turn_left0, walk_forward, ...) or .txt path")
    lp.add_argument("--out", required=True, metavar="DIR", help="output folder")
    lp.add_argument("--episodes", type=int, default=30, help="learning-episode budget (default 30)")
    lp.add_argument("--start-scale", type=float, default=0.3, help="first scale of the human pattern (default 0.3)")
    lp.add_argument("--scale-step", type=float, default=0.1, help="scale increment (default 0.1)")
    lp.add_argument("--episode-s", type=float, default=20.0, help="episode duration in seconds (default 20)")
    lp.add_argument("--period", type=float, default=None, help="gait cycle duration in s (default: the clip's)")
    lp.add_argument("--mode", choices=["online", "plan"], default="online", help="action selection with measured (online) or predicted (plan) gyro")
    lp.add_argument("--eps-r", type=float, default=0.0, help="search half-width in r (0 = motion-phase optimisation)")
    lp.add_argument("--eps-h", type=float, default=0.0, help="search half-width in h (0 = motion-phase optimisation)")
    lp.add_argument("--components", type=int, default=None, help="eigenpose dimensions (>3: hyperdimensional embedding; default: the preset's)")
    lp.add_argument("--retarget", choices=_preset_names(), default=_default_preset(), help=f"pipeline preset (default {_default_preset()})")
    lp.add_argument("--seed", type=int, default=0)
    lp.add_argument("--no-figures", action="store_true", help="skip the PNG figures and GIF")
    lp.set_defaults(func=cmd_learn)

    pp = wsub.add_parser("play", help="replay a learned walk from DIR (optionally write a GIF)")
    pp.add_argument("dir", metavar="DIR")
    pp.add_argument("--scale", type=float, default=None, help="play the unoptimised human pattern at this scale instead")
    pp.add_argument("--duration", type=float, default=20.0)
    pp.add_argument("--gif", default=None, metavar="FILE", help="write an animation")
    pp.set_defaults(func=cmd_play)
    return p


def _config(args):
    from lfdkit.subspace.learning import LearningConfig

    return LearningConfig(
        start_scale=args.start_scale,
        scale_step=args.scale_step,
        max_episodes=args.episodes,
        episode_s=args.episode_s,
        mode=args.mode,
    )


def cmd_learn(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from dataclasses import replace

    from lfdkit.subspace.walk import learn_walk, prepare_gait, preset_space

    cfg = _config(args)
    gait, _ = prepare_gait(args.clip, args.period, args.components, retarget=args.retarget)
    cfg = replace(cfg, space=replace(preset_space(gait, args.retarget, 0.02), eps_r=args.eps_r, eps_h=args.eps_h))

    def log(entry):
        print(
            f"episode {entry['episode']:3d}  scale {entry['scale']:.3f}  {entry['mode']:8s}  "
            f"{'FELL at %.2f s' % entry['fall_time'] if entry['fell'] else 'stable        '}  "
            f"gyro RMS {entry['gyro_rms']:.4f}  distance {entry['distance_m']:.3f} m",
            flush=True,
        )

    result = learn_walk(args.clip, args.out, cfg, rng=args.seed, period_s=args.period, n_components=args.components, log=log, retarget=args.retarget)
    s = result.summary()
    print(
        f"clip {s['clip']}: max stable scale {s['max_stable_scale']:.3f}, distance {s['distance_m'] or 0:.3f} m, "
        f"{s['episodes']} episodes, {s['wall_s']:.1f} s; variance explained {sum(s['variance_explained']):.3f} -> {result.out}"
    )
    if not args.no_figures:
        for path in write_figures(result, Path(args.out)):
            print(f"  wrote {path}")
    return 0


def write_figures(result, out: Path) -> list[Path]:
    """Eigenpose plots in the style of Chalodhorn et al. (2007, 2010, Figs. 6-7), joint trajectories, gyro before/after, learning curve, GIF."""
    import numpy as np

    from lfdkit.robots.humanoid import JOINT_NAMES, HumanoidSim
    from lfdkit.subspace.action_selection import sample_search_space
    from lfdkit.subspace.learning import NominalController, run_episode
    from lfdkit.subspace.walk import ReplayController, preset_space
    from lfdkit.viz import save_figure
    from lfdkit.viz.subspace import (
        plot_eigenpose_trajectories,
        plot_gyro_comparison,
        plot_joint_trajectories,
        plot_learning_curve,
        plot_scaling,
        render_walk_frames,
        save_gif,
    )

    gait, lr = result.gait, result.learning
    eig, emb = gait.eigenposes, gait.embedding
    written = []
    Y = eig.transform(result.retarget.angles)
    grid = np.linspace(0, 2 * np.pi, 200)
    best = lr.best
    opt_Y = space_Y = None
    if best is not None:
        opt_Y = emb.from_cylindrical(best.actions)
        space = preset_space(gait, result.preset, best.control_dt)
        rng = np.random.default_rng(0)
        samples = [sample_search_space(a[0], lambda p: emb.g(p), space, rng, scale=best.scale) for a in best.actions[::5]]
        space_Y = emb.from_cylindrical(np.concatenate(samples))
    written.append(save_figure(plot_eigenpose_trajectories(Y * (best.scale if best else 1.0), emb.eigenposes_on_curve(grid, best.scale if best else 1.0), opt_Y, space_Y,
                                                           title=f"eigenposes at scale {best.scale if best else 1.0:.2f}"), out / "eigenposes.png"))
    curves = {"target pattern": emb.eigenposes_on_curve(grid, 1.0)}
    for s in (0.3, 0.5, 0.7):
        curves[f"scale {s}"] = emb.eigenposes_on_curve(grid, s)
    written.append(save_figure(plot_scaling(curves, opt_Y), out / "scaling.png"))
    sim = HumanoidSim(result.spec, control_dt=best.control_dt if best else 0.02) if result.spec is not None else HumanoidSim(control_dt=best.control_dt if best else 0.02)
    step = gait.phase_rate * sim.control_dt
    if best is not None:
        before = run_episode(sim, gait, NominalController(lambda p: best.scale * emb.g(p), step, clock=gait.clock), best.scale, best.duration, 2.0, record_postures=True)
        after = run_episode(sim, gait, ReplayController(best.actions), best.scale, best.duration, 0.0, record_postures=True)
        t = np.arange(len(after.gyro)) * sim.control_dt
        written.append(save_figure(plot_joint_trajectories(t, {"unoptimised": before.postures, "optimised": after.postures}, JOINT_NAMES), out / "joints.png"))
        written.append(save_figure(plot_gyro_comparison(before, after), out / "gyro.png"))
        frames, how = render_walk_frames(sim, gait, ReplayController(best.actions), min(best.duration, 10.0), every=5)
        written.append(save_gif(frames, out / f"walk_{how}.gif", fps=10))
    written.append(save_figure(plot_learning_curve(lr.log), out / "learning.png"))
    return written


def cmd_play(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.learning import NominalController
    from lfdkit.subspace.walk import ReplayController, load_walk, play_walk, spec_from_json

    ep = play_walk(args.dir, scale=args.scale, duration_s=args.duration)
    status = f"fell at {ep.fall_time:.2f} s" if ep.fell else "stable"
    print(f"played {args.dir} at scale {ep.scale:.3f}: {status}, distance {ep.distance:.3f} m, gyro RMS {ep.gyro_rms:.4f} rad/s")
    if args.gif:
        from lfdkit.viz.subspace import render_walk_frames, save_gif

        gait, _, meta, arrays = load_walk(args.dir)
        sim = HumanoidSim(spec_from_json(meta.get("spec")), control_dt=float(meta.get("control_dt", 0.02)))
        if args.scale is None:
            ctrl = ReplayController(arrays["best_actions"])
        else:
            s = args.scale
            ctrl = NominalController(lambda p: s * gait.embedding.g(p), gait.phase_rate * sim.control_dt, clock=gait.clock)
        frames, how = render_walk_frames(sim, gait, ctrl, min(args.duration, 10.0), every=5, ramp_s=0.0 if args.scale is None else 2.0)
        print(f"wrote {save_gif(frames, args.gif)} ({len(frames)} {how} frames)")
    return 0
