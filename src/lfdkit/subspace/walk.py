"""High-level API: learn a humanoid walk from a human clip, save it, play it back.

    >>> from lfdkit.subspace.walk import learn_walk, play_walk
    >>> result = learn_walk("walk", out="walk-run")        # doctest: +SKIP
    >>> episode = play_walk("walk-run")                     # doctest: +SKIP

Files written to ``out``: ``gait.npz`` (eigenposes, human and optimised
embedding coefficients, the best episode's actions), ``episodes.npz`` (every
episode's actions, gyro, torso height/tilt/xy), ``log.jsonl`` (one line per
episode) and ``summary.json``.  Everything is plain arrays / JSON (no pickle).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .clock import PhaseClock
from .cylindrical import CylindricalEmbedding
from .eigenposes import Eigenposes
from .learning import EpisodeRecord, GaitModel, LearningConfig, LearningResult, NominalController, build_gait, learn_gait, run_episode

__all__ = ["RETARGET_PRESETS", "WalkResult", "prepare_gait", "learn_walk", "load_walk", "play_walk", "ReplayController"]

FORMAT_VERSION = 1

RETARGET_PRESETS: dict[str, tuple[dict, bool]] = {
    # the default: the human's lateral sway on the robot's stance width, uniform phase
    "sway": ({"lateral": "sway"}, False),
    # inverted-pendulum CoM, clean footholds (no skating, one swing per foot), constant
    # knee bend (exact double support), the pelvis yaw wobble folded into the hips, phase clock
    "lipm-steps": ({"lateral": "lipm", "knee_bend": 0.5, "footsteps": True, "fold_pelvis_yaw": True}, True),
}
"""Named retargeting options for :func:`prepare_gait`: name -> (retarget_deepmimic kwargs, phase clock)."""


@dataclass
class WalkResult:
    """What :func:`learn_walk` produced."""

    clip: str
    gait: GaitModel
    learning: LearningResult
    retarget: Any
    wall_s: float
    out: Path | None = None

    def summary(self) -> dict:
        best = self.learning.best
        ev = self.gait.eigenposes.explained_variance_ratio_
        return {
            "clip": self.clip,
            "max_stable_scale": float(self.learning.max_stable_scale),
            "episodes": len(self.learning.episodes),
            "best_episode": self.learning.best_episode,
            "distance_m": None if best is None else best.distance,
            "forward_m": None if best is None else best.forward_distance,
            "best_gyro_rms": None if best is None else best.gyro_rms,
            "variance_explained": None if ev is None else [float(v) for v in ev],
            "period_s": self.gait.period_s,
            "unmapped_joints": list(self.retarget.unmapped),
            "wall_s": self.wall_s,
        }


def prepare_gait(
    clip: str = "walk",
    period_s: float | None = None,
    n_components: int = 3,
    n_harmonics: int = 4,
    reducer: str | Any = "pca",
    spec=None,
    retarget: str = "sway",
    phase_clock: bool | None = None,
):
    """Load, retarget and embed a clip: returns ``(GaitModel, RetargetedMotion)``.

    ``period_s`` defaults to the clip's own cycle duration.  ``retarget`` names a
    preset of :func:`lfdkit.robots.humanoid.retarget_deepmimic` options
    (:data:`RETARGET_PRESETS`); ``phase_clock`` (default: the preset's) gives the
    gait the clip's phase clock (:func:`lfdkit.subspace.clock.fit_phase_clock`).
    """
    if retarget not in RETARGET_PRESETS:
        raise ValueError(f"retarget must be one of {sorted(RETARGET_PRESETS)}, got {retarget!r}")
    kwargs, clock_default = RETARGET_PRESETS[retarget]
    clock = clock_default if phase_clock is None else bool(phase_clock)
    import warnings

    from lfdkit.datasets.mocap import load_deepmimic_clip
    from lfdkit.robots.humanoid import retarget_deepmimic

    mocap = load_deepmimic_clip(clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unmapped joints are reported in the result
        motion = retarget_deepmimic(mocap, spec, **kwargs)
    period = float(period_s) if period_s is not None else motion.dt * len(motion.angles)
    return build_gait(motion.angles, period, n_components, n_harmonics, reducer, phase_clock=clock), motion


def learn_walk(
    clip: str = "walk",
    out: str | Path | None = None,
    config: LearningConfig | None = None,
    seed: int = 0,
    period_s: float | None = None,
    n_components: int = 3,
    progress: bool = True,
    spec=None,
    control_dt: float = 0.02,
    log=None,
    retarget: str = "sway",
) -> WalkResult:
    """Learn a walk by imitation: retarget ``clip``, build the subspace and run :func:`learn_gait`."""
    import time

    from lfdkit.robots.humanoid import HumanoidSim

    t0 = time.perf_counter()
    gait, motion = prepare_gait(clip, period_s, n_components, spec=spec, retarget=retarget)
    sim = HumanoidSim(spec) if spec is not None else HumanoidSim(control_dt=control_dt)
    learning = learn_gait(sim, gait, config, rng=seed, progress=progress, log=log)
    result = WalkResult(clip, gait, learning, motion, time.perf_counter() - t0)
    if out is not None:
        result.out = save_walk(result, out)
    return result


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
        "best_scale": None if best is None else best.scale,
        "episode_meta": [{"scale": e.scale, "mode": e.mode, "fell": e.fell} for e in eps],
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
    emb = CylindricalEmbedding.from_dict(meta["embedding"], {"coef": arrays["coef"]})
    opt = emb.with_coefficients(arrays["coef_optimised"])
    coef = arrays.get("clock_coef", np.zeros(0))
    clock = PhaseClock(coef) if coef.size else None
    return GaitModel(eig, emb, float(meta["period_s"]), clock), opt, meta, arrays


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


def play_walk(folder: str | Path, scale: float | None = None, duration_s: float = 20.0, record_postures: bool = True) -> EpisodeRecord:
    """Play a learned walk in the simulator.

    Without ``scale`` the best (largest stable scale) episode's actions are
    replayed; with ``scale`` the unoptimised human pattern is played at that
    scale instead (for comparison).
    """
    from lfdkit.robots.humanoid import HumanoidSim

    gait, _, meta, arrays = load_walk(folder)
    sim = HumanoidSim(control_dt=float(meta.get("control_dt", 0.02)))
    if scale is None:
        if arrays["best_actions"].shape[0] < 2:
            raise ValueError(f"{folder} holds no stable episode to replay; pass scale= to play the unoptimised pattern")
        ctrl = ReplayController(arrays["best_actions"])
        s = float(meta["best_scale"])
    else:
        s = float(scale)
        ctrl = NominalController(lambda phi: s * gait.embedding.g(phi), gait.phase_rate * sim.control_dt, clock=gait.clock)
    return run_episode(sim, gait, ctrl, s, duration_s, ramp_s=2.0 if scale is not None else 0.0, record_postures=record_postures)
