"""Pattern refinement: learn, episode by episode, a periodic correction of ``g`` that lowers the gyro.

Chalodhorn et al. (2007, 2010) learn a predictive model of the gyro signals
from the robot's own episodes, choose actions ``a = (phi, r, h)`` that
minimise ``Gamma = sum_i lambda_i omega_i^2`` of the prediction, refit the
embedding ``g`` to the optimised actions and "scale up the trajectory of the
optimisation result".  On a walk whose gyro signal is mostly a repeatable,
phase-locked rocking of the torso, a per-step choice can only react to it;
this module learns a correction of the *pattern* instead (an iterative
learning control in the frequency domain, Arimoto et al. 1984; Bristow et al.
2006), from the same black-box data (posture commands in, gyro out).

The pattern.  With the clock phase ``theta_t = theta_0 + t dtheta`` advancing
uniformly, the commanded eigenposes are the scaled curve plus a correction,

    y_t = s y_g(theta_t) + u(theta_t) + e_t,   a_t = (phi, r, h)(y_t),

where ``y_g(theta)`` is the embedded curve (``(theta, g(theta))`` in cylindrical
coordinates), ``u(theta) = sum_{k=1..K} U_k^c cos(k theta) + U_k^s sin(k theta)``
(d-vectors) the learned correction and ``e_t`` a small smooth dither (low-pass
filtered Gaussian noise) that excites the robot around the pattern; the
action ``a_t`` is ``y_t`` in cylindrical coordinates.  (With
``space="cylindrical"`` the correction offsets the action itself,
``a_t = (theta_t + u_0, s g(theta_t) + u_{1:}) + e_t``; an ``r`` offset then
enters the posture through ``cos phi, sin phi``, a response that changes with
the phase, which the model below does not capture.)

The predictive model (:func:`fit_gyro_response`).  The gyro of an episode is
a phase-locked part plus a linear finite-impulse response to the dither,

    omega_t = sum_m [alpha_m cos(m theta_t) + beta_m sin(m theta_t)] + sum_{j=0}^{L-1} H_j e_{t-j} + noise,

fitted by ridge-regularised least squares (the phase-locked coefficients
belong to each episode, the impulse response ``H_j`` (3, d) is shared by the
recent episodes).  Its frequency response at harmonic ``k`` is
``Hhat_k = sum_j H_j exp(-i k j dtheta)``.

The action choice (:func:`refine_correction`).  A periodic change ``dU_k``
(complex, ``U^c - i U^s``) of the correction moves the gyro's harmonic
``C_k = alpha_k - i beta_k`` to ``C_k + Hhat_k dU_k``, so the cycle mean of
Gamma (harmonics 1..K) is

    Gamma(dU) = 1/2 sum_k (C_k + Hhat_k dU_k)^H Lambda (C_k + Hhat_k dU_k),

minimised subject to a trust region ``1/2 sum_k |D dU_k|^2 <= delta^2``
(``D = diag(1 / w)``, ``w`` the spread of each action coordinate):
``dU_k = -(Hhat_k^H Lambda Hhat_k + rho D^2)^{-1} Hhat_k^H Lambda C_k`` with the
multiplier ``rho`` found by bisection.  Each episode retrains the model and
takes one step, kept only when the next episode measures a lower
phase-locked Gamma (all harmonics) and does not fall (:func:`refine_pattern`);
the scale grows by ``scale_step`` per accepted episode from ``start_scale``
and the correction grows with it (``(phi, r, h) -> (phi, s r, s h)``).
:func:`corrected_gait` refits ``g`` and a phase clock to the result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import scipy.linalg

from lfdkit.core.validation import check_array, check_positive, check_rng
from lfdkit.subspace.clock import fit_phase_clock
from lfdkit.subspace.cylindrical import fourier_basis

SPACES = ("eigenposes", "cylindrical")

__all__ = [
    "PatternCorrection",
    "PatternController",
    "GyroResponseModel",
    "fit_gyro_response",
    "refine_correction",
    "RefinementConfig",
    "RefinementResult",
    "refine_pattern",
    "corrected_gait",
]


@dataclass(frozen=True)
class PatternCorrection:
    """A periodic action offset ``u(theta)`` (see the module docstring).

    Attributes
    ----------
    coef : ndarray, shape (2K + 1, d)
        Fourier coefficients ``[U_0, U_1^c..U_K^c, U_1^s..U_K^s]`` (the layout of
        :func:`~lfdkit.subspace.cylindrical.fourier_basis`; ``U_0`` is kept 0).
    """

    coef: np.ndarray

    @classmethod
    def zeros(cls, n_harmonics: int, n_dims: int) -> "PatternCorrection":
        return cls(np.zeros((2 * int(n_harmonics) + 1, int(n_dims))))

    @property
    def n_harmonics(self) -> int:
        return (self.coef.shape[0] - 1) // 2

    def offset(self, theta: Any) -> np.ndarray:
        """``u(theta)``, shape (n,) -> (n, d)."""
        return fourier_basis(np.atleast_1d(np.asarray(theta, dtype=np.float64)), self.n_harmonics) @ self.coef

    def complex_harmonics(self) -> np.ndarray:
        """``U_k = U_k^c - i U_k^s``, k = 1..K, shape (K, d)."""
        K = self.n_harmonics
        return self.coef[1 : K + 1] - 1j * self.coef[K + 1 :]

    def add(self, dU: np.ndarray) -> "PatternCorrection":
        """The correction plus complex harmonic changes ``dU`` (K, d)."""
        K = self.n_harmonics
        coef = self.coef.copy()
        coef[1 : K + 1] += dU.real
        coef[K + 1 :] -= dU.imag
        return PatternCorrection(coef)

    def scaled(self, factor: float, first_column: int = 0) -> "PatternCorrection":
        """Columns ``first_column:`` times ``factor`` (1 keeps a phase offset: the scaling of ``r, h`` only)."""
        coef = self.coef.copy()
        coef[:, first_column:] *= float(factor)
        return PatternCorrection(coef)

    def rms(self, weights: np.ndarray) -> float:
        """Cycle RMS of ``u(theta) / w`` summed over the coordinates."""
        W = self.coef / np.asarray(weights, dtype=np.float64)[None, :]
        return float(np.sqrt(0.5 * np.sum(W[1:] ** 2)))


def smooth_dither(n_steps: int, n_dims: int, dt: float, cutoff_hz: float, rng: Any) -> np.ndarray:
    """Gaussian noise low-pass filtered (4th-order Butterworth, zero phase), unit RMS per column, shape (n_steps, n_dims)."""
    import scipy.signal  # 2-4 s to import: only where a dither is drawn

    rng = check_rng(rng)
    pad = int(round(1.0 / (cutoff_hz * dt))) * 4
    E = rng.standard_normal((n_steps + 2 * pad, n_dims))
    sos = scipy.signal.butter(4, cutoff_hz, fs=1.0 / dt, output="sos")
    E = scipy.signal.sosfiltfilt(sos, E, axis=0)[pad : pad + n_steps]
    return E / np.sqrt(np.mean(E**2, axis=0, keepdims=True))


class PatternController:
    """Plays the corrected, dithered pattern of the module docstring, ramped in.

    Parameters
    ----------
    embedding : CylindricalEmbedding
        ``g`` at scale 1.
    scale : float
        ``s``.
    phase_step : float
        ``dtheta`` per control step.
    correction : PatternCorrection
        ``u`` at this scale (d columns).
    dither : ndarray, shape (n_steps, d), optional
        ``e_t`` (zero when None or past its end).
    phi0 : float
    space : {"eigenposes", "cylindrical"}
        Where ``u`` and ``e`` are added.

    The ramp factor of :func:`~lfdkit.subspace.learning.run_episode` multiplies
    the whole eigenpose command (``r, h`` and the correction in cylindrical space).
    """

    mode = "pattern"

    def __init__(self, embedding: Any, scale: float, phase_step: float, correction: PatternCorrection, dither: np.ndarray | None = None, phi0: float = 0.0, space: str = "eigenposes"):
        if space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, got {space!r}")
        self.embedding, self.scale, self.phase_step, self.correction = embedding, float(scale), float(phase_step), correction
        self.dither, self.phi0, self.space = dither, float(phi0), space
        self.theta: list[float] = []
        self.applied: list[np.ndarray] = []

    def act(self, t: int, s_t, s_prev, a_prev, ramp: float) -> np.ndarray:
        theta = self.phi0 + t * self.phase_step
        u = self.correction.offset(theta)[0]
        e = np.zeros_like(u) if self.dither is None or t >= len(self.dither) else ramp * self.dither[t]
        self.theta.append(theta)
        self.applied.append(e)
        if self.space == "cylindrical":
            return np.concatenate([[theta + ramp * u[0]], ramp * (self.scale * self.embedding.g(np.array([theta]))[0] + u[1:])]) + e
        y = ramp * (self.embedding.eigenposes_on_curve(np.array([theta]), self.scale)[0] + u) + e
        a = self.embedding.to_cylindrical(y[None, :])[0]
        a[0] = theta + (a[0] - theta + np.pi) % (2.0 * np.pi) - np.pi  # the unwrapped phase next to theta
        return a


@dataclass
class GyroResponseModel:
    """The fitted model of :func:`fit_gyro_response`.

    Attributes
    ----------
    impulse : ndarray, shape (L, 3, d)
        ``H_j``.
    phase_locked : list of ndarray, each (2M + 1, 3)
        Each episode's phase-locked gyro in the layout of ``fourier_basis``.
    phase_step : float
    residual_rms : ndarray, shape (3,)
    dither_explained : float
        Fraction of the non-phase-locked gyro variance the impulse response explains.
    """

    impulse: np.ndarray
    phase_locked: list
    phase_step: float
    residual_rms: np.ndarray
    dither_explained: float

    def frequency_response(self, k: int) -> np.ndarray:
        """``Hhat_k = sum_j H_j exp(-i k j dtheta)``, shape (3, d) complex."""
        j = np.arange(self.impulse.shape[0])
        return np.tensordot(np.exp(-1j * k * j * self.phase_step), self.impulse, axes=(0, 0))

    def gyro_harmonics(self, episode: int = -1, n_harmonics: int | None = None) -> np.ndarray:
        """``C_k = alpha_k - i beta_k``, k = 1..K, of one episode's phase-locked gyro, shape (K, 3)."""
        P = self.phase_locked[episode]
        M = (P.shape[0] - 1) // 2
        K = M if n_harmonics is None else min(int(n_harmonics), M)
        return P[1 : K + 1] - 1j * P[M + 1 : M + 1 + K]


