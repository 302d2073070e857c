import warnings

import numpy as np
import pytest

from lfdkit.robots.humanoid import HumanoidSim
from lfdkit.subspace.learning import LearningConfig, NominalController, default_space, learn_gait, run_episode
from lfdkit.subspace.walk import ReplayController, learn_walk, load_walk, play_walk, prepare_gait


@pytest.fixture(scope="module")
def gait():
    # the "sway" preset on the default robot: it falls at full scale (the fall / scale-down tests need that)
    return prepare_gait("walk", retarget="sway")[0]


@pytest.fixture(scope="module")
def sim():
    return HumanoidSim()


def test_short_learning_run_improves_gyro_rms(gait, sim):
    cfg = LearningConfig(start_scale=0.3, max_scale=0.3, max_episodes=4, optimise_episodes=3, episode_s=6.0, retries_per_scale=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = learn_gait(sim, gait, cfg, rng=0, progress=False)
    nominal = res.episodes[0]
    assert nominal.mode == "nominal" and not nominal.fell
    optimised = [e for e in res.episodes[1:] if not e.fell]
    assert optimised, "no stable optimised episode"
    # the optimiser minimises Gamma = sum_i lambda_i omega_i^2 (roll/pitch weighted over yaw)
    lam = np.asarray(default_space(gait, sim.control_dt).lambdas)

    def gamma_rms(e):
        return float(np.sqrt(np.mean(e.gyro**2 @ lam)))

    assert min(gamma_rms(e) for e in optimised) < 0.97 * gamma_rms(nominal)  # a small gain at 0.3 (~5 %)
    assert res.max_stable_scale == pytest.approx(0.3)
    assert len(res.log) == len(res.episodes) and {"gyro_rms", "fell", "scale"} <= set(res.log[0])


def test_a_fall_ends_the_episode_and_is_recorded(gait, sim):
    step = gait.phase_rate * sim.control_dt
    ep = run_episode(sim, gait, NominalController(lambda p: 1.0 * gait.embedding.g(p), step), 1.0, 6.0, ramp_s=0.5)
    assert ep.fell and ep.fall_time < 6.0
    assert len(ep.gyro) == len(ep.actions) == round(ep.fall_time / sim.control_dt)
    # learning goes on after falls: start too big, it scales down to a stable pattern
    cfg = LearningConfig(start_scale=0.9, scale_step=0.3, max_scale=0.6, min_scale=0.3, max_episodes=4, episode_s=4.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = learn_gait(sim, gait, cfg, rng=0, progress=False)
    kinds = [(e.mode, round(e.scale, 3), e.fell) for e in res.episodes[:3]]
    assert kinds == [("nominal", 0.9, True), ("nominal", 0.6, True), ("nominal", 0.3, False)]
    assert len(res.episodes) == 4  # and learning continued after the falls


def test_replay_reproduces_an_episode(gait, sim):
    step = gait.phase_rate * sim.control_dt
    a = run_episode(sim, gait, NominalController(lambda p: 0.3 * gait.embedding.g(p), step), 0.3, 2.0)
    b = run_episode(sim, gait, ReplayController(a.actions), 0.3, 2.0, ramp_s=0.0)
    np.testing.assert_allclose(b.gyro, a.gyro, atol=1e-9)


def test_learn_walk_saves_and_plays(tmp_path):
    cfg = LearningConfig(max_episodes=2, episode_s=3.0)
    res = learn_walk("walk", tmp_path / "w", cfg, rng=0, progress=False)
    gait, opt, meta, arrays = load_walk(tmp_path / "w")
    assert meta["episodes"] == 2 and (tmp_path / "w" / "log.jsonl").read_text().count("\n") == 2
    np.testing.assert_allclose(gait.eigenposes.components_, res.gait.eigenposes.components_)
    best = res.learning.best
    ep = play_walk(tmp_path / "w", duration_s=best.duration)
    assert not ep.fell and ep.distance == pytest.approx(best.distance, abs=1e-6)
    with pytest.raises(FileNotFoundError, match="not a walk folder"):
        load_walk(tmp_path)
