"""Controllers that walk a gait in the action subspace (Chalodhorn et al. 2007, 2010).

Every controller has ``act(t, s_t, s_prev, a_prev, ramp) -> a_t``: the action
``a = (phi, r, h_1, ...)`` commanded at control step ``t`` given the last two
gyro readings and the previous action; ``ramp`` (0 -> 1 over the first
seconds) multiplies the pattern's amplitude.

* :class:`NominalController` -- the unoptimised pattern ``[r, h] = s g(phi)``.
* :class:`PredictiveController` -- model-predictive action selection with the
  NARX gyro predictor, in decision windows of ``decision_steps`` control steps:

      a*_k = argmin_{a in S}  sum_{j=1..H} Gamma(omega_hat_{k+j}),
      omega_hat_{k+j} = F(omega_hat_{k+j-1}, omega_hat_{k+j-2}, a_{k+j}, a_{k+j-1}),

  where ``omega_k`` is the gyro averaged over window k, each candidate holds a
  phase rate and an ``(r, h)`` offset from ``g`` over the ``H``-window horizon,
  and ``Gamma(omega) = sum_i lambda_i omega_i^2``.  ``H = 1`` with one control
  step per window is the one-step rule of Chalodhorn et al.
* ``PredictiveController(..., explore=True)`` draws a random candidate of the
  same search space per window: persistent excitation, so the predictor sees
  how actions move the gyro before it is asked to choose them.

Between decisions the phase and the offset move linearly from the previous
window's action to the chosen one, so the posture command stays continuous.
"""

from __future__ import annotations

import warnings
from typing import Any, Callable

import numpy as np

from lfdkit.core.validation import check_rng
from lfdkit.subspace.action_selection import SearchSpace, gyro_cost
from lfdkit.subspace.clock import PhaseClock
from lfdkit.subspace.narx import ExtrapolationWarning, NARXPredictor

__all__ = ["NominalController", "PredictiveController", "decimate_episode", "next_phase"]


def next_phase(phi_prev: float, step: float, clock: PhaseClock | None) -> float:
    """``phi_t = c(c^{-1}(phi_{t-1}) + step)`` (``phi_{t-1} + step`` without a clock)."""
    if clock is None or clock.is_identity:
        return float(phi_prev + step)
    return float(clock.phase(clock.clock(np.array([phi_prev])) + step)[0])