def _lagged(E: np.ndarray, n_lags: int) -> np.ndarray:
    """``[e_t, e_{t-1}, .., e_{t-L+1}]`` (zeros before the start), shape (T, d) -> (T, L d)."""
    T, d = E.shape
    X = np.zeros((T, n_lags * d))
    for j in range(n_lags):
        X[j:, j * d : (j + 1) * d] = E[: T - j]
    return X


def fit_gyro_response(
    episodes: list,
    phase_step: float,
    n_lags: int = 20,
    n_harmonics: int = 10,
    ridge: float = 1e-3,
    skip: int = 150,
) -> GyroResponseModel:
    """Fit the phase-locked + impulse-response gyro model to episodes (the module docstring).

    Parameters
    ----------
    episodes : list of (theta (T,), dither (T, d), gyro (T, 3))
        The clock phase, the dither applied and the gyro read at each step.
    phase_step : float
        ``dtheta`` per step.
    n_lags : int
        ``L``.
    n_harmonics : int
        ``M``, harmonics of the phase-locked part.
    ridge : float
        Penalty on ``H`` relative to the mean diagonal of its normal matrix.
    skip : int
        Steps dropped at each episode's start (the ramp and the first transient).

    Returns
    -------
    GyroResponseModel
    """
    check_positive(phase_step, "phase_step")
    if not episodes:
        raise ValueError("fit_gyro_response needs at least one episode, got none")
    rows, blocks, Y = [], [], []
    d = None
    for i, ep in enumerate(episodes):
        if len(ep) != 3:
            raise ValueError(f"episode {i} must be (theta, dither, gyro), got {len(ep)} items")
        theta = check_array(ep[0], f"episode {i} theta", ndim=1)
        E = check_array(ep[1], f"episode {i} dither", shape=(len(theta), None))
        G = check_array(ep[2], f"episode {i} gyro", shape=(len(theta), 3))
        if d is None:
            d = E.shape[1]
        elif E.shape[1] != d:
            raise ValueError(f"episode {i} dither has {E.shape[1]} columns, episode 0 has {d}")
        keep = slice(min(skip, len(theta)), len(theta))
        if len(theta) - keep.start < 2 * (2 * n_harmonics + 1):
            raise ValueError(f"episode {i} has {len(theta)} steps; need more than skip={skip} + {2 * (2 * n_harmonics + 1)}")
        rows.append(_lagged(E, n_lags)[keep])
        blocks.append(fourier_basis(theta[keep], n_harmonics))
        Y.append(G[keep])
    nb = blocks[0].shape[1]
    n_ep = len(episodes)
    X = np.vstack(rows)
    B = scipy.linalg.block_diag(*blocks)
    Y = np.vstack(Y)
    A = np.hstack([B, X])
    N = A.T @ A
    pen = np.zeros(A.shape[1])
    nh = X.shape[1]
    trace_h = float(np.trace(N[n_ep * nb :, n_ep * nb :])) / max(nh, 1)
    pen[n_ep * nb :] = ridge * trace_h if trace_h > 0 else 1.0  # no dither: H is not identifiable, keep it 0
    pen[: n_ep * nb] = 1e-10 * float(np.trace(N[: n_ep * nb, : n_ep * nb])) / (n_ep * nb)
    coef = scipy.linalg.solve(N + np.diag(pen), A.T @ Y, assume_a="pos")
    res = Y - A @ coef
    locked = Y - B @ coef[: n_ep * nb]
    explained = 1.0 - float(np.sum(res**2)) / max(float(np.sum((locked - locked.mean(0)) ** 2)), np.finfo(float).tiny)
    H = coef[n_ep * nb :].reshape(n_lags, d, 3).transpose(0, 2, 1)
    return GyroResponseModel(H, [coef[i * nb : (i + 1) * nb] for i in range(n_ep)], float(phase_step), np.sqrt(np.mean(res**2, axis=0)), explained)


