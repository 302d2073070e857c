"""High-level API: learn a humanoid walk from a human clip, save it, play it back.

    >>> from lfdkit.subspace.walk import learn_walk, play_walk
    >>> result = learn_walk("walk", out="walk-run")        # doctest: +SKIP
    >>> episode = play_walk("walk-run")                     # doctest: +SKIP

Files written to ``out``: ``gait.npz`` (eigenposes, human and optimised
embedding coefficients, the best episode's actions), ``episodes.npz`` (every
episode's actions, gyro, torso height/tilt/xy), ``log.jsonl`` (one line per
episode) and ``summary.json`` (the learned balance gains under ``"balance"``).  Everything is plain arrays / JSON (no pickle).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Callable

import numpy as np

from lfdkit.subspace.action_selection import SearchSpace
from lfdkit.subspace.clock import PhaseClock
from lfdkit.subspace.cylindrical import CylindricalEmbedding
from lfdkit.subspace.eigenposes import Eigenposes
from lfdkit.subspace.learning import EpisodeRecord, GaitModel, LearningConfig, LearningResult, NominalController, build_gait, learn_gait, run_episode

__all__ = [
    "GaitPreset",
    "PRESETS",
    "DEFAULT_PRESET",
    "WalkResult",
    "prepare_gait",
    "make_spec",
    "spec_to_json",
    "spec_from_json",
    "preset_space",
    "learn_walk",
    "load_walk",
    "play_walk",
    "walk_playback",
    "walk_hooks",
    "balance_gains",
    "WalkPlayback",
    "ReplayController",
]

FORMAT_VERSION = 1


@dataclass(frozen=True)
class GaitPreset:
    """A named pipeline setting: retargeting, subspace and the robot's servo settings.

    Attributes
    ----------
    retarget : dict
        Keyword arguments of :func:`lfdkit.subspace.retargeting.retarget_deepmimic`.
    phase_clock : bool
        Give the gait the clip's phase clock (:func:`lfdkit.subspace.clock.fit_phase_clock`).
    n_components : int
        Eigenposes (> 3: the hyperdimensional embedding).
    n_harmonics : int
        Harmonics of the embedding function ``g``.
    phase_plane : {"leading", "fundamental"}
        See :class:`lfdkit.subspace.cylindrical.CylindricalEmbedding`.
    spec : dict
        :class:`lfdkit.robots.humanoid.HumanoidSpec` overrides (servo dynamics, friction).
    phase_step_range : (float, float)
        Phase steps the optimiser may take, as multiples of the nominal step
        (:func:`lfdkit.subspace.learning.default_space`).
    ramp_s : float
        Seconds over which an episode's amplitude ramps up from the mean posture.
    optimiser : {"predictive", "refine"}
        ``"predictive"``: :func:`lfdkit.subspace.learning.learn_gait` (NARX
        model-predictive action selection, cadence learned from falls, motion
        scaling from 0.3); ``"refine"``: :func:`lfdkit.subspace.refinement.refine_pattern`
        (a learned periodic correction of the pattern at full scale).
    correction_fraction : float
        A ``"refine"`` preset's learned walk plays the accepted pattern
        correction scaled by this fraction (:meth:`WalkResult.controller`).
    episodes : int
        Learning-episode budget when none is given (the best measured: the
        literal loop confirms 0.8-0.85 after 40, and 60 gave no more; the
        refinement settles within 10).
    feedback : tuple of str
        Gyro feedback every episode of the walk carries (:func:`walk_hooks`):
        ``"heading"`` (:class:`lfdkit.subspace.heading.HeadingFeedback` at the
        clip's turn rate), ``"roll"`` (:class:`lfdkit.subspace.balance.RollFeedback`,
        a hand-set gain) and ``"balance"`` (:class:`lfdkit.subspace.balance.BalanceFeedback`
        with gains learned by :func:`lfdkit.subspace.balance.learn_balance`).
    balance_evaluations : (int, int)
        A ``"balance"`` preset's budget of :func:`~lfdkit.subspace.balance.learn_balance`
        candidates: on the unoptimised pattern from zero gains (before the
        optimiser), then on the learned pattern from those gains.
    """

    retarget: dict
    phase_clock: bool = False
    n_components: int = 3
    n_harmonics: int = 4
    phase_plane: str = "leading"
    spec: dict = field(default_factory=dict)
    phase_step_range: tuple = (0.5, 2.0)
    ramp_s: float = 2.0
    optimiser: str = "predictive"
    feedback: tuple = ()
    episodes: int = 30
    correction_fraction: float = 1.0
    balance_evaluations: tuple = (13, 7)


PRESETS: dict[str, GaitPreset] = {
    # the published pipeline: direct retargeting (the clip's joint angles; the hip rolls
    # widened to the robot's hip width), 3 eigenposes, phi in the leading PCA plane, uniform phase
    # (a 10 s ramp-up: at larger scales the robot needs a slow start to settle into the gait; with 6 s
    # a fresh episode at the loop's learned scale walked on 1 of 3 seeds, with 10 s and one confirmation
    # per scale the learned 0.8 / 0.825 / 0.825 walked 5 of 5 fresh tries on each tuning seed)
    "literal": GaitPreset({"lateral": "clip"}, phase_step_range=(0.85, 1.2), ramp_s=10.0, episodes=40),
    # the human's lateral sway on the robot's stance width, uniform phase, 3 eigenposes
    "sway": GaitPreset({"lateral": "sway"}),
    # inverted-pendulum CoM, clean footholds (no skating, one swing per foot), constant
    # knee bend (exact double support), the pelvis yaw wobble folded into the hips, phase clock
    "lipm-steps": GaitPreset({"lateral": "lipm", "knee_bend": 0.5, "footsteps": True, "fold_pelvis_yaw": True}, True),
    # the default: a dynamically balanced pattern (LIPM CoM, clean footholds that keep the
    # clip's heading change per cycle, 0.8 rad knee bend, hip yaw held at its mean apart from
    # the turn, 6 harmonics so the servos can follow), 6 eigenposes with the phase in the
    # fundamental-harmonic plane, and servos that can follow it (low joint damping plus a
    # velocity gain, more friction against yaw spin)
    "balanced": GaitPreset(
        {"lateral": "lipm", "footsteps": True, "fold_pelvis_yaw": True, "knee_bend": 0.8, "hip_yaw": "constant", "smooth_harmonics": 6},
        False,
        6,
        8,
        "fundamental",
        {"leg_damping": 0.3, "leg_kv": 1.0, "friction": 1.5},
        (0.9, 1.1),
        optimiser="refine",
        # heading held by the gyro; the balance gains learned from pushed episodes (lfdkit.subspace.balance):
        # seeds 0-2 survive 65 / 70 / 65 % of 20 pushes (unoptimised 55 / 45 / 35 %), gyro 0.265 / 0.308 / 0.264 rad/s
        feedback=("heading", "balance"),
        episodes=10,
        # the accepted correction overshoots a little: played at 0.6 it gave gyro 0.270 / 0.266 / 0.266 rad/s
        # (1.0: 0.270 / 0.279 / 0.278) and survived 12 / 10 / 14 of 20 pushes (1.0: 10 / 8 / 12), tuning seeds 10-12
        correction_fraction=0.6,
    ),
}
"""Named pipeline settings for :func:`prepare_gait` / :func:`learn_walk`."""

DEFAULT_PRESET = "balanced"

def _preset(retarget: str) -> GaitPreset:
    if retarget not in PRESETS:
        raise ValueError(f"retarget must be one of {sorted(PRESETS)}, got {retarget!r}")
    return PRESETS[retarget]


def make_spec(retarget: str = DEFAULT_PRESET, **overrides: Any) -> Any:
    """The :class:`~lfdkit.robots.humanoid.HumanoidSpec` of a preset (plus ``overrides``)."""
    from lfdkit.robots.humanoid import HumanoidSpec

    return HumanoidSpec(**{**_preset(retarget).spec, **overrides})


def preset_space(gait: GaitModel, retarget: str = DEFAULT_PRESET, control_dt: float = 0.02, **kwargs: Any) -> SearchSpace:
    """The default search space of a preset (:func:`lfdkit.subspace.learning.default_space` with its phase-step range)."""
    from lfdkit.subspace.learning import default_space

    return default_space(gait, control_dt, phase_step_range=_preset(retarget).phase_step_range, **kwargs)


def spec_to_json(spec: Any) -> dict:
    """A :class:`~lfdkit.robots.humanoid.HumanoidSpec` as a JSON-ready dict (tuples become lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(spec).items()}


