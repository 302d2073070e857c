"""Containers for demonstrations.

A :class:`Demonstration` is one recorded motion: time stamps ``t`` (N,),
positions ``x`` (N, D), and optionally velocities ``xdot`` and accelerations
``xddot`` (N, D), unit quaternions ``q`` (N, 4, scalar first) and task frames.
A :class:`DemoSet` is an ordered set of demonstrations of one skill with a
name, units and a nominal sampling period.

Both are immutable: every operation returns a new object
(``demo.replace(x=...)``, ``demos.select([0, 1])``).  Validation happens once,
at construction, and raises ``ValueError`` naming what was expected and what
arrived.
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive, check_quaternions, check_time

__all__ = ["TaskFrame", "Demonstration", "DemoSet"]


@dataclass(frozen=True, eq=False)
class TaskFrame:
    """A task frame {A, b} of a task-parameterized model (Calinon 2016): maps local coordinates to global, ``x = A u + b``.

    Parameters
    ----------
    A : ndarray, shape (d, d) or (N, d, d)
        Linear part, fixed or one per time step.
    b : ndarray, shape (d,) or (N, d)
        Offset, fixed or one per time step.
    name : str
        Label of the frame (e.g. ``"start"``, ``"cone2"``).
    """

    A: np.ndarray
    b: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        A = check_array(self.A, f"frame {self.name!r} A")
        b = check_array(self.b, f"frame {self.name!r} b")
        if A.ndim not in (2, 3) or A.shape[-1] != A.shape[-2]:
            raise ValueError(f"frame {self.name!r} A must have shape (d, d) or (N, d, d), got {A.shape}")
        if b.ndim != A.ndim - 1 or b.shape[-1] != A.shape[-1]:
            raise ValueError(
                f"frame {self.name!r} b must have shape {A.shape[:-1]} to match A {A.shape}, got {b.shape}"
            )
        if A.ndim == 3 and A.shape[0] != b.shape[0]:
            raise ValueError(f"frame {self.name!r}: A has {A.shape[0]} time steps but b has {b.shape[0]}")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)

    @property
    def is_moving(self) -> bool:
        """True when the frame has one (A, b) per time step."""
        return self.A.ndim == 3


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstration.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Strictly increasing time stamps in seconds, N >= 2.
    x : ndarray, shape (N, D)
        Positions (a 1-D array is read as D = 1).
    xdot, xddot : ndarray, shape (N, D), optional
        Velocities and accelerations, when recorded or derived.
    q : ndarray, shape (N, 4), optional
        Unit quaternions (w, x, y, z), e.g. end-effector orientation.
    frames : tuple of TaskFrame, optional
        Task frames observed during this demonstration.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray | None = None
    xddot: np.ndarray | None = None
    q: np.ndarray | None = None
    frames: tuple[TaskFrame, ...] = ()

    def __post_init__(self) -> None:
        x = check_array(self.x, "x")
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2:
            raise ValueError(f"x must have shape (N, D), got shape {x.shape}")
        n, d = x.shape
        if n < 2:
            raise ValueError(f"a demonstration needs at least 2 samples, got {n}")
        if d < 1:
            raise ValueError(f"x must have at least one dimension (shape (N, D) with D >= 1), got shape {x.shape}")
        t = check_time(self.t, "t", n_samples=n)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)
        for name in ("xdot", "xddot"):
            value = getattr(self, name)
            if value is not None:
                arr = check_array(value, name)
                if arr.ndim == 1 and d == 1:
                    arr = arr[:, None]
                if arr.shape != (n, d):
                    raise ValueError(f"{name} must have shape ({n}, {d}) like x, got shape {arr.shape}")
                object.__setattr__(self, name, arr)
        if self.q is not None:
            q = check_quaternions(self.q, "q")
            if q.shape[0] != n:
                raise ValueError(f"q must have shape ({n}, 4) (one quaternion per sample), got {q.shape}")
            object.__setattr__(self, "q", q)
        if isinstance(self.frames, TaskFrame) or not isinstance(self.frames, Iterable):
            raise ValueError(f"frames must be a sequence of TaskFrame objects, got {type(self.frames).__name__}")
        frames = tuple(self.frames)
        for f in frames:
            if not isinstance(f, TaskFrame):
                raise ValueError(f"frames must be TaskFrame objects, got {type(f).__name__}")
            if f.is_moving and f.A.shape[0] != n:
                raise ValueError(f"moving frame {f.name!r} has {f.A.shape[0]} steps, the demonstration has {n}")
        object.__setattr__(self, "frames", frames)

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return self.x.shape[0]

    @property
    def n_dims(self) -> int:
        """Position dimension D."""
        return self.x.shape[1]

    @property
    def duration(self) -> float:
        """t[-1] - t[0] in seconds."""
        return float(self.t[-1] - self.t[0])

    def replace(self, **changes: Any) -> Demonstration:
        """Return a copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def take(self, index: Any) -> Demonstration:
        """Return the samples selected by ``index`` (slice, boolean mask or integer array)."""
        return Demonstration(
            t=self.t[index],
            x=self.x[index],
            xdot=None if self.xdot is None else self.xdot[index],
            xddot=None if self.xddot is None else self.xddot[index],
            q=None if self.q is None else self.q[index],
            frames=tuple(
                TaskFrame(f.A[index], f.b[index], f.name) if f.is_moving else f for f in self.frames
            ),
        )

    def __len__(self) -> int:
        return self.n_samples


