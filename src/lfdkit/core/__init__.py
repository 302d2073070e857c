"""Core: demonstration containers, validation, pre-processing, rollouts, policies, serialization."""

from .demonstration import Demonstration, DemoSet, TaskFrame
from .validation import NotFittedError

__all__ = ["Demonstration", "DemoSet", "TaskFrame", "NotFittedError"]
