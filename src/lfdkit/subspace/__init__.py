"""Humanoid motion imitation in low-dimensional subspaces (Chalodhorn et al. 2007, 2010).

Notation, shared by the modules: a posture ``q`` (J,) maps to eigenposes
``y = W^T (q - mu)`` (3-D in Chalodhorn et al.; the default ``balanced`` pipeline of
:mod:`.walk` uses 6, the hyperdimensional embedding); the cylindrical action
``a = (phi, r, h_1..)`` with ``[r, h] = g(phi)`` parameterises a gait by its phase
(``phi`` is the angle in the first two eigenposes, or in the plane of the gait's
first harmonic, which keeps it monotone: :mod:`.cylindrical`); the NARX predictor
``s_{t+1} = F(s_t, s_{t-1}, a_t, a_{t-1})`` forecasts the 3-axis gyro ``s``;
action selection minimises ``Gamma = sum_i lambda_i w_i^2`` of the forecast, summed
over a horizon of decision windows.

Modules: :mod:`.eigenposes`, :mod:`.cylindrical`, :mod:`.narx`,
:mod:`.action_selection`, :mod:`.controllers` (the unoptimised pattern and the
model-predictive controller), :mod:`.episodes` (the gait model and one episode on the
robot), :mod:`.learning` (steps 1-7, motion scaling, a cadence learned from falls,
each learned scale confirmed by a fresh episode), :mod:`.refinement` (a periodic
pattern correction learned episode by episode, Arimoto et al. 1984), :mod:`.heading`
and :mod:`.pushes` (gyro feedback hooks and lateral pushes), :mod:`.balance` (a
lateral balance feedback whose gains are learned from pushed episodes),
:mod:`.retargeting` and :mod:`.lipm` (DeepMimic clips, Peng et al. 2018, onto the
robot), :mod:`.clock` (the clip's phase timing), :mod:`.walk` (learn / save / play a
walk from a DeepMimic clip).
"""

from lfdkit.subspace.action_selection import SearchSpace, gyro_cost, sample_search_space, select_action
from lfdkit.subspace.cylindrical import CylindricalEmbedding, cartesian_from_cylindrical, cylindrical_from_cartesian
from lfdkit.subspace.eigenposes import Eigenposes
from lfdkit.subspace.learning import (
    EpisodeRecord,
    GaitModel,
    LearningConfig,
    LearningResult,
    NominalController,
    PredictiveController,
    build_gait,
    learn_gait,
    run_episode,
)
from lfdkit.subspace.narx import ExtrapolationWarning, NARXPredictor

__all__ = [
    "Eigenposes",
    "CylindricalEmbedding",
    "cylindrical_from_cartesian",
    "cartesian_from_cylindrical",
    "NARXPredictor",
    "ExtrapolationWarning",
    "SearchSpace",
    "gyro_cost",
    "sample_search_space",
    "select_action",
    "GaitModel",
    "EpisodeRecord",
    "LearningConfig",
    "LearningResult",
    "NominalController",
    "PredictiveController",
    "build_gait",
    "learn_gait",
    "run_episode",
]