@dataclass(frozen=True, eq=False)
class DemoSet:
    """An ordered set of demonstrations of one skill.

    Parameters
    ----------
    demos : sequence of Demonstration
        At least one, all with the same dimension D.
    name : str
        Name of the skill or dataset (e.g. ``"lasa:Angle"``).
    units : str
        Position units (``"mm"``, ``"m"``, ...).
    dt : float, optional
        Nominal sampling period in seconds; the median time step when omitted.
    """

    demos: tuple[Demonstration, ...]
    name: str = ""
    units: str = ""
    dt: float | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.demos, Demonstration) or not isinstance(self.demos, Iterable):
            raise ValueError(f"demos must be a sequence of Demonstration objects, got {type(self.demos).__name__}")
        demos = tuple(self.demos)
        if len(demos) == 0:
            raise ValueError("a DemoSet needs at least one demonstration, got 0")
        for i, d in enumerate(demos):
            if not isinstance(d, Demonstration):
                raise ValueError(f"demos[{i}] must be a Demonstration, got {type(d).__name__}")
        dims = {d.n_dims for d in demos}
        if len(dims) != 1:
            raise ValueError(f"all demonstrations must have the same dimension, got dimensions {sorted(dims)}")
        object.__setattr__(self, "demos", demos)
        if self.dt is None:
            steps = np.concatenate([np.diff(d.t) for d in demos])
            object.__setattr__(self, "dt", float(np.median(steps)))
        else:
            object.__setattr__(self, "dt", check_positive(self.dt, "dt"))

    # --- sequence protocol -------------------------------------------------
    def __len__(self) -> int:
        return len(self.demos)

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self.demos)

    def __getitem__(self, i: int) -> Demonstration:
        return self.demos[i]

    @property
    def n_dims(self) -> int:
        """Position dimension D shared by all demonstrations."""
        return self.demos[0].n_dims

    @property
    def n_samples(self) -> int:
        """Total number of samples over all demonstrations."""
        return sum(d.n_samples for d in self.demos)

    @property
    def has_velocities(self) -> bool:
        """True when every demonstration carries ``xdot``."""
        return all(d.xdot is not None for d in self.demos)

    # --- derived sets --------------------------------------------------------
    def replace(self, **changes: Any) -> DemoSet:
        """Return a copy with fields replaced."""
        return dataclasses.replace(self, **changes)

    def map(self, fn, *args: Any, **kwargs: Any) -> DemoSet:
        """Apply ``fn(demo, *args, **kwargs) -> Demonstration`` to every demonstration."""
        return self.replace(demos=tuple(fn(d, *args, **kwargs) for d in self.demos))

    def select(self, indices: Iterable[int]) -> DemoSet:
        """Keep the demonstrations at 0-based ``indices`` (in that order)."""
        n = len(self.demos)
        given = list(indices) if isinstance(indices, Iterable) and not isinstance(indices, str) else indices
        if not isinstance(given, list) or any(isinstance(i, (bool, np.bool_)) for i in given):
            raise ValueError(f"demo indices must be a sequence of integers in 0..{n - 1}, got {given!r}")
        try:
            idx = [operator.index(i) for i in given]
        except TypeError:
            raise ValueError(f"demo indices must be integers in 0..{n - 1}, got {given!r}") from None
        bad = [i for i in idx if not -n <= i < n]
        if bad or not idx:
            raise ValueError(f"demo indices must be in 0..{n - 1} and not empty, got {given!r}")
        return self.replace(demos=tuple(self.demos[i] for i in idx))

    def subsample(self, step: int) -> DemoSet:
        """Keep every ``step``-th sample of every demonstration (the first sample included)."""
        is_number = isinstance(step, (int, float, np.integer, np.floating)) and not isinstance(step, bool)
        if not is_number or not np.isfinite(step) or int(step) != step or step < 1:
            raise ValueError(f"subsample step must be an integer >= 1, got {step!r}")
        out = self.map(lambda d: d.take(slice(None, None, int(step))))
        return out.replace(dt=self.dt * int(step))

    # --- stacked views ---------------------------------------------------------
    def stacked(self, field_name: str = "x") -> np.ndarray:
        """Concatenate one field over demonstrations, shape (sum N_i, D)."""
        if field_name not in ("t", "x", "xdot", "xddot", "q"):
            raise ValueError(f"field_name must be one of 't', 'x', 'xdot', 'xddot', 'q', got {field_name!r}")
        arrays = [getattr(d, field_name) for d in self.demos]
        if any(a is None for a in arrays):
            raise ValueError(
                f"not every demonstration has {field_name!r}; derive it first "
                f"(lfdkit.core.preprocessing.differentiate)"
            )
        return np.concatenate(arrays, axis=0)

    def attractor(self) -> np.ndarray:
        """Mean final position over demonstrations, shape (D,)."""
        return np.mean([d.x[-1] for d in self.demos], axis=0)

    def end_spread(self) -> float:
        """Largest distance of a demonstration's final point from :meth:`attractor`."""
        a = self.attractor()
        return float(max(np.linalg.norm(d.x[-1] - a) for d in self.demos))

    @classmethod
    def from_arrays(
        cls,
        positions: Sequence[np.ndarray],
        dt: float,
        velocities: Sequence[np.ndarray] | None = None,
        name: str = "",
        units: str = "",
    ) -> DemoSet:
        """Build a set from position arrays sampled every ``dt`` seconds."""
        dt = check_positive(dt, "dt")
        if isinstance(positions, np.ndarray) and positions.ndim == 2:
            raise ValueError(
                f"positions must be a sequence of (N, D) arrays (one per demonstration), got one 2-D array of shape "
                f"{positions.shape}; wrap a single demonstration in a list"
            )
        positions = list(positions)
        if velocities is not None and len(velocities) != len(positions):
            raise ValueError(
                f"velocities must hold one array per demonstration ({len(positions)}), got {len(velocities)}"
            )
        demos = []
        for i, x in enumerate(positions):
            x = check_array(x, f"positions[{i}]", min_rows=2)
            t = np.arange(x.shape[0]) * float(dt)
            v = None if velocities is None else velocities[i]
            demos.append(Demonstration(t=t, x=x, xdot=v))
        return cls(tuple(demos), name=name, units=units, dt=float(dt))