def refine_correction(
    model: GyroResponseModel,
    correction: PatternCorrection,
    weights: Any,
    radius: float,
    lambdas: Any = (1.0, 1.0, 1.0),
    episode: int = -1,
) -> tuple[PatternCorrection, float, float]:
    """One trust-region step on the correction's harmonics (the module docstring).

    Parameters
    ----------
    model : GyroResponseModel
    correction : PatternCorrection
        The correction the model's ``episode`` ran with (at its scale).
    weights : array-like, shape (d,)
        ``w``: the spread of each action coordinate.
    radius : float
        ``delta``: the largest cycle RMS of ``dU / w`` (summed over coordinates).
    lambdas : array-like, shape (3,)
    episode : int
        Which episode's phase-locked gyro to lower.

    Returns
    -------
    new : PatternCorrection
    gamma_now, gamma_predicted : float
        Cycle mean of Gamma over harmonics 1..K before and after (predicted).
    """
    w = check_array(weights, "weights", ndim=1)
    lam = check_array(lambdas, "lambdas", shape=(3,))
    if np.any(w <= 0) or np.any(lam < 0):
        raise ValueError(f"weights must be > 0 and lambdas >= 0, got {w} and {lam}")
    check_positive(radius, "radius")
    K, d = correction.n_harmonics, correction.coef.shape[1]
    if w.shape[0] != d or model.impulse.shape[2] != d:
        raise ValueError(f"weights ({w.shape[0]}), correction ({d}) and model ({model.impulse.shape[2]}) must have the same action dimension")
    C = model.gyro_harmonics(episode, K)
    K = C.shape[0]
    Hs = [model.frequency_response(k) for k in range(1, K + 1)]
    Lam = np.diag(lam)
    D2 = np.diag(1.0 / w**2)

    def step(rho: float) -> np.ndarray:
        return np.array([-scipy.linalg.solve(H.conj().T @ Lam @ H + rho * D2, H.conj().T @ Lam @ c, assume_a="her") for H, c in zip(Hs, C)])

    def size(dU: np.ndarray) -> float:
        return float(np.sqrt(0.5 * np.sum(np.abs(dU / w) ** 2)))

    scale = max(float(np.max([np.linalg.norm(H.conj().T @ Lam @ H, 2) for H in Hs])), np.finfo(float).tiny) * float(np.max(w**2))
    lo, hi = 1e-8 * scale, 1e4 * scale
    dU = step(lo)
    if size(dU) > radius:
        for _ in range(60):
            mid = np.sqrt(lo * hi)
            if size(step(mid)) > radius:
                lo = mid
            else:
                hi = mid
        dU = step(hi)
    gamma = lambda dU_: float(0.5 * sum(np.real(np.conj(c + H @ u) @ Lam @ (c + H @ u)) for H, c, u in zip(Hs, C, dU_)))
    dU_full = np.zeros((correction.n_harmonics, d), dtype=complex)
    dU_full[:K] = dU
    return correction.add(dU_full), gamma(np.zeros_like(dU)), gamma(dU)