def spec_from_json(d: dict | None) -> Any:
    """The :class:`~lfdkit.robots.humanoid.HumanoidSpec` of a dict written by :func:`spec_to_json`.

    ``None`` or an empty dict gives the default spec; unknown keys are ignored.
    """
    from lfdkit.robots.humanoid import HumanoidSpec

    if not d:
        return HumanoidSpec()
    known = {f.name for f in fields(HumanoidSpec)}
    return HumanoidSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in known})


def walk_hooks(clip: Any, retarget: str = DEFAULT_PRESET, ramp_s: float | None = None, balance: Any = None) -> tuple:
    """Fresh instances of a preset's feedback hooks (:attr:`GaitPreset.feedback`) for a clip.

    ``clip`` is a :class:`lfdkit.datasets.mocap.MocapClip` or a clip name; the
    heading feedback holds the human's turn rate
    (:func:`lfdkit.subspace.heading.turn_rate_of_clip`) from half-way through
    the amplitude ramp-up of ``ramp_s`` seconds (default: the preset's).
    ``balance`` (:class:`lfdkit.subspace.balance.BalanceGains`, default zero
    gains) are the learned gains of a ``"balance"`` feedback.
    """
    preset = _preset(retarget)
    ramp = preset.ramp_s if ramp_s is None else float(ramp_s)
    hooks: list = []
    if "heading" in preset.feedback:
        from lfdkit.datasets.mocap import load_deepmimic_clip
        from lfdkit.subspace.heading import HeadingFeedback, turn_rate_of_clip

        mocap = load_deepmimic_clip(clip) if isinstance(clip, (str, Path)) else clip
        hooks.append(HeadingFeedback(target_rate=turn_rate_of_clip(mocap), start_s=ramp / 2))
    if "roll" in preset.feedback:
        from lfdkit.subspace.balance import RollFeedback

        hooks.append(RollFeedback(start_s=ramp))
    if "balance" in preset.feedback:
        from lfdkit.subspace.balance import BalanceFeedback

        hooks.append(BalanceFeedback(balance, start_s=ramp))
    return tuple(hooks)


