"""Pre-processing steps that transform the samples: shift, scale, smoothing, derivatives, low-pass.

Each step ``step(demos, ...) -> DemoSet`` returns a new set; the ``*_demo``
functions do the same to one :class:`~lfdkit.core.demonstration.Demonstration`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy.integrate import cumulative_trapezoid

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.preprocessing._pipeline import check_demoset, derived, fmt, gradient, map_frames, require_velocities
from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "shift_to_origin",
    "scale",
    "moving_average",
    "moving_average_demo",
    "differentiate",
    "differentiate_demo",
    "lowpass_velocity",
    "lowpass_velocity_demo",
    "UNIFORM_SAMPLING_RTOL",
]

UNIFORM_SAMPLING_RTOL = 1e-2
"""Largest relative spread of the time steps that :func:`lowpass_velocity` accepts as uniform."""


def shift_to_origin(demos: DemoSet) -> DemoSet:
    """Shift every demonstration so that its last point is the origin.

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
    demos = check_demoset(demos, "shift_to_origin")
    offsets = np.array([d.x[-1] for d in demos])
    new = []
    for d, off in zip(demos, offsets):
        frames = map_frames(d, lambda b, off=off: b - off, "shift_to_origin")
        new.append(d.replace(x=d.x - off, frames=frames))
    return derived(demos, new, "shift_to_origin()", origin_offsets=offsets, attractor=np.zeros(demos.n_dims))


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
    demos = check_demoset(demos, "scale")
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
            frames=map_frames(d, lambda b: b * f, "scale"),
        )
        for d in demos
    ]
    meta = {}
    if "attractor" in demos.meta:
        meta["attractor"] = np.asarray(demos.meta["attractor"]) * f
    return derived(demos, new, f"scale(factor={fmt(factor)})", **meta)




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
    """Smooth positions with a centred moving average (150 ms in the SEDS-on-neoDavid thesis).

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
    demos = check_demoset(demos, "moving_average")
    window_s = check_positive(window_s, "window_s")
    new = [moving_average_demo(d, window_s) for d in demos]
    return derived(demos, new, f"moving_average(window_s={window_s!r})")


def differentiate_demo(demo: Demonstration, accelerations: bool = True) -> Demonstration:
    """Velocities (and accelerations) of one demonstration; see :func:`differentiate`."""
    xdot = gradient(demo.x, demo.t)
    xddot = gradient(xdot, demo.t) if accelerations else None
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
    demos = check_demoset(demos, "differentiate")
    acc = bool(accelerations)
    return derived(demos, [differentiate_demo(d, acc) for d in demos], f"differentiate(accelerations={acc})")


def lowpass_velocity_demo(
    demo: Demonstration, cutoff_hz: float, mode: Literal["periodic", "reflect"] = "periodic"
) -> Demonstration:
    """Ideal low-pass filter of one demonstration's velocities; see :func:`lowpass_velocity`."""
    cutoff_hz = check_positive(cutoff_hz, "cutoff_hz")
    if mode not in ("periodic", "reflect"):
        raise ValueError(f"mode must be 'periodic' or 'reflect', got {mode!r}")
    v = require_velocities(demo, "lowpass_velocity")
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
    return demo.replace(x=x_f, xdot=v_f, xddot=gradient(v_f, demo.t))


def lowpass_velocity(
    demos: DemoSet, cutoff_hz: float = 10.0, mode: Literal["periodic", "reflect"] = "periodic"
) -> DemoSet:
    """Ideal low-pass filter on velocities; positions and accelerations re-derived.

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

    The closed-loop DMP thesis (METU 2010) trains on *filtered* targets (10 Hz)
    and *unfiltered* inputs: a new set is returned, keep the input set for the
    unfiltered signals.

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
    demos = check_demoset(demos, "lowpass_velocity")
    cutoff_hz = check_positive(cutoff_hz, "cutoff_hz")
    if mode not in ("periodic", "reflect"):
        raise ValueError(f"mode must be 'periodic' or 'reflect', got {mode!r}")
    for i, d in enumerate(demos):
        require_velocities(d, "lowpass_velocity", i)
    return derived(
        demos,
        [lowpass_velocity_demo(d, cutoff_hz, mode) for d in demos],
        f"lowpass_velocity(cutoff_hz={cutoff_hz!r}, mode={mode!r})",
    )