# --- the loop ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class RefinementConfig:
    """Settings of :func:`refine_pattern`.

    Attributes
    ----------
    n_episodes : int
        Learning episodes (all of them dithered; falls count).
    start_scale, scale_step, max_scale : float
        The scaling schedule: ``start_scale`` first, ``+ scale_step`` after each
        accepted episode.  The default starts at full scale: on the ``balanced``
        walk (stable unoptimised at every scale) a correction learned at 0.3 and
        scaled up made the walk fall at 0.8-1.0, and the gyro of the small
        pattern (0.40 rad/s at 0.3) is not smaller than at full scale.
    n_harmonics : int
        ``K`` of the correction.
    dither : float
        RMS of the dither ``e_t`` of ``r, h`` as a fraction of ``w``.
    phase_dither : float
        RMS of the phase dither (rad; ``space="cylindrical"``).
    cutoff_hz : float
        Bandwidth of the dither.
    phase_spread : float
        ``w_0`` (rad): the spread used for the phase coordinate (``space="cylindrical"``).
    space : {"eigenposes", "cylindrical"}
        Where the correction is added (:class:`PatternController`).
    radius, max_radius : float
        Initial and largest trust-region radius (RMS of ``dU / w``).
    n_lags, history, ridge, skip :
        :func:`fit_gyro_response` settings (``history``: episodes pooled).
    lambdas : tuple
        ``lambda_i`` of Gamma.
    episode_s, ramp_s : float

    Notes
    -----
    The defaults are the best measured on the ``balanced`` walk at scale 1.0
    with :class:`~lfdkit.subspace.balance.RollFeedback` and
    :class:`~lfdkit.subspace.heading.HeadingFeedback` (their defaults, the
    clip's turn rate, ``start_s = ramp_s / 2``) on every episode, seeds 0-2:
    gyro RMS of a fresh 20 s episode with the same hooks 0.268 / 0.312 /
    0.259 rad/s against 0.384 unoptimised without hooks (0.333 with them),
    no fall in the 10 learning episodes, heading within 0.5 degrees, 3.7-4.0 m
    forward; the learned walk survives 60 / 60 / 60 % of the default pushes of
    :func:`~lfdkit.subspace.pushes.push_trials` (the unoptimised walk without
    hooks 55 / 45 / 35 %, with them 65 / 65 / 75 %).  Three harmonics left
    0.77 of the unoptimised gyro on a held-out seed, five 0.70 (median of
    three held-out seeds); seven fell in up to 4 of 10 episodes.  A largest
    radius of 0.1 instead of 0.05 gives about the same gyro with 1-2 falls
    per 10 episodes.  Without the roll feedback a dither
    of 0.025-0.05 makes the unoptimised walk fall in 20-60 % of the episodes.
    """

    n_episodes: int = 10
    start_scale: float = 1.0
    scale_step: float = 0.1
    max_scale: float = 1.0
    n_harmonics: int = 5
    dither: float = 0.02
    cutoff_hz: float = 4.0
    phase_spread: float = 0.1
    phase_dither: float = 0.005
    space: str = "eigenposes"
    radius: float = 0.05
    max_radius: float = 0.05
    n_lags: int = 20
    history: int = 3
    ridge: float = 1e-3
    skip: int = 150
    lambdas: tuple = (1.0, 1.0, 1.0)
    episode_s: float = 20.0
    ramp_s: float = 2.0