@dataclass
class WalkResult:
    """What :func:`learn_walk` produced.

    ``refinement`` holds the :class:`lfdkit.subspace.refinement.RefinementResult`
    of a ``"refine"`` preset (None otherwise), ``balance`` the
    :class:`lfdkit.subspace.balance.BalanceResult` of a ``"balance"`` feedback
    (its gains, the search and its pushed training episodes, counted apart
    from ``learning.episodes``).  :meth:`controller` and :meth:`hooks` give
    what plays the learned walk.
    """

    clip: str
    gait: GaitModel
    learning: LearningResult
    retarget: Any
    wall_s: float
    out: Path | None = None
    spec: Any = None
    preset: str = DEFAULT_PRESET
    refinement: Any = None
    balance: Any = None

    def hooks(self) -> tuple:
        """Fresh feedback hooks of the preset with the learned gains (:func:`walk_hooks`), to pass to :func:`run_episode` with :meth:`controller`."""
        gains = None if self.balance is None else self.balance.gains
        return walk_hooks(self.clip, self.preset, self.learning.config.ramp_s if self.learning.config else None, gains)

    def controller(self, scale: float = 1.0, control_dt: float = 0.02, rng: Any = None) -> Any:
        """The learned walk's controller at ``scale``.

        A ``"refine"`` preset plays the learned correction times its
        ``correction_fraction`` (scaled with the pattern away from the scale it
        was learned at); a ``"predictive"`` one is the predictor confirmed at
        the learned scale choosing actions at the learned cadence
        (:meth:`lfdkit.subspace.learning.LearningResult.controller`).
        """
        if self.refinement is not None:
            from lfdkit.subspace.refinement import PatternController

            r = self.refinement
            corr = r.correction.scaled(_preset(self.preset).correction_fraction * scale / r.scale)
            return PatternController(self.gait.embedding, scale, self.gait.phase_rate * control_dt, corr)
        return self.learning.controller(self.gait, scale, control_dt, rng)

    def summary(self) -> dict:
        best = self.learning.best
        ev = self.gait.eigenposes.explained_variance_ratio_
        return {
            "clip": self.clip,
            "preset": self.preset,
            "max_stable_scale": float(self.learning.max_stable_scale),
            "episodes": len(self.learning.episodes),
            "best_episode": self.learning.best_episode,
            "distance_m": None if best is None else best.distance,
            "forward_m": None if best is None else best.forward_distance,
            "heading_change_deg": None if best is None else best.heading_change_deg,
            "best_gyro_rms": None if best is None else best.gyro_rms,
            "variance_explained": None if ev is None else [float(v) for v in ev],
            "period_s": self.gait.period_s,
            "unmapped_joints": list(self.retarget.unmapped),
            "wall_s": self.wall_s,
        }


