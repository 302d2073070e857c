"""Pre-processing of demonstrations.

Every step is a small pure function ``step(demos: DemoSet, **params) -> DemoSet``
that returns a *new* set and leaves its input as it was; most have a
per-demonstration function underneath (``*_demo(demo, ...) -> Demonstration``).
Steps compose with :class:`Pipeline`, a frozen list of callables
``DemoSet -> DemoSet``; parameters are bound with :func:`functools.partial`.
The pre-processing of seed 000 §5.1.3 (SEDS on neoDavid) reads::

    from functools import partial
    from lfdkit.core import preprocessing as pp

    seds_prep = pp.Pipeline([
        pp.shift_to_origin,                                  # end every demo at 0
        partial(pp.moving_average, window_s=0.15),           # 150 ms centred window
        pp.differentiate,                                    # velocities, accelerations
        partial(pp.truncate_motionless, start_speed=0.1, end_speed=0.01),   # m/s
        partial(pp.downsample, n_points=300),
        partial(pp.drop_near_attractor, radius=0.1, demo_indices=[3, 7]),   # 10 cm
    ])
    train = seds_prep(raw)

and that of seed 003 §5.1 (closed-loop DMPs on the iCub)::

    inputs = pp.Pipeline([pp.differentiate,
                          partial(pp.truncate_motionless, start_speed=0.05, end_speed=0.05)])(raw)
    targets = pp.lowpass_velocity(inputs, cutoff_hz=10.0)

Seed 003 trains its networks on *unfiltered* inputs (positions, velocities)
and *filtered* targets: since every step returns a new set, keep both
(``inputs`` and ``targets`` above).

Speeds and radii are in the set's position units (per second): the seeds'
thresholds (0.1 / 0.01 / 0.05 m/s, 10 cm) assume metres.  Each step appends a
line to ``meta["preprocessing"]`` of the returned set, a record of what was done.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy.integrate import cumulative_trapezoid

from lfdkit.core.demonstration import Demonstration, DemoSet, TaskFrame
from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "Pipeline",
    "shift_to_origin",
    "moving_average",
    "differentiate",
    "lowpass_velocity",
    "truncate_motionless",
    "downsample",
    "drop_near_attractor",
    "dtw_align",
    "scale",
    "moving_average_demo",
    "differentiate_demo",
    "lowpass_velocity_demo",
    "truncate_motionless_demo",
    "downsample_demo",
    "UNIFORM_SAMPLING_RTOL",
]

UNIFORM_SAMPLING_RTOL = 1e-2
"""Largest relative spread of the time steps that :func:`lowpass_velocity` accepts as uniform."""


# --- helpers -------------------------------------------------------------------------------


def _check_demoset(demos: Any, step: str) -> DemoSet:
    if not isinstance(demos, DemoSet):
        raise ValueError(f"{step} expects a DemoSet, got {type(demos).__name__}")
    return demos


def _derived(
    demos: DemoSet, new_demos: Iterable[Demonstration], entry: str, retime: bool = False, **meta: Any
) -> DemoSet:
    """A copy of ``demos`` with new demonstrations and the history appended.

    ``retime``: the step changed the sampling, so the nominal ``dt`` is
    re-estimated (median time step); otherwise it is kept.
    """
    history = tuple(demos.meta.get("preprocessing", ())) + (entry,)
    dt = None if retime else demos.dt
    return demos.replace(demos=tuple(new_demos), dt=dt, meta={**demos.meta, **meta, "preprocessing": history})


def _require_velocities(demo: Demonstration, step: str, index: int | None = None) -> np.ndarray:
    if demo.xdot is None:
        where = "" if index is None else f" (demo {index})"
        raise ValueError(
            f"{step} needs velocities but the demonstration{where} has none (xdot is None); "
            "run lfdkit.core.preprocessing.differentiate first"
        )
    return demo.xdot


def _gradient(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dy/dt by central differences on the actual time stamps (one-sided at the ends)."""
    return np.gradient(y, t, axis=0, edge_order=2 if t.shape[0] >= 3 else 1)


def _map_frames(demo: Demonstration, fn_b: Callable[[np.ndarray], np.ndarray], step: str) -> tuple[TaskFrame, ...]:
    frames = []
    for f in demo.frames:
        if f.b.shape[-1] != demo.n_dims:
            raise ValueError(
                f"{step} cannot move task frame {f.name!r} of dimension {f.b.shape[-1]} with "
                f"{demo.n_dims}-D positions; drop the frames or transform them yourself"
            )
        frames.append(TaskFrame(f.A, fn_b(f.b), f.name))
    return tuple(frames)


