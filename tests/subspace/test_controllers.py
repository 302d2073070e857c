"""PredictiveController's margin rule (``min_gain``) on synthetic plants with a known answer.

* On a plant whose gyro does not depend on the actions at all (pure sensor
  noise), every predicted gain is fitted noise: with ``min_gain = 1`` the
  controller keeps the nominal phase speed, with ``min_gain = 0`` (the plain
  argmin) it jitters.
* On the delayed-phase plant of ``test_learning_timing`` the best speed
  (0.7 x nominal) lowers the gyro far more than the predictor's error, so the
  margin lets the controller move towards it.
"""

import warnings

import numpy as np
import pytest

from lfdkit.subspace.action_selection import SearchSpace
from lfdkit.subspace.controllers import PredictiveController
from lfdkit.subspace.learning import LearningConfig, learn_gait
from plant_tools import UprightPlant, synthetic_gait
from test_learning_timing import RHO_STAR, DelayedPhasePlant

NOISE = 0.05


class NoisePlant(UprightPlant):
    """Gyro = white noise, whatever the robot is commanded."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def reset(self, posture):
        return np.zeros(3)

    def step(self, q):
        return NOISE * self.rng.standard_normal(3)


@pytest.fixture(scope="module")
def gait():
    return synthetic_gait()


def _learn(plant, gait, min_gain, seed):
    step = gait.phase_rate * plant.control_dt
    space = SearchSpace(eps_phi=1.6 * step, min_phase_step=0.4 * step, n_samples=32, lambdas=(1.0, 1.0, 1.0))
    cfg = LearningConfig(start_scale=1.0, max_scale=1.0, max_episodes=5, optimise_episodes=10, episode_s=8.0, ramp_s=0.5,
                         space=space, cadences=(), min_gain=min_gain)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = learn_gait(plant, gait, cfg, rng=seed, progress=False)
    rates = np.diff(np.unwrap(res.episodes[-1].actions[25:, 0])) / step
    return rates, res


@pytest.mark.parametrize("seed", [0, 1])
def test_the_margin_keeps_the_nominal_speed_where_the_gyro_is_only_noise(gait, seed):
    kept, _ = _learn(NoisePlant(seed), gait, 1.0, seed)
    argmin, _ = _learn(NoisePlant(seed), gait, 0.0, seed)
    # the plain argmin follows fitted noise: most windows run away from the nominal speed
    assert np.mean(np.abs(argmin - 1.0) > 0.05) > 0.5
    # with the margin no fitted gain beats the predictor's own error: (nearly) every window at 1.0
    assert np.mean(np.abs(kept - 1.0) < 1e-6) > 0.9


@pytest.mark.parametrize("seed", [0, 1])
def test_the_margin_lets_a_real_gain_through(gait, seed):
    rates, res = _learn(DelayedPhasePlant(gait, seed), gait, 1.0, seed)
    nominal_rms = float(np.sqrt(np.mean(res.episodes[0].gyro[25:] ** 2)))
    rms = float(np.sqrt(np.mean(res.episodes[-1].gyro[25:] ** 2)))
    # the gain is taken: the executed speed moves to the slow side (measured median 0.66 on seed 0,
    # 0.54 on seed 1) and the gyro falls below the nominal's (0.25 x on seed 0, 0.87 x on seed 1).
    # The fallback is the nominal speed itself, so where the predicted gain of the next step is
    # small (near the optimum) the speed jumps back to 1.0 and the plain argmin of
    # test_learning_timing does better (0.14-0.24 x).
    assert abs(float(np.median(rates)) - RHO_STAR) < 0.2
    assert np.mean(rates < 0.9) > 0.4
    assert rms < 0.95 * nominal_rms


def test_gain_margin_is_the_gamma_of_the_predictors_error_over_the_horizon(gait):
    _, res = _learn(NoisePlant(0), gait, 1.0, 0)
    p = res.predictor
    space = SearchSpace(eps_phi=0.2, min_phase_step=0.05, n_samples=8, lambdas=(1.0, 0.5, 0.25))
    ctrl = PredictiveController(p, lambda phi: np.zeros((len(phi), 2)), space, 0.1, rng=0, horizon=4, min_gain=2.0)
    sigma = p.train_rmse_
    # the fitted predictor's error on pure noise is the noise of a 3-step window mean (within 20 %)
    assert sigma == pytest.approx(NOISE / np.sqrt(3), rel=0.2)
    assert ctrl.gain_margin() == pytest.approx(2.0 * 4 * 1.75 * sigma**2)
    assert PredictiveController(p, ctrl.g, space, 0.1, min_gain=0.0).gain_margin() == 0.0
    with pytest.raises(ValueError, match="min_gain"):
        PredictiveController(p, ctrl.g, space, 0.1, min_gain=-1.0)