def decimate_episode(gyro: np.ndarray, actions: np.ndarray, decision_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """An episode on the time grid of the decision windows.

    Parameters
    ----------
    gyro : ndarray, shape (T, 3)
        Reading after each control step.
    actions : ndarray, shape (T, d)
        Action commanded at each control step.
    decision_steps : int
        Control steps per window, m.

    Returns
    -------
    omega : ndarray, shape (T // m, 3)
        ``omega_k`` = the mean reading over window k (steps ``k m .. k m + m - 1``).
    window_actions : ndarray, shape (T // m, d)
        The action at the end of window k (the one chosen for it).
    """
    m = int(decision_steps)
    if m < 1:
        raise ValueError(f"decision_steps must be a positive integer, got {decision_steps!r}")
    K = len(gyro) // m
    return gyro[: K * m].reshape(K, m, -1).mean(axis=1), actions[m - 1 : K * m : m]


class NominalController:
    """The unoptimised pattern: the clock advances at the nominal rate, ``[r, h] = scale g(phi)``.

    With a ``clock`` (:class:`~lfdkit.subspace.clock.PhaseClock`) the clock phase
    advances by ``phase_step`` per step and ``phi = c(theta)``; without one phi
    itself advances by ``phase_step``.
    """

    mode = "nominal"

    def __init__(self, g: Callable[[np.ndarray], np.ndarray], phase_step: float, phi0: float = 0.0, clock: PhaseClock | None = None):
        self.g, self.phase_step, self.phi0, self.clock = g, phase_step, phi0, clock

    @classmethod
    def for_gait(cls, gait: Any, scale: float, control_dt: float) -> "NominalController":
        """The unoptimised pattern of ``gait`` (a :class:`~lfdkit.subspace.episodes.GaitModel`) at ``scale``.

        ``[r, h] = scale g(phi)`` with the gait's embedding, the nominal phase
        step ``phase_rate * control_dt`` and the gait's clock.
        """
        emb, s = gait.embedding, float(scale)
        return cls(lambda phi: s * emb.g(phi), gait.phase_rate * control_dt, clock=gait.clock)

    def act(self, t: int, s_t, s_prev, a_prev, ramp: float) -> np.ndarray:
        phi = self.phi0 if a_prev is None else next_phase(a_prev[0], self.phase_step, self.clock)
        return np.concatenate([[phi], ramp * self.g(np.array([phi]))[0]])


class PredictiveController:
    """Model-predictive action selection with a NARX gyro predictor (see the module docstring).

    Parameters
    ----------
    predictor : NARXPredictor or None
        Trained on episodes decimated to ``decision_steps`` (:func:`decimate_episode`);
        None only with ``explore=True``.
    g : callable
        ``g(phi (n,)) -> (n, d - 1)``: the pattern at the episode's scale.
    space : SearchSpace
        ``min_phase_step`` / ``eps_phi`` bound the phase step per *control* step;
        ``eps_r`` / ``eps_h`` are the offset half-widths at full amplitude.
    phase_step : float
        Nominal phase step per control step.
    rng : int or Generator, optional
    mode : {"online", "plan"}
        ``"online"`` starts every forecast from the measured gyro (the predictive
        controller of Chalodhorn et al.); ``"plan"`` from the predictor's own
        forecasts (an open-loop action plan).
    phi0 : float
    clock : PhaseClock, optional
        Phase steps are taken on the clock phase (``phi = c(theta)``).
    decision_steps : int, default 1
        Control steps per decision window, m.
    horizon : int, default 1
        Windows forecast per decision, H.
    offset_scale : float, default 1.0
        Multiplies the offset half-widths (the episode's scale).
    explore : bool, default False
        Pick a random candidate instead of the best one.
    min_gain : float, default 0.0
        Keep the first candidate (the nominal phase rate, or the last window's
        under ``space.rate_change``, with no offset) unless the best one's
        predicted cost is lower by more than :meth:`gain_margin`, i.e.
        ``min_gain`` times the Gamma of the predictor's own training error over
        the horizon; 0 = always the argmin (Chalodhorn et al.).
    """

    def __init__(
        self,
        predictor: NARXPredictor | None,
        g: Callable[[np.ndarray], np.ndarray],
        space: SearchSpace,
        phase_step: float,
        rng: Any = None,
        mode: str = "online",
        phi0: float = 0.0,
        clock: PhaseClock | None = None,
        decision_steps: int = 1,
        horizon: int = 1,
        offset_scale: float = 1.0,
        explore: bool = False,
        min_gain: float = 0.0,
    ):
        if mode not in ("online", "plan"):
            raise ValueError(f"mode must be 'online' or 'plan', got {mode!r}")
        if int(decision_steps) < 1 or int(horizon) < 1:
            raise ValueError(f"decision_steps and horizon must be positive integers, got {decision_steps!r} and {horizon!r}")
        if predictor is None and not explore:
            raise ValueError("a PredictiveController needs a predictor unless explore=True")
        self.predictor, self.g, self.space = predictor, g, space
        self.phase_step, self.rng, self.mode, self.phi0, self.clock = phase_step, check_rng(rng), mode, phi0, clock
        self.decision_steps, self.horizon = int(decision_steps), int(horizon)
        self.offset_scale, self.explore = float(offset_scale), bool(explore)
        if not float(min_gain) >= 0.0:
            raise ValueError(f"min_gain must be a non-negative number, got {min_gain!r}")
        self.min_gain = float(min_gain)
        self.n_kept = 0  # decisions that kept the first candidate because no predicted gain beat the margin
        self.mode = "explore" if explore else mode
        self.n_extrapolated = 0
        self.omega: list[np.ndarray] = []  # window means (measured, or forecast in plan mode)
        self.forecast: list[np.ndarray] = []  # the chosen candidate's one-window forecast
        self.window_actions: list[np.ndarray] = []
        self._window: list[np.ndarray] = []
        self._rate = self._offset = None
        self._start: np.ndarray | None = None

    # -- the search space ------------------------------------------------------------------
    def _half_widths(self, d: int) -> np.ndarray:
        half = np.full(d - 1, float(self.space.eps_h))
        half[0] = float(self.space.eps_r)
        return half * self.offset_scale

    def _phases(self, phi: float, rates: np.ndarray, n_steps: int) -> np.ndarray:
        """Phase after ``n_steps`` control steps at per-step clock rates ``rates`` (n,)."""
        if self.clock is None or self.clock.is_identity:
            return phi + rates * n_steps
        return self.clock.phase(self.clock.clock(np.array([phi]))[0] + rates * n_steps)

    def _candidates(self, phi: float, ramp: float, d: int) -> tuple[np.ndarray, np.ndarray]:
        n = int(self.space.n_samples)
        lo, hi = self.space.min_phase_step, self.space.eps_phi
        nominal = float(np.clip(self.phase_step, lo, hi))
        rc = float(self.space.rate_change)
        if rc > 0.0:  # the phase speed changes smoothly: within rate_change of the last window's
            last = nominal if self._rate is None else float(self._rate)
            lo, hi = max(lo, last * (1.0 - rc)), min(hi, last * (1.0 + rc))
            nominal = float(np.clip(last, lo, hi))
        rates = lo + (hi - lo) * (1.0 - self.rng.random(n))  # (lo, hi]
        offsets = (2.0 * self.rng.random((n, d - 1)) - 1.0) * self._half_widths(d) * ramp
        rates[0], offsets[0] = nominal, 0.0  # the nominal pattern (or the last window's speed) is always a candidate
        return rates, offsets

    def _actions(self, phi: float, rates: np.ndarray, offsets: np.ndarray, ramp: float, j: int) -> np.ndarray:
        ph = self._phases(phi, rates, j * self.decision_steps)
        return np.column_stack([ph, ramp * self.g(ph) + offsets])

    def gain_margin(self) -> float:
        """The predicted gain a candidate needs over the first one: ``min_gain * H * sum_i lambda_i sigma^2``.

        ``sigma`` is the predictor's one-step RMS error on its training
        episodes (``train_rmse_``), so the margin is the Gamma of its own error
        summed over the horizon.  (Its held-out error, measured on the first
        predictor against the exploration episode alone, was too large: it
        blocked the real gain on a plant whose best phase speed is known.)
        """
        if self.min_gain <= 0.0 or self.predictor is None:
            return 0.0
        sigma = self.predictor.train_rmse_
        return self.min_gain * self.horizon * float(np.sum(self.space.lambdas)) * float(sigma) ** 2

    # -- one decision ----------------------------------------------------------------------
    def _decide(self, a_start: np.ndarray, ramp: float) -> None:
        d = a_start.shape[0]
        rates, offsets = self._candidates(a_start[0], ramp, d)
        if self.explore or len(self.omega) < 2:
            i = int(self.rng.integers(len(rates))) if self.explore else 0
        else:
            # each candidate holds its rate and offset over the horizon: actions at the ends of windows 1..H
            plan = np.stack([self._actions(a_start[0], rates, offsets, ramp, j) for j in range(1, self.horizon + 1)], axis=1)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ExtrapolationWarning)
                om = self.predictor.predict_sequence(self.omega[-1], self.omega[-2], plan, a_start)
            cost = gyro_cost(om.reshape(-1, 3), self.space.lambdas).reshape(om.shape[:2]).sum(axis=1)
            if any(issubclass(w.category, ExtrapolationWarning) for w in caught):
                self.n_extrapolated += 1
            i = int(np.argmin(cost))
            if i and cost[0] - cost[i] <= self.gain_margin():
                i = 0
                self.n_kept += 1
            self.forecast.append(om[i, 0])
        self._rate, self._offset = rates[i], offsets[i]

    def act(self, t: int, s_t, s_prev, a_prev, ramp: float) -> np.ndarray:
        m = self.decision_steps
        if self._rate is None or t % m == 0:  # a new window: close the last one, decide
            if a_prev is not None:
                self._window.append(np.asarray(s_t, dtype=np.float64))
                if self.mode == "plan" and self.forecast:
                    self.omega.append(self.forecast[-1])
                else:
                    self.omega.append(np.mean(self._window[-m:], axis=0))
            self._window = []
            if a_prev is None:
                self._start = np.concatenate([[self.phi0], ramp * self.g(np.array([self.phi0]))[0]])
            else:
                self._start = np.asarray(a_prev, dtype=np.float64)
            self._decide(self._start, ramp)
            self.window_actions.append(self._actions(self._start[0], np.array([self._rate]), self._offset[None, :], ramp, 1)[0])
            self._t0 = t
        else:
            self._window.append(np.asarray(s_t, dtype=np.float64))
        k = t - self._t0 + 1
        w = k / m
        phi = float(self._phases(self._start[0], np.array([self._rate]), k)[0])
        start_offset = self._start[1:] - ramp * self.g(np.array([self._start[0]]))[0]
        offset = (1.0 - w) * start_offset + w * self._offset
        return np.concatenate([[phi], ramp * self.g(np.array([phi]))[0] + offset])
