"""A learned walk carries its balance gains: saved in summary.json (plain JSON), played back by walk_playback and hooks()."""

import json

from lfdkit.subspace.balance import BalanceFeedback, BalanceGains, BalanceResult
from lfdkit.subspace.learning import LearningConfig
from lfdkit.subspace.walk import learn_walk, save_walk, walk_playback


def test_learned_gains_are_saved_and_played(tmp_path):
    # 2 s episodes cannot carry a training push: the search is skipped and the gains stay 0
    res = learn_walk("walk", None, LearningConfig(max_episodes=1, episode_s=2.0), rng=0, progress=False)
    assert res.balance is None
    assert [h.gains for h in res.hooks() if isinstance(h, BalanceFeedback)] == [BalanceGains()]
    gains = BalanceGains(0.175, 0.05, (0.01, 0.2, -0.1), res.gait.phase_rate * 0.02)
    res.balance = BalanceResult(gains, 0.5, [{"ankle_gain": 0.175, "step_gain": 0.05, "survival": 0.7, "gyro_rms": 0.27, "fell": False, "cost": 0.5}], 16, 5)
    assert [h.gains for h in res.hooks() if isinstance(h, BalanceFeedback)] == [gains]
    out = save_walk(res, tmp_path / "run")
    meta = json.loads((out / "summary.json").read_text())
    assert meta["balance"]["gains"] == gains.to_dict() and meta["balance"]["pushed_falls"] == 5
    played = [h for h in walk_playback(out).hooks if isinstance(h, BalanceFeedback)]
    assert len(played) == 1 and played[0].gains == gains
