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
