"""lfdkit: learning robot motion skills from demonstrations.

Systems: SEDS stable dynamical systems, DMPs and closed-loop DMPs, task-parameterized
GMM with minimal-intervention control, and humanoid imitation in low-dimensional
subspaces, on a shared core (demonstrations, pre-processing, GMM/GMR, rollouts, metrics).
"""

from .core import Demonstration, DemoSet, TaskFrame
from .core.serialization import load_model as load

__version__ = "0.1.0"
__all__ = ["Demonstration", "DemoSet", "TaskFrame", "load", "__version__"]