def _check_demo_indices(demo_indices: Iterable[int] | None, n: int, step: str) -> set[int]:
    if demo_indices is None:
        return set(range(n))
    given = list(demo_indices)
    idx = set()
    for i in given:
        if not isinstance(i, (int, np.integer)) or isinstance(i, bool) or not -n <= int(i) < n:
            raise ValueError(f"{step}: demo_indices must be integers in 0..{n - 1}, got {given}")
        idx.add(int(i) % n)
    return idx


def _fmt(value: Any) -> str:
    return repr(value) if not isinstance(value, np.ndarray) else np.array2string(value, precision=4)


# --- pipeline --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Pipeline:
    """A fixed sequence of pre-processing steps.

    Parameters
    ----------
    steps : sequence of callable
        Each ``step(demos: DemoSet) -> DemoSet``; e.g. a step function of this
        module, or one with parameters bound by :func:`functools.partial`.

    Examples
    --------
    >>> from functools import partial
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
        out = _check_demoset(demos, "Pipeline")
        for i, step in enumerate(self.steps):
            out = step(out)
            if not isinstance(out, DemoSet):
                raise ValueError(
                    f"pipeline step {i} ({_step_name(step)}) must return a DemoSet, got {type(out).__name__}"
                )
        return out

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self):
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
        kw = ", ".join(f"{k}={_fmt(v)}" for k, v in step.keywords.items())
        return f"{getattr(func, '__name__', repr(func))}({kw})"
    return getattr(step, "__name__", repr(step))


# --- shift, scale ----------------------------------------------------------------------------


def shift_to_origin(demos: DemoSet) -> DemoSet:
    """Shift every demonstration so that its last point is the origin (seed 000 §5.1.3).

    ``xi = x - x*`` with ``x* = x[-1]`` of each demonstration, so all end at 0
    (the attractor of the learned DS).  Velocities and accelerations are
    unchanged; task frames of the position dimension are shifted with them
    (``b - x*``).  The offsets ``x*``, shape (n_demos, D), are stored in
    ``meta["origin_offsets"]`` so results can be mapped back.

    Parameters
    ----------
    demos : DemoSet

    Returns
    -------
    shifted : DemoSet
    """
    demos = _check_demoset(demos, "shift_to_origin")
    offsets = np.array([d.x[-1] for d in demos])
    new = []
    for d, off in zip(demos, offsets):
        frames = _map_frames(d, lambda b, off=off: b - off, "shift_to_origin")
        new.append(d.replace(x=d.x - off, frames=frames))
    return _derived(demos, new, "shift_to_origin()", origin_offsets=offsets, attractor=np.zeros(demos.n_dims))


def scale(demos: DemoSet, factor: float | Sequence[float]) -> DemoSet:
    """Scale positions, velocities and accelerations by ``factor`` (correspondence scaling).

    Positions are scaled about the origin (shift first to scale about the
    attractor); task frames of the position dimension have ``b`` scaled too.

    Parameters
    ----------
    demos : DemoSet
    factor : float or array_like, shape (D,)
        One non-zero finite factor, or one per dimension.

    Returns
    -------
    scaled : DemoSet
    """
    demos = _check_demoset(demos, "scale")
    f = check_array(factor, "factor")
    if f.ndim == 0:
        f = np.full(demos.n_dims, float(f))
    elif f.shape != (demos.n_dims,):
        raise ValueError(f"factor must be a number or have shape ({demos.n_dims},), got shape {f.shape}")
    if np.any(f == 0.0):
        raise ValueError(f"factor must be non-zero, got {factor!r}")
    new = [
        d.replace(
            x=d.x * f,
            xdot=None if d.xdot is None else d.xdot * f,
            xddot=None if d.xddot is None else d.xddot * f,
            frames=_map_frames(d, lambda b: b * f, "scale"),
        )
        for d in demos
    ]
    meta = {}
    if "attractor" in demos.meta:
        meta["attractor"] = np.asarray(demos.meta["attractor"]) * f
    return _derived(demos, new, f"scale(factor={_fmt(factor)})", **meta)


# --- smoothing and derivatives -----------------------------------------------------------------


def moving_average_demo(demo: Demonstration, window_s: float) -> Demonstration:
    """Centred moving average of one demonstration's positions; see :func:`moving_average`."""
    window_s = check_positive(window_s, "window_s")
    dt = float(np.median(np.diff(demo.t)))
    half = int(round(window_s / dt)) // 2
    n = demo.n_samples
    if half == 0:
        return demo.replace(xdot=None, xddot=None)
    i = np.arange(n)
    h = np.minimum(half, np.minimum(i, n - 1 - i))
    c = np.concatenate([np.zeros((1, demo.n_dims)), np.cumsum(demo.x, axis=0)])
    lo, hi = i - h, i + h + 1
    x = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return demo.replace(x=x, xdot=None, xddot=None)


