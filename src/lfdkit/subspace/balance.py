"""Lateral balance feedback whose gains are learned from the robot's own pushed episodes.

:class:`BalanceFeedback` is a :func:`~lfdkit.subspace.learning.run_episode`
hook with two gyro feedback terms on the torso roll rate ``omega_x`` (the
robot's own IMU, rad/s; ``omega_x > 0`` when the torso rolls to its right):

* the **ankle strategy** (Horak & Nashner 1986): both ankle rolls get
  ``k_a omega_x``, which turns the stance sole against the roll and moves the
  centre of pressure towards the side the body falls to;
* **lateral foot placement** (the stepping strategy; Raibert 1986; Pratt et
  al. 2006): the swing leg's hip roll gets ``k_s e_bar``, where
  ``e_t = omega_x,t - omega_ref(theta_t)`` is the roll rate's deviation from
  the walk's own phase-locked roll rate (a Fourier series of the clock phase
  ``theta_t = t dtheta`` fitted to an unpushed episode, so the rocking the
  pattern makes by itself does not move the foot) and ``e_bar`` its
  first-order low-pass (time constant ``tau_s``).  A push leaves the
  periodic pattern as an unexpected roll rate; a positive hip roll puts the
  swing foot further to the robot's left, so ``k_s < 0`` steps towards the
  side the torso falls to, which moves the foothold towards the capture
  point.  The swing leg is the one whose touch sensor reads under 2 N while
  the other carries the weight (no offset in double support or flight).

Both gains start at 0 and are learned by :func:`learn_balance`, a
deterministic compass search (Hooke & Jeeves 1961) over episodes of the
robot under training pushes (:func:`~lfdkit.subspace.pushes.push_trials`) with
the cost

    J(k) = (1 - survival of the training pushes) + gyro_weight * gyro RMS of an unpushed episode,

so the search prefers robustness first and a calm walk second (the gyro
term is the cost the pattern refinement lowers).  Each candidate meets the
same training pushes (common random numbers), drawn from a seed the
evaluation pushes never use.  The training impulses default to 1.2-2.2 N s,
the band where the outcome depends on the controller: on the ``balanced``
walk pushes under 1.2 N s are survived and pushes over 2.2 N s fall with any
gains tried, so a candidate's survival over the band separates candidates
(0.19-0.69 over one search) where the full 0.5-2.5 N s range left most of
them at the same count (0.50-0.69).

Measured (``balanced`` walk of the ``walk`` clip at scale 1.0, the search
inside :func:`lfdkit.subspace.walk.learn_walk`, 20 evaluation pushes of
:func:`~lfdkit.subspace.pushes.push_trials` with its default range, seeds 0,
1, 2; training pushes of seeds 1000-1002): the learned gains are
``(k_a, k_s)`` = (0.15, 0.025), (0.125, -0.05), (0.175, -0.025); the learned
walk survives 65 / 70 / 65 % of the pushes, the unoptimised pattern without
feedback 55 / 45 / 35 % and with the learned feedback 65 / 65 / 65 %; the
same pipeline with a hand-set ankle gain of 0.1 in place of the learned
feedback (:class:`RollFeedback`) gave 55 / 65 / 70 %.  The search reaches the hand-set
figure, not more: pushes over about 1.8 N s still fall within 0.5-1 s
whatever the gains, and the foot-placement gain stays small (|k_s| <= 0.05;
``|k_s| >= 0.3`` costs survival; on the unoptimised pattern 24 pushes of
1.8-2.2 N s at six gait phases are survived 8 times with ``k_s = 0``, 9 with
-0.2 and 3 with -0.6): a step with the pattern's own
timing comes too late, and half of the pushes meet the wrong leg swinging.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np

from lfdkit.core.validation import check_finite_float, check_positive, check_rng
from lfdkit.robots.humanoid import JOINT_NAMES
from lfdkit.subspace.cylindrical import fit_fourier, fourier_basis
from lfdkit.subspace.episodes import run_episode
from lfdkit.subspace.pushes import push_trials

__all__ = ["BalanceGains", "BalanceFeedback", "RollFeedback", "BalanceConfig", "BalanceResult", "phase_locked_roll", "learn_balance", "training_push_seed",
           "PUSH_SEED_OFFSET", "MIN_EPISODE_S"]

_SWING_N = 2.0  # a sole under this normal force (N) is in the air
PUSH_SEED_OFFSET = 1000
"""Training pushes of :func:`lfdkit.subspace.walk.learn_walk` use seed ``1000 + rng``, apart from evaluation seeds below 1000."""
MIN_EPISODE_S = 10.0
"""Learning episodes shorter than this cannot carry a training push (3-6 s in, 4 s after it): the gains stay 0."""


def training_push_seed(rng: Any) -> int:
    """The training-push seed: ``1000 + rng`` for an int ``rng``, else one drawn from the Generator ``rng``."""
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return PUSH_SEED_OFFSET + int(rng)
    return int(check_rng(rng).integers(PUSH_SEED_OFFSET, 2**31 - 1))


@dataclass(frozen=True)
class BalanceGains:
    """The learned parameters of :class:`BalanceFeedback` (plain numbers: JSON-ready via :meth:`to_dict`).

    Attributes
    ----------
    ankle_gain : float
        ``k_a``, rad of ankle roll per rad/s of torso roll rate.
    step_gain : float
        ``k_s``, rad of swing hip roll per rad/s of roll-rate deviation.
    reference : tuple of float
        Fourier coefficients ``(2M + 1,)`` of ``omega_ref(theta)`` in the layout of
        :func:`~lfdkit.subspace.cylindrical.fourier_basis` (empty: ``omega_ref = 0``).
    phase_step : float
        ``dtheta`` per control step of the clock the reference is a function of.
    """

    ankle_gain: float = 0.0
    step_gain: float = 0.0
    reference: tuple = ()
    phase_step: float = 0.0

    def to_dict(self) -> dict:
        return {"ankle_gain": float(self.ankle_gain), "step_gain": float(self.step_gain),
                "reference": [float(v) for v in self.reference], "phase_step": float(self.phase_step)}

    @classmethod
    def from_dict(cls, d: dict) -> "BalanceGains":
        """Gains from :meth:`to_dict`'s dict, checked (finite numbers, an odd-length reference)."""
        if not isinstance(d, dict):
            raise ValueError(f"balance gains must be a dict with ankle_gain, step_gain, reference, phase_step, got {type(d).__name__}")
        ref = tuple(check_finite_float(v, "balance reference") for v in d.get("reference", ()))
        if ref and len(ref) % 2 != 1:
            raise ValueError(f"balance reference must hold 2M + 1 Fourier coefficients, got {len(ref)}")
        return cls(check_finite_float(d.get("ankle_gain", 0.0), "ankle_gain"), check_finite_float(d.get("step_gain", 0.0), "step_gain"), ref,
                   check_positive(check_finite_float(d.get("phase_step", 0.0), "phase_step"), "phase_step", strict=False))


