"""The learning loop of Chalodhorn et al. (2007, 2010): steps 1-7 with motion scaling.

1. PCA of the human gait (:class:`~lfdkit.subspace.eigenposes.Eigenposes`);
2. the cylindrical action-subspace embedding ``[r, h] = g(phi)``;
3. execute the (scaled) pattern on the robot, projected back to joint angles;
4. train the NARX gyro predictor on the recorded sensory-motor data;
5. choose actions with the predictor (model-predictive action selection);
6. execute them and record the gyro;
7. repeat 4-6.

Motion scaling: the pattern is scaled about the subspace origin (the mean
posture), ``(phi, r, h) -> (phi, s r, s h)``.  Learning starts at ``s = 0.3``
(scaled further down until the unoptimised pattern is stable); once an
optimised episode is stable, ``g`` is refitted to the executed (optimised)
actions and that result is scaled up by ``scale_step`` towards 1.0.

A scale counts as learned only when the learned controller walks it again in
a confirmation: ``confirm_episodes`` fresh episodes of the same predictor,
cadence and ``g`` with a new random stream for the candidates.  So
``LearningResult.max_stable_scale`` is a scale the learned controller
(:meth:`LearningResult.controller`) has walked at least twice, not the best of
many tries.

A fall (torso below 70 % of standing height or tilted more than 30 degrees)
ends the episode; it is recorded, its data still train the predictor, and
learning continues.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from lfdkit.core.validation import check_rng

from lfdkit.subspace.action_selection import SearchSpace
from lfdkit.subspace.controllers import NominalController, PredictiveController, decimate_episode
from lfdkit.subspace.cylindrical import CylindricalEmbedding
from lfdkit.subspace.episodes import EpisodeRecord, GaitModel, build_gait, run_episode
from lfdkit.subspace.narx import NARXPredictor

__all__ = [
    "GaitModel",
    "decimate_episode",
    "EpisodeRecord",
    "LearningConfig",
    "LearningResult",
    "NominalController",
    "PredictiveController",
    "run_episode",
    "learn_gait",
]


# --- the loop -------------------------------------------------------------------------------
@dataclass(frozen=True)
class LearningConfig:
    """Settings of :func:`learn_gait`.

    Attributes
    ----------
    start_scale : float
        First scale tried (0.3 as in Chalodhorn et al.).
    scale_step : float
        Increment when an optimised episode is stable.
    max_scale : float
    min_scale : float
        Lowest scale tried when scaling down to find a stable start.
    max_episodes : int
        Budget of episodes (all kinds).
    retries_per_scale : int
        Failed optimised episodes allowed at one scale before the step is
        halved / learning stops (at least ``1 + len(cadences)``).
    optimise_episodes : int
        Stable optimised episodes run at a scale (repeating steps 4-6) before scaling up.
    episode_s : float
    ramp_s : float or None
        Seconds over which the pattern's amplitude ramps up from the mean
        posture; None = 2 s (:func:`lfdkit.subspace.walk.learn_walk` uses its preset's).
    history : int
        Number of most recent episodes the predictor is trained on.
    space : SearchSpace or None
        None: :func:`default_space`.
    mode : {"online", "plan"}
    n_kernels : int
    decision_steps : int
        Control steps per decision window, m (the predictor's time step is
        ``m * control_dt``).
    horizon : int
        Windows forecast per decision, H.
    explore_episodes : int
        Episodes of random candidates (persistent excitation) at the first
        stable scale, before the first optimised episode.
    cadences : tuple of float
        Timing learned from falls, in multiples of the human's cadence: after
        each fall at a scale the next episode there runs at the untried
        cadence nearest (in ratio) to the one learned so far, the faster of
        two equally near; the first that walks the whole episode is kept for
        the larger scales.  Empty = the human's cadence throughout (the
        published loop).  A small robot walking a human pattern needs shorter
        steps in time (dynamic similarity at equal Froude number
        ``v^2 / (g L)``, Alexander & Jayes 1983, makes the cadence scale as
        ``1 / sqrt(L)`` with leg length ``L``): episodes of the literal pipeline
        above 0.3 of full scale survive only at 2-3 x the human's cadence (at
        1 x none does, nor at 0.5-0.8 x), and at 0.8 of full scale the nominal
        pattern with a 10 s ramp walks at 2.2-2.6 x and falls at 2.0 and 2.8 x.
        The default is the human's cadence and faster, finer between 2 and 3.
    confirm_episodes : int
        Fresh episodes of the learned controller (the same predictor, cadence
        and ``g``, a new random stream) that must also walk the whole episode
        before a scale counts as stable; a fall among them counts as a fall
        at that scale and cadence.  0 = any stable episode counts (the best
        of many tries: on the literal pipeline, 40 episodes, a fresh episode
        at that scale then walked on 1 of 3 seeds).  With 1 (the default),
        fresh episodes at the loop's scale walked 5 of 5 on every tuning seed
        (0.8 / 0.825 / 0.825 of full scale); 2 gave 0.75 / 0.85 / 0.75, also 5 of 5.
    min_gain : float
        :class:`PredictiveController`'s margin: a candidate replaces the
        nominal phase rate only when its predicted cost is lower by more than
        ``min_gain`` times the Gamma of the predictor's own one-step error
        over the horizon.  1 (the default) keeps the literal loop's learned
        controller from following fitted noise; 0 = the plain argmin
        (Chalodhorn et al.).  Literal pipeline, tuning seeds, 40 episodes,
        one confirmation: 0 gave 0.8 / 0.8 / 0.75 with fresh episodes walking
        4 / 5 / 5 of 5; 1 gave 0.8 / 0.825 / 0.825 with 5 / 5 / 5.
    """

    start_scale: float = 0.3
    scale_step: float = 0.1
    max_scale: float = 1.0
    min_scale: float = 0.1
    max_episodes: int = 30
    retries_per_scale: int = 3
    optimise_episodes: int = 1
    episode_s: float = 20.0
    ramp_s: float | None = None
    history: int = 6
    space: SearchSpace | None = None
    mode: str = "online"
    n_kernels: int = 60
    decision_steps: int = 3
    horizon: int = 5
    explore_episodes: int = 1
    cadences: tuple = (1.0, 1.25, 1.6, 2.0, 2.25, 2.5, 2.75, 3.0)
    confirm_episodes: int = 1
    min_gain: float = 1.0

    def __post_init__(self) -> None:
        for name, low in (("decision_steps", 1), ("horizon", 1), ("explore_episodes", 0), ("confirm_episodes", 0), ("optimise_episodes", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"LearningConfig.{name} must be an integer >= {low}, got {v!r}")
        if not (isinstance(self.min_gain, (int, float, np.floating)) and np.isfinite(self.min_gain) and self.min_gain >= 0):
            raise ValueError(f"LearningConfig.min_gain must be a finite number >= 0, got {self.min_gain!r}")
        try:
            bad = [c for c in self.cadences if not (np.isfinite(float(c)) and float(c) > 0)]
        except (TypeError, ValueError):
            bad = [self.cadences]
        if bad:
            raise ValueError(f"LearningConfig.cadences must be positive numbers (multiples of the human's cadence), got {self.cadences!r}")


@dataclass
class LearningResult:
    """Outcome of :func:`learn_gait`.

    ``embedding`` is the learned ``g`` at full scale (the human pattern refitted
    to the optimised actions), ``predictor`` the NARX predictor and ``cadence``
    the timing (x the human's) of the controller that walked
    ``max_stable_scale`` and its confirmation (with ``confirm_episodes = 0``
    or before any confirmation: the last predictor and the last stable
    cadence); ``space`` and ``config`` what the controllers used.
    """

    episodes: list = field(default_factory=list)
    max_stable_scale: float = 0.0
    best_episode: int | None = None
    embedding: CylindricalEmbedding | None = None
    predictor: NARXPredictor | None = None
    log: list = field(default_factory=list)
    space: SearchSpace | None = None
    config: LearningConfig | None = None
    cadence: float = 1.0

    @property
    def best(self) -> EpisodeRecord | None:
        return None if self.best_episode is None else self.episodes[self.best_episode]

    def controller(self, gait: GaitModel, scale: float, control_dt: float, rng: Any = None) -> PredictiveController:
        """The learned controller at ``scale``: the predictor of ``max_stable_scale`` choosing actions around the learned ``g`` at the learned cadence."""
        if self.predictor is None or self.embedding is None or self.config is None:
            raise ValueError("this learning run trained no predictor (it ended before its first optimised episode)")
        return _predictive_controller(self.predictor, _scaled_g(self.embedding, scale), self.space, self.cadence,
                                      gait.phase_rate * control_dt, rng, self.config, gait, scale)


def default_space(
    gait: GaitModel,
    control_dt: float,
    n_samples: int = 32,
    lambdas: tuple[float, float, float] = (1.0, 1.0, 0.25),
    phase_step_range: tuple[float, float] = (0.3, 1.7),
    eps_r: float = 0.0,
    eps_h: float = 0.0,
) -> SearchSpace:
    """Search space with phase steps in ``phase_step_range`` x the nominal step ``phase_rate * control_dt``.

    The default (0.3, 1.7) lets the optimiser slow the gait to a third or speed
    it up by 70 %; a dynamically balanced pattern needs its timing kept (the
    ``balanced`` preset of :mod:`lfdkit.subspace.walk` uses (0.9, 1.1)).
    ``eps_r = eps_h = 0`` (the default) is motion-phase optimisation; positive
    half-widths (at full scale) also search ``r`` and ``h`` around ``g(phi)``.
    Gamma weighs the yaw rate a quarter (``lambda = (1, 1, 0.25)``): turning
    is part of walking, tipping is not.
    """
    lo, hi = (float(v) for v in phase_step_range)
    if not 0.0 <= lo < hi:
        raise ValueError(f"phase_step_range must be (lo, hi) with 0 <= lo < hi, got {phase_step_range!r}")
    step = gait.phase_rate * control_dt
    return SearchSpace(eps_phi=hi * step, eps_r=float(eps_r), eps_h=float(eps_h), min_phase_step=lo * step, n_samples=n_samples, lambdas=tuple(lambdas))


def _scaled_g(embedding: CylindricalEmbedding, factor: float):
    return lambda phi: factor * embedding.g(phi)


def _predictive_controller(predictor, g, space: SearchSpace, cadence: float, step: float, rng: Any, cfg: LearningConfig, gait: GaitModel,
                           offset_scale: float, explore: bool = False) -> PredictiveController:
    """The loop's :class:`PredictiveController` at a cadence (x the human's nominal phase step ``step``)."""
    return PredictiveController(
        predictor, g, _scaled_space(space, cadence), cadence * step, rng, cfg.mode, clock=gait.clock,
        decision_steps=cfg.decision_steps, horizon=cfg.horizon, offset_scale=offset_scale, explore=explore, min_gain=cfg.min_gain,
    )


def _next_cadence(current: float, tried: list, cadences: tuple) -> float | None:
    """The cadence of the next try at a scale: ``current`` first, then the untried one nearest in ratio (faster on ties); None when all fell."""
    if not tried:
        return float(current)
    left = [float(c) for c in cadences if all(abs(c - t) > 1e-9 for t in tried)]
    if not cadences:
        return float(current)
    if not left:
        return None
    return min(left, key=lambda c: (abs(np.log(c / current)), -c))


def _scaled_space(space: SearchSpace, cadence: float) -> SearchSpace:
    """The search space around a cadence ``cadence`` x the human's (phase-step bounds scaled)."""
    from dataclasses import replace

    return replace(space, eps_phi=min(space.eps_phi * cadence, 2 * np.pi - 1e-9), min_phase_step=space.min_phase_step * cadence)


