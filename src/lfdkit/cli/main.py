"""The ``lfdkit`` command.

Sub-commands are thin: they parse arguments, load data through
:func:`lfdkit.datasets.load_dataset`, call the library and print where the
results went.  Fit methods and benchmarks are plug-ins listed below by module
name (a fixed list in code, never read from input); each module defines

* fit plug-ins (``lfdkit/cli/fit_<method>.py``): ``HELP``, ``add_arguments(parser)``,
  ``fit(demos, args) -> model``;
* command plug-ins (``lfdkit/cli/<command>.py``): ``add_parser(subparsers)``;
* bench plug-ins (``lfdkit/bench/<name>.py``): ``HELP``, ``add_arguments(parser)``,
  ``run(args) -> dict`` (the JSON record; the CLI writes it when ``--json`` is given).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from lfdkit.cli import options
from lfdkit.cli.options import positive_float, positive_int
from lfdkit.core.interrupt import interrupt_behind
from lfdkit.datasets import load_demos

FIT_PLUGINS: dict[str, str] = {
    "gmr": "lfdkit.cli.fit_gmr",
    "seds": "lfdkit.cli.fit_seds",
    "dmp": "lfdkit.cli.fit_dmp",
    "cldmp": "lfdkit.cli.fit_cldmp",
    "tpgmm": "lfdkit.cli.fit_tpgmm",
    "lpvds": "lfdkit.cli.fit_lpvds",
    "quat-ds": "lfdkit.cli.fit_quat_ds",
    "periodic-dmp": "lfdkit.cli.fit_periodic_dmp",
    "cartesian-dmp": "lfdkit.cli.fit_cartesian_dmp",
    "promp": "lfdkit.cli.fit_promp",
}

COMMAND_PLUGINS: dict[str, str] = {
    "recognize": "lfdkit.cli.recognize",
    "sim": "lfdkit.cli.sim",
    "walk": "lfdkit.cli.walk",
    "studio": "lfdkit.cli.studio",
    "export": "lfdkit.cli.export",
}
"""Whole sub-commands; each module defines ``add_parser(subparsers)`` that sets ``func``."""

BENCH_PLUGINS: dict[str, str] = {
    "gmm": "lfdkit.bench.gmm",
    "dtw": "lfdkit.bench.dtw",
    "lasa": "lfdkit.bench.lasa",
    "seds-table": "lfdkit.bench.seds_table",
    "seds-speed": "lfdkit.bench.seds_speed",
    "dmp-kd": "lfdkit.bench.dmp_kd",
    "dmp-convergence": "lfdkit.bench.dmp_convergence",
    "dmp-generalization": "lfdkit.bench.dmp_generalization",
    "dmp-robustness": "lfdkit.bench.dmp_robustness",
    "recognition": "lfdkit.bench.recognition",
    "dmp-speed": "lfdkit.bench.dmp_speed",
    "sim-overshoot": "lfdkit.bench.sim_overshoot",
    "sim-target-perturbation": "lfdkit.bench.sim_target_perturbation",
    "sim-push": "lfdkit.bench.sim_push",
    "sim-icub": "lfdkit.bench.sim_icub",
    "sim-pose": "lfdkit.bench.sim_pose",
    "robot-speed": "lfdkit.bench.robot_speed",
    "tpgmm-mic": "lfdkit.bench.tpgmm_mic",
    "tpgmm-speed": "lfdkit.bench.tpgmm_speed",
    "walk": "lfdkit.bench.walk",
    "walk-learning": "lfdkit.bench.walk_learning",
    "quat-ds": "lfdkit.bench.quat_ds",
    "latency": "lfdkit.bench.latency",
    "dsopt": "lfdkit.bench.dsopt",
    "studio": "lfdkit.bench.studio",
    "primitives": "lfdkit.bench.primitives",
    "scaling": "lfdkit.bench.scaling",
    "export": "lfdkit.bench.export",
}


def _available(plugins: dict[str, str]) -> dict[str, object]:
    """Import the plug-in modules (a fixed list in code, never read from a file)."""
    found = {}
    for name, mod in plugins.items():
        found[name] = importlib.import_module(mod)
    return found


def _data_help() -> str:
    return ("DATA: lasa:NAME, dsopt:PATH (a ds-opt .mat file), reaching:R|D|L[:train|test], rosbag:PATH:TOPIC, "
            "robomimic:PATH[:OBS_KEY], lerobot:DIR[:COLUMN], or a path to a CSV/NPZ recording ('lfdkit datasets' "
            "describes each)")


def _add_demo_selection(p: argparse.ArgumentParser) -> None:
    p.add_argument("--demos", default=None, help="1-based demo indices to use, e.g. 1,2,3,4 (default: all)")
    p.add_argument("--subsample", type=positive_int, default=1, help="keep every N-th sample (default 1)")
    p.add_argument("--normalize-quaternions", action="store_true",
                   help="normalise quaternions within 1e-2 of unit norm (e.g. written to 4 decimals) instead of "
                        "refusing them")
    p.add_argument("--frame", default=None, metavar="PARENT:CHILD",
                   help="rosbag: data: the transform to read from a TransformStamped/TFMessage topic")
    p.add_argument("--joints", default=None, metavar="A,B,C",
                   help="rosbag: data: JointState joints to read, in this order (default: all, as first published)")
    p.add_argument("--split-still", type=positive_float, default=None, metavar="SECONDS",
                   help="rosbag: data: split each bag into the motions between still periods at least this long "
                        "(still: speed below 5%% of the 95th-percentile speed)")


def _log_options(args: argparse.Namespace) -> dict:
    """The robot-log options of ``DATA`` (``--frame``, ``--joints``, ``--split-still``) as load_demos keywords."""
    return {"frame": args.frame, "joints": args.joints, "split_still": args.split_still}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lfdkit",
        description="Teach robots motion skills from demonstrations: stable dynamical systems (SEDS, LPV-DS, "
                    "CLF-DM, GMR), DMPs and ProMPs, TP-GMM.",
        epilog=_data_help() + "; --debug (anywhere) shows the traceback of a failure",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("datasets", help="list the datasets lfdkit can load")
    p.set_defaults(func=cmd_datasets)

    p = sub.add_parser("show", help="plot a dataset's demonstrations", epilog=_data_help())
    p.add_argument("data", metavar="DATA")
    p.add_argument("--plot", required=True, metavar="FILE", help="PNG file to write")
    _add_demo_selection(p)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("fit", help="learn a model from demonstrations")
    fsub = p.add_subparsers(dest="method", metavar="METHOD")
    fsub.required = True
    for name, mod in _available(FIT_PLUGINS).items():
        fp = fsub.add_parser(name, help=mod.HELP, description=mod.HELP, epilog=_data_help())
        fp.add_argument("data", metavar="DATA")
        fp.add_argument("--out", required=True, metavar="MODEL", help="model file to write (.npz)")
        fp.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
        _add_demo_selection(fp)
        mod.add_arguments(fp)
        fp.set_defaults(func=cmd_fit, plugin=mod)

    p = sub.add_parser("rollout", help="roll a saved model out and plot it")
    p.add_argument("model", metavar="MODEL")
    p.add_argument("--data", default=None, help="DATA whose demonstration starts begin the rollouts (default: the training data)")
    p.add_argument("--plot", default=None, metavar="FILE", help="PNG file to write")
    p.add_argument("--dt", type=positive_float, default=None,
                   help="integration step in seconds (default: the data's sampling period)")
    p.add_argument("--steps", type=options.steps, default=None,
                   help=f"maximum number of steps, at most {options.MAX_STEPS} (default: a DS runs until it converges, "
                        "for at most 20x the longest demonstration; a DMP runs for its duration tau)")
    p.add_argument("--goal", default=None, metavar="X,Y,...",
                   help="goal position for a DMP or ProMP rollout; for a CartesianDMP a position (keeps the "
                        "orientation goals) or a pose X,Y,Z,QW,QX,QY,QZ")
    p.add_argument("--goal-velocity", default=None, metavar="VX,VY,...",
                   help="velocity at the end time for a FinalVelocityDMP rollout (default: the demonstrated one)")
    p.add_argument("--tau", type=positive_float, default=None,
                   help="movement duration in seconds for a DMP or CartesianDMP rollout (default: the demonstrated)")
    p.add_argument("--via", action="append", default=[], metavar="T,X,Y,...",
                   help="via-point at time T (s from the start) for a ProMP rollout; repeatable")
    p.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R | X,Y,A,B,DEG | X,Y,Z,R",
                   help="convex obstacle the rollouts of a DS or DMP avoid (Khansari-Zadeh & Billard 2012 "
                        "modulation): a circle, an ellipse with semi-axes A, B turned by DEG degrees, or a 3-D "
                        "sphere; repeatable (obstacles must be disjoint)")
    p.add_argument("--margin", type=positive_float, default=1.0,
                   help="multiplicative safety margin (>= 1) of every --obstacle (default 1)")
    p.add_argument("--reactivity", type=positive_float, default=1.0,
                   help="reactivity rho > 0 of every --obstacle: larger values deflect farther from it (default 1)")
    p.add_argument("--frames", default=None, metavar="SPEC", help="task frames for a TP-GMM reproduction")
    p.add_argument(
        "--controller",
        default="lqr-finite",
        choices=["lqr-finite", "lqr-infinite", "pd"],
        help="tracking controller for a TP-GMM reproduction (default lqr-finite)",
    )
    p.set_defaults(func=cmd_rollout)

    p = sub.add_parser("demo", help="run the main demo on the embedded LASA data")
    p.add_argument("--out", default="demo-output", help="output folder (default demo-output)")
    p.set_defaults(func=cmd_demo)

    for mod in _available(COMMAND_PLUGINS).values():
        mod.add_parser(sub)

    p = sub.add_parser("bench", help="run a benchmark (see 'lfdkit bench all')")
    bsub = p.add_subparsers(dest="bench", metavar="BENCH")
    bsub.required = True
    benches = _available(BENCH_PLUGINS)
    for name, mod in benches.items():
        bp = bsub.add_parser(name, help=mod.HELP, description=mod.HELP)
        bp.add_argument("--json", default=None, metavar="FILE", help="write the figures as JSON")
        mod.add_arguments(bp)
        bp.set_defaults(func=cmd_bench, plugin=mod)
    bp = bsub.add_parser("all", help="run every benchmark with its defaults, JSON into --out")
    bp.add_argument("--out", default="bench-output")
    bp.add_argument("--skip", default="", help="comma-separated benchmark names to skip")
    bp.set_defaults(func=cmd_bench_all, benches=benches)
    return parser


def cmd_datasets(args: argparse.Namespace) -> int:
    from lfdkit.datasets import list_datasets

    for line in list_datasets():
        print(line)
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from lfdkit.viz import plot_demos, save_figure

    ds = load_demos(args.data, args.demos, args.subsample, normalize_quaternions=args.normalize_quaternions,
                    **_log_options(args))
    fig = plot_demos(ds)
    path = save_figure(fig, args.plot)
    print(f"{len(ds)} demonstrations of {ds.name} ({ds.n_dims}-D, {ds.n_samples} samples) -> {path}")
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    from lfdkit.core.files import check_output_path

    check_output_path(args.out, inputs=[args.data.partition(":")[2] or args.data, args.data], suffix=".npz")
    ds = load_demos(args.data, args.demos, args.subsample, normalize_quaternions=args.normalize_quaternions,
                    **_log_options(args))
    model = args.plugin.fit(ds, args)
    model.training_data_ = {"data": args.data, "demos": args.demos, "subsample": args.subsample,
                            "normalize_quaternions": args.normalize_quaternions,
                            **{k: v for k, v in _log_options(args).items() if v is not None}}
    path = model.save(args.out)
    print(f"fitted {type(model).__name__} on {len(ds)} demos of {ds.name} -> {path}")
    return 0


def cmd_rollout(args: argparse.Namespace) -> int:
    from lfdkit.cli.rollout import rollout_command

    return rollout_command(args)


def cmd_demo(args: argparse.Namespace) -> int:
    from lfdkit.cli.demo import run_demo

    return run_demo(Path(args.out))


def cmd_bench(args: argparse.Namespace) -> int:
    from lfdkit.core.files import atomic_write, check_output_path

    path = check_output_path(args.json) if args.json else None
    record = args.plugin.run(args)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as fh:
            fh.write(json.dumps(record, indent=2, default=float))
        print(f"wrote {path}")
    return 0


def cmd_bench_all(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    skip = {s for s in args.skip.split(",") if s}
    parser = build_parser()
    for name in args.benches:
        if name in skip:
            continue
        print(f"=== lfdkit bench {name} ===", flush=True)
        bargs = parser.parse_args(["bench", name, "--json", str(out / f"{name}.json")])
        cmd_bench(bargs)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the ``lfdkit`` command.

    Every failure reaches the user as one line ``lfdkit: error: ...`` with exit status 1 (argparse's
    usage errors exit with 2); ``--debug`` shows the traceback instead.  Ctrl-C prints
    ``interrupted`` and exits with 130; files are written atomically, so none is left half-written.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    if debug:
        argv.remove("--debug")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with options.cluster_from_args(args):  # --backend dask|ray: every sweep of the command runs there
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `lfdkit datasets | head`
        sys.stderr.close()
        return 0
    except Exception as exc:  # noqa: BLE001 - the one place where every failure becomes a message
        if interrupt_behind(exc):  # numba reports Ctrl-C inside compiled code as a SystemError caused by it
            print("interrupted", file=sys.stderr)
            return 130
        if debug:
            raise
        print(f"lfdkit: error: {_message(exc)}", file=sys.stderr)
        return 1


def _message(exc: BaseException) -> str:
    """One line saying what failed (the exception's own text, or its kind when it has none)."""
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{exc.strerror or type(exc).__name__}: {exc.filename}"
    else:
        text = str(exc) or type(exc).__name__
    if not isinstance(exc, (ValueError, OSError)):
        text = f"{type(exc).__name__}: {text} (run with --debug for the traceback)"
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
