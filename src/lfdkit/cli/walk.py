"""``lfdkit walk learn`` / ``lfdkit walk play``: humanoid walking by imitation in low-dimensional subspaces (Chalodhorn et al. 2007, 2010).

Wire into :mod:`lfdkit.cli.main` with ``walk.add_parser(sub)``; each sub-command
sets ``func`` to a function ``(args) -> int``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from lfdkit.cli.options import positive_int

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
    lp.add_argument("--episodes", type=positive_int, default=None, help="learning-episode budget (default: the preset's, literal 40, balanced 10)")
    lp.add_argument("--start-scale", type=float, default=0.3, help="first scale of the human pattern (default 0.3)")
    lp.add_argument("--scale-step", type=float, default=0.1, help="scale increment (default 0.1)")
    lp.add_argument("--episode-s", type=float, default=20.0, help="episode duration in seconds (default 20)")
    lp.add_argument("--period", type=float, default=None, help="gait cycle duration in s (default: the clip's)")
    lp.add_argument("--mode", choices=["online", "plan"], default="online", help="action selection with measured (online) or predicted (plan) gyro")
    lp.add_argument("--eps-r", type=float, default=0.0, help="search half-width in r (0 = motion-phase optimisation)")
    lp.add_argument("--eps-h", type=float, default=0.0, help="search half-width in h (0 = motion-phase optimisation)")
    lp.add_argument("--components", type=positive_int, default=None, help="eigenpose dimensions (>3: hyperdimensional embedding; default: the preset's)")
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

    from lfdkit.subspace.walk import PRESETS

    return LearningConfig(
        start_scale=args.start_scale,
        scale_step=args.scale_step,
        max_episodes=args.episodes if args.episodes is not None else PRESETS[args.retarget].episodes,
        episode_s=args.episode_s,
        mode=args.mode,
    )


def cmd_learn(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from lfdkit.subspace.walk import learn_walk

    cfg = _config(args)

    def log(entry):
        fell = f"FELL at {entry['fall_time']:.2f} s" if entry.get("fell") and entry.get("fall_time") is not None else ("FELL" if entry.get("fell") else "stable")
        dist = f"  distance {entry['distance_m']:.3f} m" if entry.get("distance_m") is not None else ""
        print(f"episode {entry['episode']:3d}  scale {entry['scale']:.3f}  {entry['mode']:8s}  {fell:14s}  gyro RMS {entry['gyro_rms']:.4f}{dist}", flush=True)

    result = learn_walk(args.clip, args.out, cfg, rng=args.seed, period_s=args.period, n_components=args.components, log=log, retarget=args.retarget,
                        eps_r=args.eps_r, eps_h=args.eps_h)
    s = result.summary()
    print(
        f"clip {s['clip']}: max stable scale {s['max_stable_scale']:.3f}, distance {s['distance_m'] or 0:.3f} m, "
        f"{s['episodes']} episodes, {s['wall_s']:.1f} s; variance explained {sum(s['variance_explained']):.3f} -> {result.out}"
    )
    if not args.no_figures:
        from lfdkit.viz.subspace import write_walk_figures

        for path in write_walk_figures(result, Path(args.out)):
            print(f"  wrote {path}")
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from lfdkit.subspace.walk import play_walk, walk_playback

    ep = play_walk(args.dir, scale=args.scale, duration_s=args.duration)
    status = f"fell at {ep.fall_time:.2f} s" if ep.fell else "stable"
    print(f"played {args.dir} at scale {ep.scale:.3f}: {status}, distance {ep.distance:.3f} m, gyro RMS {ep.gyro_rms:.4f} rad/s")
    if args.gif:
        from lfdkit.viz.render import save_gif
        from lfdkit.viz.subspace import render_walk_frames

        p = walk_playback(args.dir, scale=args.scale)
        frames, how = render_walk_frames(p.sim, p.gait, p.controller, min(args.duration, 10.0), every=5, ramp_s=p.ramp_s)
        print(f"wrote {save_gif(frames, args.gif, fps=10)} ({len(frames)} {how} frames)")
    return 0