def learn_gait(
    sim: Any,
    gait: GaitModel,
    config: LearningConfig | None = None,
    rng: Any = None,
    progress: bool = True,
    log: Callable[[dict], None] | None = None,
    hooks: Sequence[Any] = (),
) -> LearningResult:
    """Run the learning loop with motion scaling on a black-box robot.

    1. Run the unoptimised pattern from ``start_scale``, scaling down until an
       episode is stable; then ``explore_episodes`` episodes of random
       candidates there (persistent excitation).
    2. Train the NARX predictor on the last ``history`` episodes, decimated to
       the decision windows (:func:`~lfdkit.subspace.controllers.decimate_episode`).
    3. Run an optimised episode (:class:`PredictiveController`) at the target
       scale, then ``confirm_episodes`` fresh episodes of the same controller
       (new random streams); when all walk, the scale is learned: ``g`` is
       refitted to the optimised episode's actions (when ``r``/``h`` are
       searched) and the target rises by ``scale_step``.  A fall retries at
       the next cadence, and after ``retries_per_scale`` falls the step is
       halved.
    4. Repeat 2-3 until the budget or ``max_scale``.

    Parameters
    ----------
    sim : HumanoidSim-like
    gait : GaitModel
        The human pattern at full scale.
    config : LearningConfig, optional
    rng : int or Generator, optional
    progress : bool, default True
        Show a tqdm bar over episodes.
    log : callable, optional
        Called with each episode's summary dict.
    hooks : sequence, optional
        :func:`run_episode` hooks taking part in every episode (feedback the
        learned gait carries, e.g. :class:`lfdkit.subspace.heading.HeadingFeedback`).

    Returns
    -------
    LearningResult
        ``max_stable_scale`` is the largest scale at which an optimised
        episode and its ``confirm_episodes`` confirmations (fresh random
        streams) all lasted their whole duration without a fall, or the
        scale of the stable unoptimised start when none was confirmed above
        it (the nominal pattern is deterministic); with
        ``confirm_episodes = 0``, the largest scale of any episode that did
        not fall.
    """
    cfg = config or LearningConfig()
    if cfg.ramp_s is None:
        from dataclasses import replace

        cfg = replace(cfg, ramp_s=2.0)
    rng = check_rng(rng)
    space = cfg.space or default_space(gait, sim.control_dt)
    step = gait.phase_rate * sim.control_dt
    m = int(cfg.decision_steps)
    result = LearningResult(space=space, config=cfg)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=cfg.max_episodes, desc="learning episodes", unit="ep")

    def record(ep: EpisodeRecord, note: str, counts: bool = True) -> None:
        result.episodes.append(ep)
        entry = {"episode": len(result.episodes) - 1, **ep.summary(), "note": note}
        result.log.append(entry)
        if log is not None:
            log(entry)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(scale=ep.scale, fell=ep.fell, gyro=round(ep.gyro_rms, 3))
        if counts and not ep.fell and ep.scale >= result.max_stable_scale:
            result.max_stable_scale = ep.scale
            result.best_episode = len(result.episodes) - 1

    def controller(predictor, emb, factor, target, cadence, explore=False, stream=None):
        return _predictive_controller(predictor, _scaled_g(emb, factor), space, cadence, step, rng if stream is None else stream, cfg, gait, target, explore)

    # step 1: scale the human pattern down until it is stable, then excite it there
    scale = cfg.start_scale
    emb_ref, scale_ref = gait.embedding, 1.0  # g at scale s is (s / scale_ref) * emb_ref.g
    while True:
        ep = run_episode(sim, gait, NominalController(_scaled_g(emb_ref, scale), step, clock=gait.clock), scale, cfg.episode_s, cfg.ramp_s, hooks=hooks)
        record(ep, "unoptimised pattern")
        if not ep.fell or scale - cfg.scale_step < cfg.min_scale - 1e-9 or len(result.episodes) >= cfg.max_episodes:
            break
        scale = round(scale - cfg.scale_step, 6)
    stable_scale = None if ep.fell else scale
    for _ in range(int(cfg.explore_episodes)):
        if len(result.episodes) >= cfg.max_episodes:
            break
        record(run_episode(sim, gait, controller(None, emb_ref, scale, scale, 1.0, explore=True), scale, cfg.episode_s, cfg.ramp_s, hooks=hooks), "exploration (random candidates)")
    target = scale if stable_scale is None else min(cfg.max_scale, round(scale + cfg.scale_step, 6))
    fails = 0
    stable_here = 0
    cadence = 1.0  # learned timing, a multiple of the human's cadence
    tried: list[float] = []  # cadences that fell at the current target scale
    confirmed = None  # (predictor, cadence, emb_ref, scale_ref) of the largest confirmed scale

    def confirm(predictor, trial: float) -> bool:
        """Fresh episodes of the learned controller at ``target`` (new random streams); True when all walk."""
        for _ in range(int(cfg.confirm_episodes)):
            if len(result.episodes) >= cfg.max_episodes:
                return False
            fresh = np.random.default_rng(rng.integers(2**63 - 1))
            ctrl = controller(predictor, emb_ref, target / scale_ref, target, trial, stream=fresh)
            ep = run_episode(sim, gait, ctrl, target, cfg.episode_s, cfg.ramp_s, hooks=hooks)
            record(ep, f"confirmation ({cfg.mode}, cadence x{trial:.3g}, a fresh random stream)", counts=False)
            if ep.fell:
                return False
        return True
    # steps 2-4 with scale-up
    while len(result.episodes) < cfg.max_episodes:
        train = [decimate_episode(e.gyro, e.actions, m) for e in result.episodes[-cfg.history :]]
        train = [t for t in train if len(t[0]) > 3]
        if not train:
            break
        predictor = NARXPredictor(n_kernels=cfg.n_kernels, rng=rng).fit(train)
        result.predictor = predictor
        trial = _next_cadence(cadence, tried, cfg.cadences)
        ctrl = controller(predictor, emb_ref, target / scale_ref, target, trial)
        ep = run_episode(sim, gait, ctrl, target, cfg.episode_s, cfg.ramp_s, hooks=hooks)
        record(ep, f"optimised ({cfg.mode}, cadence x{trial:.3g}), {ctrl.n_extrapolated} extrapolating decisions, "
                   f"{ctrl.n_kept} kept the nominal rate", counts=cfg.confirm_episodes < 1)
        best_here = len(result.episodes) - 1
        if not ep.fell and cfg.confirm_episodes > 0 and stable_here + 1 >= cfg.optimise_episodes:
            if confirm(predictor, trial):
                if target >= result.max_stable_scale:
                    result.max_stable_scale, result.best_episode = target, best_here
                    confirmed = (predictor, trial, emb_ref, scale_ref)
            else:
                ep = result.episodes[-1]  # the confirmation's fall counts as a fall at this scale and cadence
        if not ep.fell:
            fails = 0
            tried = []
            cadence = result.cadence = trial
            stable_scale = target
            stable_here += 1
            if stable_here < cfg.optimise_episodes:
                continue
            stable_here = 0
            # refit g to the executed, optimised actions after the ramp; that result is what gets scaled up
            after = ep.actions[int(round(cfg.ramp_s / sim.control_dt)) :]
            if not space.phase_only and len(after) > 4 * emb_ref.n_harmonics + 4:
                emb_ref, scale_ref = emb_ref.refit(after), target
            if target >= cfg.max_scale - 1e-9:
                break
            target = min(cfg.max_scale, round(target + cfg.scale_step, 6))
        else:
            fails += 1
            tried.append(trial)
            if fails >= max(cfg.retries_per_scale, len(cfg.cadences) + 1) or (cfg.cadences and _next_cadence(cadence, tried, cfg.cadences) is None):
                if stable_scale is not None and target - stable_scale > cfg.scale_step / 4 + 1e-9:
                    target = round(stable_scale + (target - stable_scale) / 2, 6)  # try half the step
                    fails = 0
                    tried = []
                else:
                    break
    if bar is not None:
        bar.close()
    if confirmed is not None:  # the learned controller is the one confirmed at the largest stable scale
        result.predictor, result.cadence, emb_ref, scale_ref = confirmed
    result.embedding = emb_ref.with_coefficients(emb_ref.coef_ * (1.0 / scale_ref))
    return result


__all__ += ["build_gait", "default_space"]
