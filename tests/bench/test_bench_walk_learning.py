"""``lfdkit bench walk-learning`` on a tiny budget: the JSON record has every field with its type, the figures are written."""

import json
import math
from types import SimpleNamespace

import pytest

from lfdkit.bench import walk_learning
from lfdkit.cli.main import main

SEED_FIELDS = {
    "seed": int, "unoptimised_max_stable_scale": float, "learned_max_stable_scale": float, "gyro_rms_unoptimised": float,
    "gyro_rms_learned": float, "episodes": int, "falls_learned": int, "narx_error_ratio": float, "walk_heading_change_deg": float,
    "walk_forward_m": float, "turn_heading_change_deg": float, "push_survival_unoptimised": float, "push_survival_learned": float,
}
TOP_FIELDS = {
    "narx_error_ratio": float, "walk_heading_change_deg": float, "walk_forward_m": float, "turn_heading_change_deg": float,
    "turn_human_heading_change_deg": float, "push_survival_unoptimised": float, "push_survival_learned": float, "wall_s": float,
}
TARGETS = {"literal_learned_scale_at_least_0.8", "literal_learned_0.2_above_unoptimised", "balanced_gyro_rms_25pct_lower",
           "balanced_at_most_1_fall_in_10", "narx_error_ratio_at_most_0.5", "walk_heading_at_most_15_deg",
           "walk_forward_at_least_2.5_m", "push_survival_0.2_above", "under_30_min", "narx_error_ratio_literal_at_most_0.5",
           "balanced_gyro_rms_25pct_lower_than_with_feedback_alone", "push_survival_0.2_above_feedback_alone",
           "literal_learned_scale_reproduced", "literal_reproduced_scale_at_least_0.8", "literal_reproduced_0.2_above_unoptimised"}


def test_tiny_run_writes_every_field_and_the_figures(tmp_path, capsys):
    out, plots = tmp_path / "wl.json", tmp_path / "plots"
    rc = main(["bench", "walk-learning", "--seeds", "0", "--episodes", "3", "--episode-s", "2", "--walk-s", "2", "--pushes", "2",
               "--verify", "2", "--jobs", "1", "--json", str(out), "--plots", str(plots)])
    assert rc == 0
    rec = json.loads(out.read_text())
    for key, kind in TOP_FIELDS.items():
        assert isinstance(rec[key], kind) and math.isfinite(rec[key]), key
    assert set(rec["targets"]) == TARGETS and all(isinstance(v, bool) for v in rec["targets"].values())
    assert isinstance(rec["seeds"], list) and len(rec["seeds"]) == 1
    seed = rec["seeds"][0]
    for key, kind in SEED_FIELDS.items():
        assert isinstance(seed[key], kind), key
    assert seed["seed"] == 0 and 1 <= seed["episodes"] <= 3 and 0 <= seed["falls_learned"] <= seed["episodes"]
    assert seed["narx_error_ratio"] > 0 and seed["narx_error_ratio"] == pytest.approx(seed["narx_rmse"] / seed["persistence_rmse"])
    assert 0.0 <= seed["unoptimised_max_stable_scale"] <= 1.0 and 0.0 <= seed["push_survival_learned"] <= 1.0
    if seed["literal_verified_survivals"] is not None:  # two fresh episodes of the learned literal controller
        survived = int(seed["literal_verified_survivals"].split("/")[0])
        assert seed["literal_verified_survivals"].endswith("/2") and seed["literal_verified_fraction"] == survived / 2
        assert len(seed["literal_verified_fall_times"]) == 2 and seed["literal_verified"] == (survived == 2)
        rows = seed["literal_reproduction"]  # tries at lower scales stop at the first that 4 in 5 (here 2 of 2) walk
        assert rows[0]["scale"] == seed["learned_max_stable_scale"] and all(b["scale"] < a["scale"] for a, b in zip(rows, rows[1:]))
        good = [r["scale"] for r in rows if r["survived"] == r["tries"]]
        assert seed["literal_reproduced_scale"] == (good[0] if good else None) and (not good or rows[-1]["scale"] == good[0])
    assert len(seed["pushes"]["learned"]["pushes"]) == 2 and len(seed["pushes"]["unoptimised"]["pushes"]) == 2
    # the same pushes for both controllers
    assert [p["impulse"] for p in seed["pushes"]["learned"]["pushes"]] == [p["impulse"] for p in seed["pushes"]["unoptimised"]["pushes"]]
    # one seed: every top-level figure is that seed's
    assert rec["narx_error_ratio"] == seed["narx_error_ratio"] and rec["walk_heading_change_deg"] == abs(seed["walk_heading_change_deg"])
    assert set(rec["wall_s_parts"]) >= {"literal_learning", "balanced_learning", "turn", "pushes"}
    for name in ("learning.png", "gyro_prediction.png", "pushes.png", "paths.png"):
        assert (plots / name).stat().st_size > 10_000, name
    assert "targets:" in capsys.readouterr().out