def moving_average(demos: DemoSet, window_s: float = 0.15) -> DemoSet:
    """Smooth positions with a centred moving average (seed 000 §5.1.3: 150 ms).

    The window holds ``round(window_s / dt)`` samples, made odd by adding one
    when even (``2 h + 1`` samples with ``h = round(window_s / dt) // 2``),
    ``dt`` being the demonstration's median time step: 150 ms at 100 Hz is 15
    samples, at 1 kHz 151.  Near the ends it shrinks
    *symmetrically* (``h_i = min(h, i, N - 1 - i)``), so the first and last
    points are kept as they are (a shifted demo still ends at the origin) and a
    linear ramp is left unchanged everywhere.  A window shorter than 3 samples
    leaves positions unchanged.

    The velocities and accelerations no longer match the smoothed positions:
    they are dropped (set to ``None``); run :func:`differentiate` next.

    Parameters
    ----------
    demos : DemoSet
    window_s : float, default 0.15
        Window length in seconds, > 0.

    Returns
    -------
    smoothed : DemoSet
    """
    demos = _check_demoset(demos, "moving_average")
    window_s = check_positive(window_s, "window_s")
    new = [moving_average_demo(d, window_s) for d in demos]
    return _derived(demos, new, f"moving_average(window_s={window_s!r})")


def differentiate_demo(demo: Demonstration, accelerations: bool = True) -> Demonstration:
    """Velocities (and accelerations) of one demonstration; see :func:`differentiate`."""
    xdot = _gradient(demo.x, demo.t)
    xddot = _gradient(xdot, demo.t) if accelerations else None
    return demo.replace(xdot=xdot, xddot=xddot)


def differentiate(demos: DemoSet, accelerations: bool = True) -> DemoSet:
    """Velocities and accelerations from positions by central differences.

    ``xdot = np.gradient(x, t)`` on the actual time stamps (second-order
    central differences inside, second-order one-sided at the ends), then
    ``xddot = np.gradient(xdot, t)``.  Replaces any recorded derivatives.

    Parameters
    ----------
    demos : DemoSet
    accelerations : bool, default True
        Also derive ``xddot`` (otherwise it is set to ``None``).

    Returns
    -------
    differentiated : DemoSet
    """
    demos = _check_demoset(demos, "differentiate")
    acc = bool(accelerations)
    return _derived(demos, [differentiate_demo(d, acc) for d in demos], f"differentiate(accelerations={acc})")


def lowpass_velocity_demo(
    demo: Demonstration, cutoff_hz: float, mode: Literal["periodic", "reflect"] = "periodic"
) -> Demonstration:
    """Ideal low-pass filter of one demonstration's velocities; see :func:`lowpass_velocity`."""
    cutoff_hz = check_positive(cutoff_hz, "cutoff_hz")
    if mode not in ("periodic", "reflect"):
        raise ValueError(f"mode must be 'periodic' or 'reflect', got {mode!r}")
    v = _require_velocities(demo, "lowpass_velocity")
    steps = np.diff(demo.t)
    dt = float(np.mean(steps))
    spread = float(steps.max() - steps.min()) / dt
    if spread > UNIFORM_SAMPLING_RTOL:
        raise ValueError(
            "lowpass_velocity needs uniformly sampled demonstrations (time steps within "
            f"{UNIFORM_SAMPLING_RTOL:.0%} of each other), got steps from {steps.min():.6g} to {steps.max():.6g} s"
        )
    n = v.shape[0]
    signal = np.concatenate([v, v[::-1]], axis=0) if mode == "reflect" else v
    spectrum = np.fft.rfft(signal, axis=0)
    freqs = np.fft.rfftfreq(signal.shape[0], d=dt)
    spectrum[freqs > cutoff_hz] = 0.0
    v_f = np.fft.irfft(spectrum, n=signal.shape[0], axis=0)[:n]
    x_f = demo.x[0] + cumulative_trapezoid(v_f, demo.t, axis=0, initial=0.0)
    return demo.replace(x=x_f, xdot=v_f, xddot=_gradient(v_f, demo.t))