class BalanceFeedback:
    """Ankle-roll damping plus swing-leg hip-roll placement on the torso roll rate (module docstring).

    Parameters
    ----------
    gains : BalanceGains, optional
        Zero gains (no feedback) by default.
    start_s : float, default 2.0
        Seconds from the episode start before the feedback acts (the pattern's ramp-up).
    tau_s : float, default 0.1
        Low-pass time constant of the roll-rate deviation (s).  An unfiltered
        deviation with ``|k_s| >= 0.15`` lets the swing leg's reaction torque
        roll the torso back into the gyro and the unpushed walk falls; 0.05 s
        still does at ``k_s = -0.2``, 0.1 s does not.
    """

    def __init__(self, gains: BalanceGains | None = None, start_s: float = 2.0, tau_s: float = 0.1):
        self.gains = BalanceGains() if gains is None else gains
        if not isinstance(self.gains, BalanceGains):
            raise ValueError(f"gains must be a BalanceGains, got {type(gains).__name__}")
        self.start_s = check_positive(start_s, "start_s", strict=False)
        self.tau_s = check_positive(tau_s, "tau_s", strict=False)
        self._hips = [JOINT_NAMES.index(n) for n in ("left_hip_roll", "right_hip_roll")]
        self._ankles = [JOINT_NAMES.index(n) for n in ("left_ankle_roll", "right_ankle_roll")]
        self._ref = np.asarray(self.gains.reference, dtype=np.float64)
        self.dt = 0.02
        self._sim = None
        self._e = 0.0

    def __repr__(self) -> str:
        g = self.gains
        return f"BalanceFeedback(ankle_gain={g.ankle_gain:g}, step_gain={g.step_gain:g}, start_s={self.start_s!r}, tau_s={self.tau_s!r})"

    def reset(self, sim: Any) -> None:
        self.dt = check_positive(sim.control_dt, "sim.control_dt")
        self._sim = sim
        self._e = 0.0
        if self.gains.step_gain != 0.0 and not hasattr(sim, "foot_contacts"):
            raise ValueError("BalanceFeedback with a step gain needs sim.foot_contacts() (the soles' touch sensors)")

    def deviation(self, t: int, omega_x: float) -> float:
        """``e`` of the reading ``omega_x`` taken at the end of step ``t - 1``."""
        if self._ref.size == 0 or t < 1:
            return omega_x
        theta = np.array([(t - 1) * self.gains.phase_step])
        return omega_x - float(fourier_basis(theta, (self._ref.size - 1) // 2)[0] @ self._ref)

    def command(self, t: int, q: np.ndarray, gyro: np.ndarray) -> np.ndarray:
        """The posture command (J,) with the ankle and swing-hip roll offsets (``gyro`` (3,): the last reading)."""
        w = float(gyro[0])
        a = 1.0 if self.tau_s <= 0.0 else min(1.0, self.dt / self.tau_s)
        self._e += a * (self.deviation(t, w) - self._e)
        g = self.gains
        if t * self.dt < self.start_s - 1e-9 or (g.ankle_gain == 0.0 and g.step_gain == 0.0):
            return q
        q = np.array(q, dtype=np.float64, copy=True)
        q[self._ankles] += g.ankle_gain * w
        if g.step_gain != 0.0:
            f = self._sim.foot_contacts()
            left_swing, right_swing = f[0] < _SWING_N <= f[1], f[1] < _SWING_N <= f[0]
            if left_swing or right_swing:
                q[self._hips[0 if left_swing else 1]] += g.step_gain * self._e
        return q


class RollFeedback(BalanceFeedback):
    """Ankle-roll damping of the torso's roll rate with a hand-set gain (a :func:`run_episode` hook).

    Both ankle rolls get ``gain`` times the last torso gyro roll-rate reading
    ``omega_x`` (rad/s, the robot's own IMU; no model):
    ``q_ankle_roll += gain * omega_x`` for every command from ``start_s`` on.
    The stance ankle then turns the sole against the torso's roll, which
    moves the centre of pressure towards the side the body falls to (the ankle
    strategy of balance, Horak & Nashner 1986; Stephens & Atkeson 2010); the
    swing ankle's offset does not matter.  It is the ankle term of
    :class:`BalanceFeedback` alone, whose gains :func:`learn_balance` learns
    from pushed episodes.

    On the unoptimised ``balanced`` walk at scale 1.0 under the default pushes
    of :func:`~lfdkit.subspace.pushes.push_trials` it raises survival from 55/45/35 % to 65/60/75 %
    (seeds 0, 1, 2; 35/35/40 % to 65/70/75 % with the gyro heading feedback of
    :class:`lfdkit.subspace.heading.HeadingFeedback` on both): every push below
    1.5 N s is survived, against 74 % without it (65 / 65 / 75 % with the
    heading feedback's defaults).  Gains 0.05-0.3 give the
    same figures within a push or two; 0.1 is the best measured.

    Parameters
    ----------
    gain : float, default 0.1
        rad of ankle roll per rad/s of torso roll rate (>= 0; 0 = off).
    start_s : float, default 2.0
        Seconds from the episode start before the feedback acts (the ramp-up of the pattern).
    """

    def __init__(self, gain: float = 0.1, start_s: float = 2.0):
        self.gain = check_positive(gain, "RollFeedback.gain", strict=False)
        super().__init__(BalanceGains(ankle_gain=self.gain), start_s=check_positive(start_s, "RollFeedback.start_s", strict=False))

    def __repr__(self) -> str:
        return f"RollFeedback(gain={self.gain!r}, start_s={self.start_s!r})"


def _reference_steps(n_harmonics: int = 10, skip: int = 150) -> int:
    """Fewest readings :func:`phase_locked_roll` fits: the skipped ramp-up plus 4 per coefficient."""
    return skip + 4 * (2 * n_harmonics + 1)


def phase_locked_roll(gyro: np.ndarray, phase_step: float, n_harmonics: int = 10, skip: int = 150) -> tuple:
    """Fourier coefficients (2M + 1,) of the roll rate ``gyro[:, 0]`` over the clock phase ``theta_t = t dtheta``.

    ``gyro`` (T, 3) is one episode's readings (``gyro[t]`` at the end of step
    ``t``); the first ``skip`` steps (the ramp-up) are left out.  Least squares
    by :func:`~lfdkit.subspace.cylindrical.fit_fourier`.
    """
    G = np.asarray(gyro, dtype=np.float64)
    check_positive(phase_step, "phase_step")
    if G.ndim != 2 or G.shape[1] != 3 or len(G) < _reference_steps(n_harmonics, skip):
        raise ValueError(f"gyro must be (T, 3) with T > {_reference_steps(n_harmonics, skip) - 1} steps, got shape {G.shape}")
    theta = np.arange(len(G))[skip:] * float(phase_step)
    return tuple(float(v) for v in fit_fourier(theta, G[skip:, :1], n_harmonics)[:, 0])


@dataclass(frozen=True)
class BalanceConfig:
    """Settings of :func:`learn_balance`.

    Attributes
    ----------
    n_pushes : int
        Training pushes per candidate (:func:`~lfdkit.subspace.pushes.push_trials` with its default timing).
    max_evaluations : int
        Candidates evaluated (the start included).
    steps : (float, float)
        Initial compass steps of ``(k_a, k_s)``; halved after a sweep without improvement.
    bounds : (float, float)
        ``|k_a| <= bounds[0]``, ``|k_s| <= bounds[1]``.
    min_step : float
        The search stops when every step is below this.
    gyro_weight : float
        Weight (per rad/s) of the unpushed episode's gyro RMS in the cost.
    episode_s : float
        Duration of the unpushed episode that measures the gyro and the phase-locked roll rate.
    impulse_range : (float, float)
        Impulses (N s) of the training pushes: the band where the outcome
        depends on the gains (module docstring).
    """

    n_pushes: int = 16
    max_evaluations: int = 13
    steps: tuple = (0.1, 0.1)
    bounds: tuple = (0.4, 0.4)
    min_step: float = 0.02
    gyro_weight: float = 1.0
    episode_s: float = 20.0
    impulse_range: tuple = (1.2, 2.2)


@dataclass
class BalanceResult:
    """What :func:`learn_balance` found.

    Attributes
    ----------
    gains : BalanceGains
        The best candidate (its reference refitted on its own unpushed episode).
    cost : float
    history : list of dict
        Per candidate: ``ankle_gain``, ``step_gain``, ``survival``, ``gyro_rms``, ``fell`` (unpushed), ``cost``.
    pushed_episodes, pushed_falls : int
        Training episodes with a push, and the falls among them.
    """

    gains: BalanceGains
    cost: float
    history: list = field(default_factory=list)
    pushed_episodes: int = 0
    pushed_falls: int = 0

    @property
    def survival(self) -> float:
        """Training-push survival of the chosen gains."""
        best = min(self.history, key=lambda h: h["cost"]) if self.history else None
        return float("nan") if best is None else float(best["survival"])

    def to_dict(self) -> dict:
        return {"gains": self.gains.to_dict(), "cost": float(self.cost), "history": list(self.history),
                "pushed_episodes": int(self.pushed_episodes), "pushed_falls": int(self.pushed_falls)}


def learn_balance(
    sim: Any,
    gait: Any,
    make_controller: Callable[[], Any],
    push_seed: int,
    config: BalanceConfig | None = None,
    start: BalanceGains | None = None,
    hooks: Sequence[Any] = (),
    ramp_s: float = 2.0,
    log: Callable[[dict], None] | None = None,
) -> BalanceResult:
    """Learn the gains of :class:`BalanceFeedback` by compass search over pushed episodes (module docstring).

    Every candidate ``k = (k_a, k_s)`` runs one unpushed episode (its gyro RMS;
    its phase-locked roll rate, :func:`phase_locked_roll`, becomes the
    candidate's reference) and ``config.n_pushes`` pushed episodes with the
    pushes of ``push_seed`` (the same for every candidate).  From ``start``
    (zero gains by default) each sweep tries ``k +/- step`` along each
    coordinate and moves to the first that lowers the cost; a sweep without
    improvement halves the steps.  The search ends after
    ``max_evaluations`` candidates or when every step is below ``min_step``.

    Parameters
    ----------
    sim : HumanoidSim-like
        :func:`~lfdkit.subspace.pushes.push_trials`'s simulator (with ``foot_contacts()``).
    gait : GaitModel
    make_controller : callable
        A fresh controller of the pattern the feedback is learned for.
    push_seed : int
        Seed of the training pushes (keep it apart from the seeds that evaluate).
    config : BalanceConfig, optional
    start : BalanceGains, optional
        Starting gains (their reference is refitted).
    hooks : sequence, optional
        Further hooks of every episode (e.g. a heading feedback), before the balance feedback.
    ramp_s : float, default 2.0
    log : callable, optional
        Called with each candidate's history entry.

    Returns
    -------
    BalanceResult
    """
    cfg = config or BalanceConfig()
    for name in ("n_pushes", "max_evaluations"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"BalanceConfig.{name} must be an integer >= 1, got {v!r}")
    if isinstance(push_seed, bool) or not isinstance(push_seed, (int, np.integer)):
        raise ValueError(f"push_seed must be an integer, got {push_seed!r}")
    steps = np.array([check_positive(s, "BalanceConfig.steps") for s in cfg.steps], dtype=np.float64)
    bounds = np.array([check_positive(b, "BalanceConfig.bounds") for b in cfg.bounds], dtype=np.float64)
    if steps.shape != (2,) or bounds.shape != (2,):
        raise ValueError(f"BalanceConfig.steps and bounds must be pairs (ankle, step), got {cfg.steps!r} and {cfg.bounds!r}")
    phase_step = gait.phase_rate * sim.control_dt
    start = start or BalanceGains()
    result = BalanceResult(start, float("inf"))
    cache: dict = {}

    def evaluate(k: np.ndarray) -> float:
        key = tuple(np.round(k, 6))
        if key in cache:
            return cache[key][0]
        trial = BalanceGains(float(k[0]), float(k[1]), start.reference, phase_step)
        ep = run_episode(sim, gait, make_controller(), 1.0, cfg.episode_s, ramp_s, hooks=(*hooks, BalanceFeedback(trial, start_s=ramp_s)))
        if len(ep.gyro) >= _reference_steps():
            trial = replace(trial, reference=phase_locked_roll(ep.gyro, phase_step))
        rep = push_trials(sim, gait, make_controller, 1.0, n_pushes=int(cfg.n_pushes), impulse_range=cfg.impulse_range, seed=int(push_seed), ramp_s=ramp_s,
                          hooks=(*hooks, BalanceFeedback(trial, start_s=ramp_s)))
        cost = (1.0 - rep.survival) + float(cfg.gyro_weight) * ep.gyro_rms + (1.0 if ep.fell else 0.0)
        entry = {"ankle_gain": float(k[0]), "step_gain": float(k[1]), "survival": float(rep.survival), "gyro_rms": float(ep.gyro_rms),
                 "fell": bool(ep.fell), "cost": float(cost)}
        result.history.append(entry)
        result.pushed_episodes += len(rep.pushes)
        result.pushed_falls += sum(not p.survived for p in rep.pushes)
        cache[key] = (cost, trial)
        if log is not None:
            log(entry)
        if cost < result.cost:
            result.gains, result.cost = trial, cost
        return cost

    k = np.array([start.ankle_gain, start.step_gain], dtype=np.float64)
    best = evaluate(k)
    while len(result.history) < cfg.max_evaluations and np.any(steps >= cfg.min_step):
        moved = False
        for i in range(2):
            for sgn in (1.0, -1.0):
                if len(result.history) >= cfg.max_evaluations or steps[i] < cfg.min_step:
                    break
                cand = k.copy()
                cand[i] = np.clip(cand[i] + sgn * steps[i], -bounds[i], bounds[i])
                if np.allclose(cand, k):
                    continue
                c = evaluate(cand)
                if c < best - 1e-12:
                    k, best, moved = cand, c, True
                    break
        if not moved:
            steps *= 0.5
    return result