@pytest.mark.parametrize("seeds", ["0,x", "", "1,1"])
def test_bad_seeds_are_refused_in_one_line_before_any_work(seeds, capsys):
    assert main(["bench", "walk-learning", "--seeds", seeds]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("lfdkit: error:") and "--seeds" in err and "\n" not in err


def test_unoptimised_scan_stops_at_the_first_fall_above_a_survival(monkeypatch):
    falls = {0.3: True, 0.4: False, 0.5: False, 0.6: True, 0.7: False}  # 0.7 would survive, but the scan has stopped
    tried = []

    def fake_nominal(sim, gait, scale, duration_s, ramp_s, hooks=()):
        tried.append(scale)
        return SimpleNamespace(fell=falls.get(scale, True), fall_time=1.0 if falls.get(scale, True) else None, gyro_rms=0.1)

    monkeypatch.setattr(walk_learning, "_nominal", fake_nominal)
    best, rows = walk_learning.unoptimised_scan(None, None, 20.0, 2.0)
    assert best == 0.5 and tried == [0.3, 0.4, 0.5, 0.6] and [r["fell"] for r in rows] == [True, False, False, True]
    tried.clear()
    falls.clear()
    assert walk_learning.unoptimised_scan(None, None, 20.0, 2.0)[0] == 0.0 and len(tried) == len(walk_learning.SCAN_SCALES)


def _record(seed, unopt, learned, g_un, g_ln, falls, eps, ratio, head, fwd, p_un, p_ln, verified=1.0):
    return {"seed": seed, "unoptimised_max_stable_scale": unopt, "learned_max_stable_scale": learned, "gyro_rms_unoptimised": g_un,
            "gyro_rms_learned": g_ln, "falls_learned": falls, "episodes": eps, "narx_error_ratio": ratio, "walk_heading_change_deg": head,
            "walk_forward_m": fwd, "turn_heading_change_deg": 80.0, "push_survival_unoptimised": p_un, "push_survival_learned": p_ln,
            "narx_error_ratio_literal": ratio, "gyro_rms_unoptimised_feedback": g_un, "push_survival_unoptimised_feedback": p_un,
            "literal_verified": verified >= 0.8, "literal_verified_fraction": verified, "literal_reproduced_scale": learned if verified >= 0.8 else None,
            "wall_s": {"a": 1.0}}


def test_summary_takes_medians_and_checks_each_floor():
    met = [_record(s, 0.5, 0.8, 0.4, 0.3, 1, 10, 0.4, h, 2.6, 0.4, 0.6) for s, h in zip(range(3), (-14.0, 5.0, 15.0))]
    out = walk_learning.summarise(met, 80.0, 100.0)
    assert all(out["targets"].values())
    assert out["walk_heading_change_deg"] == 14.0  # the median magnitude, not the median of signed values (5)
    missed = [_record(0, 0.5, 0.8, 0.4, 0.31, 2, 10, 0.6, 16.0, 2.4, 0.4, 0.55), _record(1, 0.7, 0.79, 0.4, 0.31, 2, 10, 0.6, 16.0, 2.4, 0.4, 0.55),
              _record(2, 0.7, 0.79, 0.4, 0.31, 2, 10, 0.6, 16.0, 2.4, 0.4, 0.55)]
    for r, v in zip(missed, (0.6, 1.0, 0.4)):
        r["literal_verified_fraction"] = v
    out = walk_learning.summarise(missed, 80.0, 1900.0)
    assert not any(out["targets"].values())
    assert out["wall_s_parts"] == {"a": 3.0}
