"""learn_gait counts a scale as learned only when the learned controller walks it again (a confirmation)."""

import warnings

import numpy as np
import pytest

from lfdkit.robots.humanoid import HumanoidSim
from lfdkit.subspace.learning import LearningConfig, learn_gait, run_episode
from lfdkit.subspace.walk import make_spec, prepare_gait

CFG = dict(start_scale=0.3, scale_step=0.2, max_scale=0.7, max_episodes=14, episode_s=12.0, ramp_s=8.0)


@pytest.fixture(scope="module")
def setup():
    spec = make_spec("literal")
    return prepare_gait("walk", spec=spec, retarget="literal")[0], HumanoidSim(spec)


def _learn(sim, gait, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return learn_gait(sim, gait, LearningConfig(**{**CFG, **kw}), rng=0, progress=False)


def test_the_learned_scale_was_walked_by_an_optimised_episode_and_its_confirmation(setup):
    gait, sim = setup
    res = _learn(sim, gait)
    s = res.max_stable_scale
    assert s > CFG["start_scale"]  # measured: 0.7 (0.3 -> 0.5 at cadence 2.5 -> 0.7 at 2.75)
    i = res.best_episode
    best, check = res.episodes[i], res.episodes[i + 1]
    assert best.mode == "online" and not best.fell and best.scale == pytest.approx(s)
    assert "confirmation" in res.log[i + 1]["note"] and not check.fell and check.scale == pytest.approx(s)
    # the confirmation drew its own candidates: a fresh random stream, not a replay
    assert not np.allclose(best.actions, check.actions)
    # no optimised episode above the learned scale was confirmed
    confirmed = [e.scale for k, e in enumerate(res.episodes[1:], 1) if "confirmation" in res.log[k]["note"] and not e.fell
                 and not res.episodes[k - 1].fell]
    assert max(confirmed) == pytest.approx(s)
    # an optimised episode that survived but whose confirmation fell did not count: the loop tried
    # another cadence at that scale (measured: 0.5 at cadence 2.25 survived, its confirmation fell)
    lucky = [k for k in range(1, len(res.episodes) - 1) if res.episodes[k].mode == "online" and not res.episodes[k].fell
             and "confirmation" in res.log[k + 1]["note"] and res.episodes[k + 1].fell]
    assert lucky, "no lucky survivor in this run: the test lost its point"
    k = lucky[0]
    assert res.episodes[k + 2].scale == pytest.approx(res.episodes[k].scale) and "confirmation" not in res.log[k + 2]["note"]
    assert res.log[k + 2]["note"].split("cadence ")[1][:5] != res.log[k]["note"].split("cadence ")[1][:5]


def test_the_learned_controller_is_the_confirmed_one(setup):
    # with a margin no predicted gain can beat, the controller keeps the nominal rate at its cadence:
    # a fresh episode of LearningResult.controller at the learned scale replays the confirmation exactly
    gait, sim = setup
    res = _learn(sim, gait, min_gain=1e12)
    s = res.max_stable_scale
    check = res.episodes[res.best_episode + 1]
    ctrl = res.controller(gait, s, sim.control_dt, rng=123)
    fresh = run_episode(sim, gait, ctrl, s, CFG["episode_s"], CFG["ramp_s"])
    assert not fresh.fell and ctrl.n_kept > 0
    np.testing.assert_allclose(fresh.gyro, check.gyro, atol=1e-9)


def test_without_confirmation_any_stable_episode_counts(setup):
    gait, sim = setup
    res = _learn(sim, gait, confirm_episodes=0)
    assert not any("confirmation" in e["note"] for e in res.log)
    stable = [e.scale for e in res.episodes if not e.fell]
    assert res.max_stable_scale == pytest.approx(max(stable))


@pytest.mark.parametrize("kwargs, name", [({"confirm_episodes": -1}, "confirm_episodes"), ({"min_gain": -0.5}, "min_gain"),
                                          ({"min_gain": float("nan")}, "min_gain"), ({"decision_steps": 0}, "decision_steps"),
                                          ({"horizon": 1.5}, "horizon"), ({"cadences": (1.0, -2.0)}, "cadences"), ({"cadences": ("fast",)}, "cadences")])
def test_bad_learning_settings_are_refused_when_the_config_is_made(kwargs, name):
    with pytest.raises(ValueError, match=f"LearningConfig.{name}"):
        LearningConfig(**kwargs)
