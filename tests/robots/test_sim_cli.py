"""``lfdkit sim reach``: the CLI runs a saved first-order DS on the simulated WAM with perturbations."""

import argparse
import json

import numpy as np

from lfdkit.cli import sim as sim_cli
from lfdkit.core.demonstration import DemoSet
from lfdkit.core.serialization import save_model
from lfdkit.ds.seds import SEDS


def _parser():
    p = argparse.ArgumentParser(prog="lfdkit")
    sim_cli.add_parser(p.add_subparsers(dest="command"))
    return p


def test_sim_reach_with_goal_move_and_push(tmp_path):
    dt = 0.01
    t = np.arange(0.0, 2.0, dt)
    starts = np.array([[0.1, 0.05, -0.1], [0.08, -0.06, -0.12], [0.12, 0.0, -0.08]])
    xs = [s * np.exp(-3.0 * t)[:, None] for s in starts]  # straight lines into the origin
    demos = DemoSet.from_arrays(xs, dt=dt, velocities=[-3.0 * x for x in xs])
    model = SEDS(n_components=1, max_iter=30, stability_rate=0.05, rng=0, progress=False).fit(demos)
    path = save_model(model, tmp_path / "line.npz")
    out = tmp_path / "run"
    args = _parser().parse_args(["sim", "reach", "--model", str(path), "--duration", "0.3", "--control-dt", "0.01",
                                 "--move-target", "0.1:0,-0.05,0", "--move-target", "0.2:0.02,0,0", "--push", "0.05:0,0,20",
                                 "--out", str(out)])
    assert args.func(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(summary["final_target"], np.add(summary["target"], [0.02, -0.05, 0.0]))
    assert (out / "reach.png").stat().st_size > 0