def lowpass_velocity(
    demos: DemoSet, cutoff_hz: float = 10.0, mode: Literal["periodic", "reflect"] = "periodic"
) -> DemoSet:
    """Ideal low-pass filter on velocities; positions and accelerations re-derived (seed 003 §5.1).

    The velocity of each demonstration is Fourier transformed (``rfft`` over
    time, per dimension), every bin above ``cutoff_hz`` is zeroed (brick-wall
    filter) and the result transformed back.  Positions are then
    re-integrated from the first recorded position with the cumulative
    trapezoid rule, ``x_f(t) = x(t_0) + int_{t_0}^t v_f``, and accelerations
    are the central differences of ``v_f``.

    The FFT treats the signal as periodic; when the velocity at the end
    differs from that at the start this rings (Gibbs) near both ends.
    ``mode="reflect"`` filters the even extension ``[v, v reversed]`` instead,
    which has no such jump.

    Seed 003 trains on the *filtered* targets and the *unfiltered* inputs: a
    new set is returned, keep the input set for the unfiltered signals.

    Parameters
    ----------
    demos : DemoSet
        Uniformly sampled (time steps within :data:`UNIFORM_SAMPLING_RTOL`),
        with velocities (run :func:`differentiate` first).
    cutoff_hz : float, default 10.0
        Cut-off frequency in Hz, > 0; at or above the Nyquist frequency
        nothing is removed.
    mode : {"periodic", "reflect"}, default "periodic"

    Returns
    -------
    filtered : DemoSet
    """
    demos = _check_demoset(demos, "lowpass_velocity")
    cutoff_hz = check_positive(cutoff_hz, "cutoff_hz")
    if mode not in ("periodic", "reflect"):
        raise ValueError(f"mode must be 'periodic' or 'reflect', got {mode!r}")
    for i, d in enumerate(demos):
        _require_velocities(d, "lowpass_velocity", i)
    return _derived(
        demos,
        [lowpass_velocity_demo(d, cutoff_hz, mode) for d in demos],
        f"lowpass_velocity(cutoff_hz={cutoff_hz!r}, mode={mode!r})",
    )


# --- truncation and sub-sampling -----------------------------------------------------------


def truncate_motionless_demo(
    demo: Demonstration, start_speed: float, end_speed: float, index: int | None = None
) -> Demonstration:
    """Drop the motionless start and end of one demonstration; see :func:`truncate_motionless`."""
    where = "" if index is None else f"demo {index}: "
    start_speed = check_positive(start_speed, "start_speed", strict=False)
    end_speed = check_positive(end_speed, "end_speed", strict=False)
    v = _require_velocities(demo, "truncate_motionless", index)
    speed = np.linalg.norm(v, axis=1)
    above_start = np.flatnonzero(speed > start_speed)
    above_end = np.flatnonzero(speed > end_speed)
    if above_start.size == 0:
        raise ValueError(
            f"truncate_motionless: {where}the speed never exceeds start_speed={start_speed!r} "
            f"(largest speed {speed.max():.6g})"
        )
    first = int(above_start[0])
    last = int(above_end[-1]) if above_end.size else -1
    if last - first + 1 < 2:
        raise ValueError(
            f"truncate_motionless: {where}only {max(last - first + 1, 0)} samples would remain "
            f"(speed first exceeds {start_speed!r} at sample {first}, last exceeds {end_speed!r} at "
            f"sample {last}); a demonstration needs at least 2"
        )
    return demo.take(slice(first, last + 1))


def truncate_motionless(demos: DemoSet, start_speed: float = 0.1, end_speed: float = 0.01) -> DemoSet:
    """Cut the motionless start and end of every demonstration (seed 000 §5.1.3, seed 003 §5.1).

    With ``s = ||xdot||``, samples before the first one with ``s > start_speed``
    and after the last one with ``s > end_speed`` are dropped (both of those
    kept).  Seed 000 uses 0.1 / 0.01 m/s, seed 003 0.05 / 0.05 m/s.

    Parameters
    ----------
    demos : DemoSet
        With velocities (run :func:`differentiate` first).
    start_speed, end_speed : float, >= 0
        Thresholds in position units per second.

    Returns
    -------
    truncated : DemoSet

    Raises
    ------
    ValueError
        When velocities are missing, a speed never exceeds ``start_speed``, or
        fewer than 2 samples of a demonstration would remain.
    """
    demos = _check_demoset(demos, "truncate_motionless")
    start_speed = check_positive(start_speed, "start_speed", strict=False)
    end_speed = check_positive(end_speed, "end_speed", strict=False)
    for i, d in enumerate(demos):
        _require_velocities(d, "truncate_motionless", i)
    new = [truncate_motionless_demo(d, start_speed, end_speed, i) for i, d in enumerate(demos)]
    return _derived(demos, new, f"truncate_motionless(start_speed={start_speed!r}, end_speed={end_speed!r})")


