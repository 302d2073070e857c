"""Core, the bottom layer: imports nothing else of lfdkit.

* :mod:`lfdkit.core.demonstration`: :class:`Demonstration`, :class:`DemoSet`, :class:`TaskFrame`;
* :mod:`lfdkit.core.validation`: input checks that name what was expected and what arrived;
* :mod:`lfdkit.core.preprocessing`: pre-processing steps ``DemoSet -> DemoSet`` and pipelines;
* :mod:`lfdkit.core.dtw`: dynamic time warping (Sakoe & Chiba 1978);
* :mod:`lfdkit.core.estimator`: the estimator contract (keyword-only ``__init__``, ``fit``);
* :mod:`lfdkit.core.rollout`, :mod:`lfdkit.core.perturbations`: one rollout result and
  one set of perturbations for every model;
* :mod:`lfdkit.core.serialization`: the model file format; :mod:`lfdkit.core.parallel`:
  parallel parameter sweeps.
"""

from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame
from lfdkit.core.validation import NotFittedError

__all__ = ["Demonstration", "DemoSet", "TaskFrame", "NotFittedError"]
