"""The pre-processing step contract and :class:`Pipeline`, a frozen sequence of steps.

A step is a callable ``DemoSet -> DemoSet`` that returns a new set and leaves its
input as it was; the helpers here check the input, build the derived set and
append the step's line to ``meta["preprocessing"]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame

__all__ = ["Pipeline"]


@dataclass(frozen=True)
class Pipeline:
    """A fixed sequence of pre-processing steps.

    Parameters
    ----------
    steps : sequence of callable
        Each ``step(demos: DemoSet) -> DemoSet``; e.g. a step function of
        :mod:`lfdkit.core.preprocessing`, or one with parameters bound by
        :func:`functools.partial`.

    Examples
    --------
    >>> from functools import partial
    >>> from lfdkit.core.preprocessing import differentiate, moving_average, shift_to_origin
    >>> prep = Pipeline([shift_to_origin, partial(moving_average, window_s=0.15), differentiate])
    >>> clean = prep(raw)            # doctest: +SKIP
    """

    steps: tuple[Callable[[DemoSet], DemoSet], ...]

    def __post_init__(self) -> None:
        steps = tuple(self.steps)
        for i, s in enumerate(steps):
            if not callable(s):
                raise ValueError(f"pipeline step {i} must be callable DemoSet -> DemoSet, got {type(s).__name__}")
        object.__setattr__(self, "steps", steps)

    def __call__(self, demos: DemoSet) -> DemoSet:
        """Apply the steps in order; returns a new DemoSet."""
        out = check_demoset(demos, "Pipeline")
        for i, step in enumerate(self.steps):
            out = step(out)
            if not isinstance(out, DemoSet):
                raise ValueError(
                    f"pipeline step {i} ({_step_name(step)}) must return a DemoSet, got {type(out).__name__}"
                )
        return out

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self) -> Iterator[Callable[[DemoSet], DemoSet]]:
        return iter(self.steps)

    def __add__(self, other: Pipeline) -> Pipeline:
        if not isinstance(other, Pipeline):
            return NotImplemented
        return Pipeline(self.steps + other.steps)

    def __repr__(self) -> str:
        return "Pipeline([" + ", ".join(_step_name(s) for s in self.steps) + "])"


def _step_name(step: Any) -> str:
    func = getattr(step, "func", None)
    if func is not None:  # functools.partial
        kw = ", ".join(f"{k}={fmt(v)}" for k, v in step.keywords.items())
        return f"{getattr(func, '__name__', repr(func))}({kw})"
    return getattr(step, "__name__", repr(step))


# --- helpers shared by the steps -------------------------------------------------------------


def check_demoset(demos: Any, step: str) -> DemoSet:
    """``demos`` itself, or ``ValueError`` naming ``step`` when it is not a DemoSet."""
    if not isinstance(demos, DemoSet):
        raise ValueError(f"{step} expects a DemoSet, got {type(demos).__name__}")
    return demos


def derived(
    demos: DemoSet, new_demos: Iterable[Demonstration], entry: str, retime: bool = False, **meta: Any
) -> DemoSet:
    """A copy of ``demos`` with new demonstrations and ``entry`` appended to the history.

    ``retime``: the step changed the sampling, so the nominal ``dt`` is
    re-estimated (median time step); otherwise it is kept.  ``meta`` entries
    are merged into the set's ``meta``.
    """
    history = tuple(demos.meta.get("preprocessing", ())) + (entry,)
    dt = None if retime else demos.dt
    return demos.replace(demos=tuple(new_demos), dt=dt, meta={**demos.meta, **meta, "preprocessing": history})


def require_velocities(demo: Demonstration, step: str, index: int | None = None) -> np.ndarray:
    """The demonstration's velocities (T, D), or ``ValueError`` when it has none."""
    if demo.xdot is None:
        where = "" if index is None else f" (demo {index})"
        raise ValueError(
            f"{step} needs velocities but the demonstration{where} has none (xdot is None); "
            "run lfdkit.core.preprocessing.differentiate first"
        )
    return demo.xdot


def gradient(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dy/dt by central differences on the actual time stamps (one-sided at the ends)."""
    return np.gradient(y, t, axis=0, edge_order=2 if t.shape[0] >= 3 else 1)


def map_frames(demo: Demonstration, fn_b: Callable[[np.ndarray], np.ndarray], step: str) -> tuple[TaskFrame, ...]:
    """The demonstration's task frames with ``b`` mapped by ``fn_b`` (frames in position space)."""
    frames = []
    for f in demo.frames:
        if f.b.shape[-1] != demo.n_dims:
            raise ValueError(
                f"{step} cannot move task frame {f.name!r} of dimension {f.b.shape[-1]} with "
                f"{demo.n_dims}-D positions; drop the frames or transform them yourself"
            )
        frames.append(TaskFrame(f.A, fn_b(f.b), f.name))
    return tuple(frames)


def check_demo_indices(demo_indices: Iterable[int] | None, n: int, step: str) -> set[int]:
    """Demonstration indices in ``0..n - 1`` (negative ones wrap); all of them for ``None``."""
    if demo_indices is None:
        return set(range(n))
    given = list(demo_indices)
    idx = set()
    for i in given:
        if not isinstance(i, (int, np.integer)) or isinstance(i, bool) or not -n <= int(i) < n:
            raise ValueError(f"{step}: demo_indices must be integers in 0..{n - 1}, got {given}")
        idx.add(int(i) % n)
    return idx


def fmt(value: Any) -> str:
    """Short text of a step parameter for the history line."""
    return repr(value) if not isinstance(value, np.ndarray) else np.array2string(value, precision=4)