def prepare_gait(
    clip: str = "walk",
    period_s: float | None = None,
    n_components: int | None = None,
    n_harmonics: int | None = None,
    reducer: str | Any = "pca",
    spec: Any = None,
    retarget: str = DEFAULT_PRESET,
    phase_clock: bool | None = None,
    phase_plane: str | None = None,
) -> tuple[GaitModel, Any]:
    """Load, retarget and embed a clip: returns ``(GaitModel, RetargetedMotion)``.

    ``period_s`` defaults to the clip's own cycle duration.  ``retarget`` names a
    preset (:data:`PRESETS`: retargeting options of
    :func:`lfdkit.subspace.retargeting.retarget_deepmimic`, subspace size, phase
    plane); ``n_components``, ``n_harmonics``, ``phase_clock`` and
    ``phase_plane`` default to the preset's.
    """
    preset = _preset(retarget)
    kwargs = preset.retarget
    clock = preset.phase_clock if phase_clock is None else bool(phase_clock)
    n_components = preset.n_components if n_components is None else int(n_components)
    n_harmonics = preset.n_harmonics if n_harmonics is None else int(n_harmonics)
    phase_plane = preset.phase_plane if phase_plane is None else phase_plane
    import warnings

    from lfdkit.datasets.mocap import load_deepmimic_clip
    from lfdkit.subspace.retargeting import retarget_deepmimic

    mocap = load_deepmimic_clip(clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unmapped joints are reported in the result
        motion = retarget_deepmimic(mocap, spec, **kwargs)
    period = float(period_s) if period_s is not None else motion.dt * len(motion.angles)
    return build_gait(motion.angles, period, n_components, n_harmonics, reducer, phase_clock=clock, phase_plane=phase_plane), motion


def learn_walk(
    clip: str = "walk",
    out: str | Path | None = None,
    config: LearningConfig | None = None,
    rng: Any = 0,
    period_s: float | None = None,
    n_components: int | None = None,
    progress: bool = True,
    spec: Any = None,
    control_dt: float = 0.02,
    log: Callable[[dict], None] | None = None,
    retarget: str = DEFAULT_PRESET,
    eps_r: float = 0.0,
    eps_h: float = 0.0,
) -> WalkResult:
    """Learn a walk by imitation: retarget ``clip``, build the subspace and run :func:`learn_gait`.

    ``spec`` defaults to the preset's robot (:func:`make_spec`); ``rng`` (an int
    seed or a Generator) drives the action sampling of :func:`learn_gait`.
    Without ``config.space`` the search space is the preset's
    (:func:`preset_space`) with half-widths ``eps_r`` / ``eps_h`` in ``r`` / ``h``
    (0: motion-phase optimisation).

    A preset with ``"balance"`` feedback learns its gains
    (:func:`lfdkit.subspace.balance.learn_balance`, training pushes of seed
    :func:`lfdkit.subspace.balance.training_push_seed`) twice: from zero on the unoptimised pattern
    before the optimiser, whose episodes then carry them, and again on the
    learned pattern from the first result (half the compass steps); the
    budgets are :attr:`GaitPreset.balance_evaluations`.  Learning episodes
    shorter than 10 s cannot carry a push and leave the gains at 0.
    """
    import time

    from lfdkit.robots.humanoid import HumanoidSim

    t0 = time.perf_counter()
    spec = make_spec(retarget) if spec is None else spec
    gait, motion = prepare_gait(clip, period_s, n_components, spec=spec, retarget=retarget)
    sim = HumanoidSim(spec, control_dt=control_dt)
    from dataclasses import replace

    config = config or LearningConfig(max_episodes=_preset(retarget).episodes)
    if config.space is None:
        config = replace(config, space=preset_space(gait, retarget, sim.control_dt, eps_r=eps_r, eps_h=eps_h))
    if config.ramp_s is None:
        config = replace(config, ramp_s=_preset(retarget).ramp_s)
    preset = _preset(retarget)
    hooks = walk_hooks(clip, retarget, config.ramp_s)
    refinement = balance = None
    from lfdkit.subspace.balance import MIN_EPISODE_S, training_push_seed

    if "balance" in preset.feedback and config.episode_s >= MIN_EPISODE_S:  # first on the unoptimised pattern, from zero gains
        seed = training_push_seed(rng)
        balance = _learn_balance(sim, gait, None, seed, preset.balance_evaluations[0], None, clip, retarget, config.ramp_s, log)
        # the optimiser's dithered episodes carry the ankle term only: with the learned foot placement (k_s = -0.1)
        # as well, 2 of 10 refinement episodes fell (tuning seed 11; 2 with the ankle term alone too)
        hooks = walk_hooks(clip, retarget, config.ramp_s, replace(balance.gains, step_gain=0.0))
    if preset.optimiser == "refine":
        learning, refinement = _refine_walk(sim, gait, config, rng, progress, log, hooks)
    else:
        learning = learn_gait(sim, gait, config, rng=rng, progress=progress, log=log, hooks=hooks)
    result = WalkResult(clip, gait, learning, motion, time.perf_counter() - t0, spec=spec, preset=retarget, refinement=refinement, balance=balance)
    if balance is not None and preset.balance_evaluations[1] > 0:  # then retuned on the learned pattern
        first = balance
        make = lambda: result.controller(1.0, sim.control_dt, np.random.default_rng(0))  # noqa: E731
        balance = _learn_balance(sim, gait, make, seed, preset.balance_evaluations[1], first.gains, clip, retarget, config.ramp_s, log)
        balance.history[:0] = first.history
        balance.pushed_episodes += first.pushed_episodes
        balance.pushed_falls += first.pushed_falls
        result.balance = balance
    result.wall_s = time.perf_counter() - t0
    if out is not None:
        result.out = save_walk(result, out)
    return result


def _learn_balance(sim: Any, gait: GaitModel, make: Callable[[], Any] | None, seed: int, evaluations: int, start: Any, clip: Any, retarget: str,
                   ramp_s: float, log: Callable[[dict], None] | None) -> Any:
    """:func:`~lfdkit.subspace.balance.learn_balance` with the preset's other hooks; ``make=None`` plays the unoptimised pattern."""
    from dataclasses import replace

    from lfdkit.subspace.balance import BalanceConfig, BalanceFeedback, learn_balance

    if make is None:
        make = lambda: NominalController.for_gait(gait, 1.0, sim.control_dt)  # noqa: E731
    cfg = BalanceConfig(max_evaluations=int(evaluations))
    if start is None:  # the gains the optimiser's dithered episodes carry: 0.2 let 3 of 10 fall (seed 0; 0 at 0.15)
        cfg = replace(cfg, bounds=(0.15, cfg.bounds[1]))
    else:
        cfg = replace(cfg, steps=tuple(0.5 * s for s in cfg.steps))
    others = tuple(h for h in walk_hooks(clip, retarget, ramp_s) if not isinstance(h, BalanceFeedback))
    count = [0]

    def tick(entry: dict) -> None:
        log({**entry, "mode": "balance", "episode": count[0], "scale": 1.0, "fall_time": None})  # type: ignore[misc]
        count[0] += 1

    tick = None if log is None else tick
    return learn_balance(sim, gait, make, seed, cfg, start, others, ramp_s, tick)


def _refine_walk(sim: Any, gait: GaitModel, config: LearningConfig, rng: Any, progress: bool, log: Callable[[dict], None] | None, hooks: tuple) -> tuple:
    """Learn a ``"refine"`` preset's walk: :func:`~lfdkit.subspace.refinement.refine_pattern` at full scale.

    Returns ``(LearningResult, RefinementResult)``: the learning result holds the
    refinement's ``max_episodes`` episodes, their log and a NARX predictor fitted
    on them (decimated to the decision windows, as :func:`learn_gait` does).
    """
    from dataclasses import replace

    from lfdkit.core.validation import check_rng
    from lfdkit.subspace.controllers import decimate_episode
    from lfdkit.subspace.narx import NARXPredictor
    from lfdkit.subspace.refinement import RefinementConfig, refine_pattern

    rng = check_rng(rng)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=config.max_episodes, desc="refinement episodes", unit="ep")

    def tick(entry: dict) -> None:
        if log is not None:
            log({**entry, "mode": "refine"})
        if bar is not None:
            bar.update(1)
            bar.set_postfix(fell=entry.get("fell"), gyro=round(float(entry.get("gyro_rms", float("nan"))), 3))

    rcfg = replace(RefinementConfig(), n_episodes=int(config.max_episodes), episode_s=config.episode_s, ramp_s=config.ramp_s)
    refinement = refine_pattern(sim, gait, rcfg, rng=rng, log=tick, hooks=hooks)
    if bar is not None:
        bar.close()
    learning = LearningResult(config=config)
    for i, (ep, entry) in enumerate(zip(refinement.episodes, refinement.log)):
        learning.episodes.append(ep)
        note = "pattern correction accepted" if entry.get("accepted") else "pattern correction (dithered)"
        learning.log.append({"episode": i, **ep.summary(), "mode": "refine", "note": note})
        if not ep.fell and ep.scale >= learning.max_stable_scale:
            learning.max_stable_scale, learning.best_episode = ep.scale, i
    m = int(config.decision_steps)
    train = [decimate_episode(e.gyro, e.actions, m) for e in learning.episodes[-config.history :]]
    train = [t for t in train if len(t[0]) > 3]
    if train:
        learning.predictor = NARXPredictor(n_kernels=config.n_kernels, rng=rng).fit(train)
    return learning, refinement


