"""``lfdkit bench dsopt``: the table's figures, the JSON record, the message when the recordings are absent."""

import argparse
import json

import numpy as np
import pytest

from lfdkit.bench import dsopt
from lfdkit.core.demonstration import DemoSet


def _args(**kw):
    p = argparse.ArgumentParser()
    dsopt.add_arguments(p)
    a = p.parse_args([])
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def test_score_rollouts_dtw_final_distance_and_time_to_reach():
    t = np.linspace(0, 1, 101)
    demo = np.c_[1 - t, np.zeros_like(t)]
    ds = DemoSet.from_arrays([demo], dt=0.01)
    # a rollout that follows the demo, then rests at the attractor
    traj = np.vstack([demo, np.zeros((50, 2))])
    s = dsopt.score_rollouts([traj], ds, np.zeros(2))
    assert s["dtw"] == pytest.approx(0.0, abs=1e-12) and s["final"] == 0.0
    # first sample within 1 % of the extent (1.0): x < 0.01, i.e. index 100 -> 1.0 s = 1 x the duration
    assert s["t_reach_max"] == pytest.approx(1.0) and s["reached"] == 1.0
    assert s["t_reach_over_duration_max"] == pytest.approx(1.0)
    # one that stops short never reaches
    s = dsopt.score_rollouts([demo[:50]], ds, np.zeros(2))
    assert s["t_reach_max"] == np.inf and s["reached"] == 0.0 and s["final"] == pytest.approx(0.51)


def test_missing_recordings_are_reported_not_an_error(tmp_path, capsys):
    rec = dsopt.run(_args(dir=str(tmp_path / "nowhere")))
    assert rec["skipped"] and rec["records"] == []
    assert "not found" in capsys.readouterr().out


def test_one_method_on_one_recording(tmp_path, capsys):
    from lfdkit.cli.main import main

    if dsopt.find_dsopt_dir() is None:
        pytest.skip("the ds-opt recordings are not on this machine")
    out = tmp_path / "d.json"
    assert main(["bench", "dsopt", "--method", "dmp", "--sets", "3D-cube-pick", "--subsample", "4",
                 "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    (r,) = rec["records"]
    assert r["set"] == "3D-cube-pick" and r["method"] == "dmp" and r["n_demos"] == 14
    for key in ("dtw", "final", "t_reach_max", "reached", "fit_s"):
        assert np.isfinite(r[key])
    assert "library defaults" in capsys.readouterr().out
