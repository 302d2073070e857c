"""A black-box plant's upright-robot observations, shared by the synthetic plants of the subspace tests.

The learning loops read posture in, gyro out (``reset`` / ``step``) and judge falls from the torso;
a synthetic plant never falls, so these answers are constant.
"""

import numpy as np


class UprightPlant:
    """Mixin: ``control_dt`` and the torso observations of a plant that stays upright at the origin."""

    control_dt = 0.02

    def torso_height(self):
        return 1.0

    def torso_tilt(self):
        return 0.0

    def torso_xy(self):
        return np.zeros(2)

    def is_fallen(self):
        return False


def synthetic_gait():
    """A smooth 5-joint cycle (60 frames, 1.2 s) as a 3-eigenpose gait with 3 harmonics."""
    from lfdkit.subspace.episodes import build_gait

    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    angles = np.column_stack([np.cos(t), np.sin(t), 0.3 * np.cos(2 * t), 0.2 * np.sin(t + 0.5), 0.1 * np.cos(3 * t)])
    return build_gait(angles, period_s=1.2, n_components=3, n_harmonics=3)