def _check_n_points(n_points: Any) -> None:
    if not isinstance(n_points, (int, np.integer)) or isinstance(n_points, bool) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")


def _stride_for(n: int, n_points: int) -> int:
    """Integer stride whose sample count ``ceil(n / s)`` is closest to ``n_points`` (smaller s on ties)."""
    if n <= n_points:
        return 1
    lo = max(1, n // n_points)
    candidates = [s for s in (lo - 1, lo, lo + 1, lo + 2) if s >= 1]
    return min(candidates, key=lambda s: (abs(-(-n // s) - n_points), s))


def downsample_demo(demo: Demonstration, n_points: int, keep_last: bool = True) -> Demonstration:
    """Keep about ``n_points`` samples of one demonstration; see :func:`downsample`."""
    _check_n_points(n_points)
    n = demo.n_samples
    stride = _stride_for(n, n_points)
    idx = np.arange(0, n, stride)
    if keep_last and idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    if idx.size < 2:
        idx = np.array([0, n - 1])
    return demo.take(idx)


def downsample(demos: DemoSet, n_points: int = 300, keep_last: bool = True) -> DemoSet:
    """Keep about ``n_points`` samples per demonstration (seed 000 §5.1.3: about 300).

    Every ``s``-th sample is kept, starting with the first, with the integer
    stride ``s`` whose count ``ceil(N / s)`` is closest to ``n_points``; a
    demonstration of at most ``n_points`` samples is kept whole.  With
    ``keep_last`` the final sample (the attractor after
    :func:`shift_to_origin`) is appended when the stride skips it, so the count
    may be one more and the last time step shorter.

    Parameters
    ----------
    demos : DemoSet
    n_points : int, default 300
        Target number of samples per demonstration, >= 2.
    keep_last : bool, default True

    Returns
    -------
    downsampled : DemoSet
    """
    demos = _check_demoset(demos, "downsample")
    _check_n_points(n_points)
    new = [downsample_demo(d, int(n_points), bool(keep_last)) for d in demos]
    return _derived(demos, new, f"downsample(n_points={int(n_points)}, keep_last={bool(keep_last)})", retime=True)


def drop_near_attractor(
    demos: DemoSet,
    radius: float,
    demo_indices: Iterable[int] | None = None,
    center: Any = None,
    mode: Literal["truncate", "inside"] = "truncate",
) -> DemoSet:
    """Remove the part of chosen demonstrations close to the attractor (seed 000 §5.1.3).

    Near the target all demonstrations overlap and would over-represent that
    region in training; seed 000 truncates some of them "before entering a
    10 cm radius around the attractor".

    Parameters
    ----------
    demos : DemoSet
    radius : float
        Radius in position units, > 0.
    demo_indices : iterable of int, optional
        0-based indices of the demonstrations to cut (default: all).
    center : array_like, shape (D,), optional
        The attractor.  Default: ``meta["attractor"]`` when an earlier step
        set it (:func:`shift_to_origin` sets the origin), else each
        demonstration's own last point.
    mode : {"truncate", "inside"}, default "truncate"
        ``"truncate"``: keep only the samples before the first one within
        ``radius`` (the seed's wording); ``"inside"``: drop every sample within
        ``radius`` and keep those outside, also after a re-entry.  They agree
        for a path that approaches the target monotonically.

    Returns
    -------
    cut : DemoSet
        The attractor used is stored in ``meta["attractor"]`` (the mean of the
        centres) when not already there, since the cut demonstrations no
        longer end at it and :meth:`DemoSet.attractor` would be wrong.

    Raises
    ------
    ValueError
        When fewer than 2 samples of a chosen demonstration lie outside the radius.
    """
    demos = _check_demoset(demos, "drop_near_attractor")
    radius = check_positive(radius, "radius")
    if mode not in ("truncate", "inside"):
        raise ValueError(f"mode must be 'truncate' or 'inside', got {mode!r}")
    chosen = _check_demo_indices(demo_indices, len(demos), "drop_near_attractor")
    if center is None and "attractor" in demos.meta:
        center = demos.meta["attractor"]
    fixed = None if center is None else check_array(center, "center", shape=(demos.n_dims,))
    centers = []
    new = []
    for i, d in enumerate(demos):
        c = d.x[-1] if fixed is None else fixed
        centers.append(c)
        if i not in chosen:
            new.append(d)
            continue
        inside = np.linalg.norm(d.x - c, axis=1) <= radius
        if mode == "truncate":
            n_keep = int(np.argmax(inside)) if inside.any() else d.n_samples
            keep = np.arange(n_keep)
        else:
            keep = np.flatnonzero(~inside)
        if keep.size < 2:
            raise ValueError(
                f"drop_near_attractor: demo {i} would keep {keep.size} samples outside radius {radius!r} "
                f"(mode {mode!r}); a demonstration needs at least 2"
            )
        new.append(d.take(keep))
    meta = {} if "attractor" in demos.meta else {"attractor": np.mean(centers, axis=0)}
    entry = f"drop_near_attractor(radius={radius!r}, demo_indices={sorted(chosen)}, mode={mode!r})"
    return _derived(demos, new, entry, **meta)


# --- time alignment --------------------------------------------------------------------------


def _medoid(demos: DemoSet, window: int | None) -> int:
    from lfdkit.core.dtw import dtw_distance

    n = len(demos)
    D = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            D[i, j] = D[j, i] = dtw_distance(demos[i].x, demos[j].x, window=window)
    return int(np.argmin(D.sum(axis=1)))


def dtw_align(
    demos: DemoSet, reference: int | Literal["medoid"] = 0, window: int | None = None
) -> DemoSet:
    """Align demonstrations in time by dynamic time warping (seed 002 §II).

    Each demonstration's positions are matched to the reference's by
    :func:`lfdkit.core.dtw.dtw_path` (Euclidean point cost).  For every
    reference sample ``j`` the demonstration samples matched to it are found and
    the one at the rounded mean of their indices is kept, so every aligned
    demonstration has the reference's length and time stamps ``t_ref`` (and
    positions, quaternions and moving frames taken at those samples).  The
    reference's samples are kept as they are.

    Time warping changes the speed, so velocities and accelerations are
    dropped (``None``) from every demonstration, the reference included; run
    :func:`differentiate` on the aligned set if needed.

    Parameters
    ----------
    demos : DemoSet
    reference : int or "medoid", default 0
        Index of the reference demonstration, or ``"medoid"``: the one with
        the smallest sum of DTW distances to the others.
    window : int, optional
        Sakoe-Chiba band for DTW (see :func:`lfdkit.core.dtw.dtw_distance`).

    Returns
    -------
    aligned : DemoSet
        ``meta["dtw_reference"]`` holds the reference index.
    """
    from lfdkit.core.dtw import dtw_path

    demos = _check_demoset(demos, "dtw_align")
    n = len(demos)
    if isinstance(reference, str):
        if reference != "medoid":
            raise ValueError(f"reference must be a demo index or 'medoid', got {reference!r}")
        ref = _medoid(demos, window)
    elif isinstance(reference, bool) or int(reference) != reference or not -n <= int(reference) < n:
        raise ValueError(f"reference must be a demo index in 0..{n - 1} or 'medoid', got {reference!r}")
    else:
        ref = int(reference) % n
    ref_demo = demos[ref]
    m = ref_demo.n_samples
    new = []
    for i, d in enumerate(demos):
        if i == ref:
            new.append(ref_demo.replace(xdot=None, xddot=None))
            continue
        path, _ = dtw_path(d.x, ref_demo.x, window=window)
        sums = np.bincount(path[:, 1], weights=path[:, 0], minlength=m)
        counts = np.bincount(path[:, 1], minlength=m)
        idx = np.rint(sums / counts).astype(np.int64)
        frames = tuple(TaskFrame(f.A[idx], f.b[idx], f.name) if f.is_moving else f for f in d.frames)
        new.append(
            Demonstration(
                t=ref_demo.t.copy(), x=d.x[idx], q=None if d.q is None else d.q[idx], frames=frames
            )
        )
    entry = f"dtw_align(reference={reference!r} -> {ref}, window={window!r})"
    return _derived(demos, new, entry, retime=True, dtw_reference=ref)