@dataclass
class RefinementResult:
    """What :func:`refine_pattern` learned.

    Attributes
    ----------
    correction : PatternCorrection
        The accepted correction at ``scale``.
    scale : float
        The scale reached.
    episodes : list of EpisodeRecord
    log : list of dict
        Per episode: scale, fell, gyro RMS, the phase-locked Gamma measured and the one predicted for the next step.
    """

    correction: PatternCorrection
    scale: float
    episodes: list = field(default_factory=list)
    log: list = field(default_factory=list)

    @property
    def falls(self) -> int:
        return int(sum(e.fell for e in self.episodes))


def refine_pattern(
    sim: Any,
    gait: Any,
    config: RefinementConfig | None = None,
    rng: Any = None,
    log: Callable[[dict], None] | None = None,
    hooks: Sequence[Any] = (),
) -> RefinementResult:
    """Learn a pattern correction on a black-box robot: execute, retrain, step, scale up (module docstring).

    Each episode plays the current correction plus a fresh dither, the gyro
    model is refitted to the last ``history`` episodes, and the trust-region
    step of :func:`refine_correction` from the accepted episode's phase-locked
    gyro gives the next correction.  An episode is accepted when it did not
    fall and its measured phase-locked Gamma (all harmonics 1..10) is no larger
    than the accepted one's at this scale; then the radius grows by 1.5 (up to
    ``max_radius``).  Otherwise its correction is dropped, the accepted one
    kept and the radius halved, so the steps stop where the measured cost
    stops falling.  Each accepted episode below ``max_scale`` scales the
    pattern and the correction up by ``scale_step`` (a cylindrical
    correction's ``r, h`` only).

    Parameters
    ----------
    sim : HumanoidSim-like
        See :func:`lfdkit.subspace.learning.run_episode`.
    gait : GaitModel
    config : RefinementConfig, optional
    rng : int or Generator, optional
        Drives the dither.
    log : callable, optional
        Called with each episode's log entry.
    hooks : sequence, optional
        :func:`~lfdkit.subspace.learning.run_episode` hooks taking part in every
        episode (e.g. a heading feedback the learned gait will carry).

    Returns
    -------
    RefinementResult
    """
    from lfdkit.subspace.episodes import run_episode

    cfg = config or RefinementConfig()
    rng = check_rng(rng)
    if cfg.n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {cfg.n_episodes}")
    for name in ("start_scale", "max_scale", "dither", "cutoff_hz", "phase_spread", "radius", "max_radius", "episode_s"):
        check_positive(getattr(cfg, name), name)
    dt = sim.control_dt
    step = gait.phase_rate * dt
    emb = gait.embedding
    d = emb.n_dims_
    n_steps = int(round(cfg.episode_s / dt))
    if cfg.space not in SPACES:
        raise ValueError(f"space must be one of {SPACES}, got {cfg.space!r}")
    cyl = cfg.space == "cylindrical"
    grid = np.linspace(0.0, 2.0 * np.pi, 256, endpoint=False)
    spread = (emb.g(grid) if cyl else emb.eigenposes_on_curve(grid)).std(axis=0)
    scale = min(float(cfg.start_scale), float(cfg.max_scale))
    accepted = PatternCorrection.zeros(cfg.n_harmonics, d)
    trial = accepted
    radius = float(cfg.radius)
    data: list = []
    result = RefinementResult(accepted, scale)
    acc_idx = -1
    best_gamma: float | None = None
    for i in range(cfg.n_episodes):
        w = np.concatenate([[cfg.phase_spread], scale * spread]) if cyl else scale * spread
        amp = np.concatenate([[cfg.phase_dither], cfg.dither * w[1:]]) if cyl else cfg.dither * w
        ctrl = PatternController(emb, scale, step, trial, smooth_dither(n_steps, d, dt, cfg.cutoff_hz, rng) * amp, space=cfg.space)
        ep = run_episode(sim, gait, ctrl, scale, cfg.episode_s, cfg.ramp_s, hooks=hooks)
        result.episodes.append(ep)
        entry = {"episode": i, "scale": scale, "fell": bool(ep.fell), "gyro_rms": ep.gyro_rms}
        T = len(ep.gyro)
        if T > cfg.skip + 4 * (2 * 10 + 1):
            data.append((np.asarray(ctrl.theta[:T]), np.asarray(ctrl.applied[:T]), ep.gyro))
        if not data:
            result.log.append(entry)
            if log is not None:
                log(entry)
            continue
        model = fit_gyro_response(data[-cfg.history :], step, cfg.n_lags, 10, cfg.ridge, cfg.skip)
        lam = np.diag(np.asarray(cfg.lambdas, dtype=np.float64))
        C = model.gyro_harmonics(-1)  # all the phase-locked harmonics: energy pushed above K counts
        gamma = float(0.5 * np.sum(np.real(np.einsum("ki,ij,kj->k", C.conj(), lam, C)))) if not ep.fell else None
        ok = gamma is not None and (best_gamma is None or gamma <= best_gamma)
        if ok:
            accepted, acc_idx, best_gamma = trial, len(data) - 1, gamma
            radius = min(cfg.max_radius, 1.5 * radius)
        else:
            radius *= 0.5
        entry.update({"gamma": gamma, "accepted": bool(ok), "radius": radius})
        pos = acc_idx - (len(data) - len(model.phase_locked))  # the accepted correction's episode in the pool
        trial, predicted = accepted, None
        if acc_idx >= 0 and pos >= 0:
            trial, _, predicted = refine_correction(model, accepted, w, radius, cfg.lambdas, pos)
        entry["gamma_predicted"] = predicted
        if ok and scale < cfg.max_scale - 1e-9:
            new_scale = min(float(cfg.max_scale), round(scale + cfg.scale_step, 6))
            accepted, trial = (c.scaled(new_scale / scale, int(cyl)) for c in (accepted, trial))
            scale, best_gamma = new_scale, None
        result.log.append(entry)
        if log is not None:
            log(entry)
    result.correction, result.scale = accepted, scale
    return result