def save_walk(result: WalkResult, out: str | Path) -> Path:
    """Write a :class:`WalkResult` to folder ``out`` (see the module docstring)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    g = result.gait
    eig_p, eig_a = g.eigenposes.to_dict()
    emb_p, emb_a = g.embedding.to_dict()
    best = result.learning.best
    opt = result.learning.embedding or g.embedding
    np.savez(
        out / "gait.npz",
        mean=eig_a["mean"],
        components=eig_a["components"],
        explained_variance_ratio=eig_a["explained_variance_ratio"],
        coef=emb_a["coef"],
        coef_optimised=opt.coef_,
        best_actions=np.zeros((0, g.embedding.n_dims_)) if best is None else best.actions,
        retargeted_angles=result.retarget.angles,
        clock_coef=np.zeros(0) if g.clock is None else g.clock.coef,
        basis=emb_a.get("basis", np.zeros((0, 0))),
    )
    eps = result.learning.episodes
    arrays = {}
    for i, e in enumerate(eps):
        for key in ("actions", "gyro", "height", "tilt", "xy"):
            arrays[f"ep{i:03d}_{key}"] = getattr(e, key)
    np.savez(out / "episodes.npz", **arrays)
    with open(out / "log.jsonl", "w") as fh:
        for entry in result.learning.log:
            fh.write(json.dumps(entry) + "\n")
    meta = {
        "format_version": FORMAT_VERSION,
        **result.summary(),
        "eigenposes": eig_p,
        "embedding": emb_p,
        "control_dt": eps[0].control_dt if eps else 0.02,
        "spec": None if result.spec is None else spec_to_json(result.spec),
        "best_scale": None if best is None else best.scale,
        "ramp_s": result.learning.config.ramp_s if result.learning.config else None,
        "episode_meta": [{"scale": e.scale, "mode": e.mode, "fell": e.fell} for e in eps],
        "balance": None if result.balance is None else result.balance.to_dict(),
    }
    (out / "summary.json").write_text(json.dumps(meta, indent=2, default=float))
    return out


def load_walk(folder: str | Path) -> tuple[GaitModel, CylindricalEmbedding, dict, dict]:
    """Read a folder written by :func:`learn_walk`: ``(gait, optimised_embedding, summary, arrays)``."""
    folder = Path(folder)
    if not (folder / "summary.json").is_file() or not (folder / "gait.npz").is_file():
        raise FileNotFoundError(f"{folder} is not a walk folder (expected summary.json and gait.npz written by 'lfdkit walk learn')")
    meta = json.loads((folder / "summary.json").read_text())
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{folder}/summary.json has format_version {meta.get('format_version')!r}, expected {FORMAT_VERSION}")
    with np.load(folder / "gait.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    eig = Eigenposes.from_dict(meta["eigenposes"], arrays)
    emb = CylindricalEmbedding.from_dict(meta["embedding"], {"coef": arrays["coef"], "basis": arrays.get("basis")})
    opt = emb.with_coefficients(arrays["coef_optimised"])
    coef = arrays.get("clock_coef", np.zeros(0))
    clock = PhaseClock(coef) if coef.size else None
    return GaitModel(eig, emb, float(meta["period_s"]), clock), opt, meta, arrays


def balance_gains(meta: dict) -> Any:
    """The learned :class:`~lfdkit.subspace.balance.BalanceGains` in a walk's ``summary.json`` dict (None when it holds none)."""
    b = meta.get("balance")
    if not b:
        return None
    from lfdkit.subspace.balance import BalanceGains

    if not isinstance(b, dict) or "gains" not in b:
        raise ValueError(f"summary.json 'balance' must be a dict with 'gains', got {type(b).__name__}")
    return BalanceGains.from_dict(b["gains"])


