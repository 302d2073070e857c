"""Core: demonstration containers, validation, pre-processing, rollouts, policies, serialization."""

from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame
from lfdkit.core.validation import NotFittedError

__all__ = ["Demonstration", "DemoSet", "TaskFrame", "NotFittedError"]