def corrected_gait(gait: Any, correction: PatternCorrection, scale: float, space: str = "eigenposes", n_frames: int = 256) -> Any:
    """The corrected pattern as a :class:`~lfdkit.subspace.learning.GaitModel` (``g`` refitted, plus a phase clock).

    One cycle of :class:`PatternController` actions (no dither, no ramp) at
    ``n_frames`` uniform clock phases is refitted: ``g'`` to the actions
    (:meth:`~lfdkit.subspace.cylindrical.CylindricalEmbedding.refit`, divided by
    ``scale`` so that ``scale g'`` is the pattern) and a phase clock to their
    phases (:func:`~lfdkit.subspace.clock.fit_phase_clock`), so that
    :class:`~lfdkit.subspace.learning.NominalController` plays it at ``scale``
    (the "scaled-up optimisation result" of Chalodhorn et al. 2007, 2010).
    """
    from lfdkit.subspace.episodes import GaitModel

    check_positive(scale, "scale")
    ctrl = PatternController(gait.embedding, scale, 2.0 * np.pi / n_frames, correction, space=space)
    A = np.array([ctrl.act(t, None, None, None, 1.0) for t in range(n_frames)])
    emb = gait.embedding.refit(A)
    emb = emb.with_coefficients(emb.coef_ / float(scale))
    return GaitModel(gait.eigenposes, emb, gait.period_s, fit_phase_clock(A[:, 0]))