class ReplayController:
    """Replays recorded actions (the simulator is deterministic, so a replay reproduces the episode)."""

    mode = "replay"

    def __init__(self, actions: np.ndarray):
        self.actions = np.asarray(actions, dtype=np.float64)

    def act(self, t: int, s_t, s_prev, a_prev, ramp: float) -> np.ndarray:
        if t < len(self.actions):
            return self.actions[t]
        step = self.actions[-1, 0] - self.actions[-2, 0]
        return np.concatenate([[a_prev[0] + step], self.actions[-1, 1:]])


@dataclass
class WalkPlayback:
    """What :func:`walk_playback` sets up: the robot, the gait, its controller, the scale and the ramp-up time."""

    sim: Any
    gait: GaitModel
    controller: Any
    scale: float
    ramp_s: float
    hooks: tuple = ()


def walk_playback(folder: str | Path, scale: float | None = None) -> WalkPlayback:
    """The simulator, gait and controller that play a learned walk (see :func:`play_walk`).

    Without ``scale`` the best (largest stable scale) episode's actions are
    replayed (:class:`ReplayController`, no ramp) with the preset's feedback
    hooks (:func:`walk_hooks`) acting on the live gyro; with ``scale`` the
    unoptimised human pattern is played at that scale (:class:`NominalController`,
    2 s ramp-up).
    """
    from lfdkit.robots.humanoid import HumanoidSim

    gait, _, meta, arrays = load_walk(folder)
    sim = HumanoidSim(spec_from_json(meta.get("spec")), control_dt=float(meta.get("control_dt", 0.02)))
    if scale is None:
        if arrays["best_actions"].shape[0] < 2:
            raise ValueError(f"{folder} holds no stable episode to replay; pass scale= to play the unoptimised pattern")
        preset = meta.get("preset", DEFAULT_PRESET)
        hooks = walk_hooks(meta["clip"], preset, meta.get("ramp_s"), balance_gains(meta)) if preset in PRESETS else ()
        return WalkPlayback(sim, gait, ReplayController(arrays["best_actions"]), float(meta["best_scale"]), 0.0, hooks)
    s = float(scale)
    ctrl = NominalController.for_gait(gait, s, sim.control_dt)
    return WalkPlayback(sim, gait, ctrl, s, 2.0)


def play_walk(folder: str | Path, scale: float | None = None, duration_s: float = 20.0, record_postures: bool = True) -> EpisodeRecord:
    """Play a learned walk in the simulator for ``duration_s`` seconds.

    Without ``scale`` the best (largest stable scale) episode's actions are
    replayed; with ``scale`` the unoptimised human pattern is played at that
    scale instead (for comparison).
    """
    p = walk_playback(folder, scale)
    return run_episode(p.sim, p.gait, p.controller, p.scale, duration_s, ramp_s=p.ramp_s, record_postures=record_postures, hooks=p.hooks)
