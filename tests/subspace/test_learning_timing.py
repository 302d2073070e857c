"""The learning loop on a synthetic plant whose best phase speed is known.

The plant reads the commanded posture, recovers the gait phase from it (the
first two eigenposes) and answers with a gyro proportional to how far the
phase speed of ``LAG`` steps ago was from ``RHO_STAR`` times the nominal one:

    omega_t = c (dphi_{t - LAG} / dphi_nominal - RHO_STAR) (1, 0.5, 0.25) + noise.

So the cost is smallest when the gait runs at ``RHO_STAR``, and an action shows
in the gyro only ``LAG`` steps later.  The one-step rule of Chalodhorn et al.
(one control step per decision, Gamma of the next reading) cannot see its
action's effect; decision windows with a 5-window horizon can.
"""

import warnings

import numpy as np
import pytest

from lfdkit.subspace.action_selection import SearchSpace
from lfdkit.subspace.learning import GaitModel, LearningConfig, learn_gait
from plant_tools import UprightPlant, synthetic_gait

LAG = 4
RHO_STAR = 0.7
GAIN = 1.0
NOISE = 0.01


class DelayedPhasePlant(UprightPlant):
    """A black box with the HumanoidSim interface the loop uses: posture in, gyro out."""

    def __init__(self, gait: GaitModel, seed: int):
        self.gait, self.rng = gait, np.random.default_rng(seed)
        self.nominal = gait.phase_rate * self.control_dt

    def _phase(self, q):
        y = self.gait.eigenposes.transform(q[None, :])[0]
        z = self.gait.embedding.to_cylindrical(y[None, :])[0]
        return float(z[0])

    def reset(self, posture):
        self.prev = self._phase(np.asarray(posture))
        self.steps = [self.nominal * RHO_STAR] * LAG
        return np.zeros(3)

    def step(self, q):
        phi = self._phase(np.asarray(q))
        dphi = (phi - self.prev + np.pi) % (2 * np.pi) - np.pi
        self.prev = phi
        self.steps.append(dphi)
        old = self.steps.pop(0)
        return GAIN * (old / self.nominal - RHO_STAR) * np.array([1.0, 0.5, 0.25]) + NOISE * self.rng.standard_normal(3)


@pytest.fixture(scope="module")
def gait():
    return synthetic_gait()


def _run(gait, decision_steps, horizon, seed):
    plant = DelayedPhasePlant(gait, seed)
    step = plant.nominal
    space = SearchSpace(eps_phi=1.6 * step, min_phase_step=0.4 * step, n_samples=32, lambdas=(1.0, 1.0, 1.0))
    cfg = LearningConfig(start_scale=1.0, max_scale=1.0, max_episodes=6, optimise_episodes=10, episode_s=8.0, ramp_s=0.5,
                         space=space, decision_steps=decision_steps, horizon=horizon, cadences=(), min_gain=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = learn_gait(plant, gait, cfg, rng=seed, progress=False)
    last = res.episodes[-1]
    rates = np.diff(np.unwrap(last.actions[25:, 0])) / step
    return float(np.median(rates)), float(np.sqrt(np.mean(last.gyro[25:] ** 2))), res


@pytest.mark.parametrize("seed", [0, 1])
def test_a_horizon_finds_the_known_best_phase_speed_the_one_step_rule_cannot(gait, seed):
    rate_h, rms_h, res = _run(gait, decision_steps=3, horizon=5, seed=seed)
    rate_1, rms_1, _ = _run(gait, decision_steps=1, horizon=1, seed=seed)
    nominal_rms = float(np.sqrt(np.mean(res.episodes[0].gyro[25:] ** 2)))  # the unoptimised pattern: speed 1.0
    # the unoptimised speed is 0.3 off the optimum: gyro ~ 0.3 * |(1, .5, .25)| / sqrt(3) ~ 0.2 rad/s
    assert nominal_rms > 0.15
    # decision windows + horizon: the executed speed sits at the optimum (measured 0.66-0.70 on
    # seeds 0-3) and the gyro falls to the noise and search floor (0.14-0.24 x nominal)
    assert abs(rate_h - RHO_STAR) < 0.12
    assert rms_h < 0.4 * nominal_rms
    # the one-step rule sees only noise in its own next reading, and its jittering choices make the
    # gyro worse than the unoptimised pattern's (measured 1.95-2.1 x nominal)
    assert rms_1 > 1.2 * nominal_rms
