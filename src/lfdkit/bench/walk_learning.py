"""``lfdkit bench walk-learning``: what the learning loop of Chalodhorn et al. (2007, 2010) buys a humanoid walk.

Every seed runs the whole experiment independently (the seed drives the
action sampling and the predictor's k-means; the simulator is deterministic):

* **Literal pipeline** (3 eigenposes on the leading PCA plane, the cylindrical
  embedding ``[r, h] = g(phi)``, direct retargeting; the NARX predictive loop
  with motion scaling from 0.3): ``unoptimised_max_stable_scale`` is the
  largest scale at which the *unoptimised* pattern survives a whole episode,
  found by fresh nominal episodes at 0.3, 0.4, ..., 1.0 that stop at the first
  fall above a survival; ``learned_max_stable_scale`` is the learning loop's
  (the largest scale of an episode that did not fall);
  ``literal_verified_survivals`` counts the fresh episodes of the learned
  controller (``--verify`` of them, each with a new random stream for its
  candidates) that walk the whole episode at that scale too, and
  ``literal_verified`` says whether at least 4 in 5 did; where fewer did,
  ``literal_reproduced_scale`` is the largest scale 0.025, 0.05, ... (at most
  0.1) lower that 4 in 5 fresh episodes walk (``literal_reproduction`` lists
  every try).
* **Balanced pipeline** at scale 1.0 (the optimiser of its preset,
  :data:`lfdkit.subspace.walk.PRESETS`): ``gyro_rms_unoptimised`` is a fresh
  nominal episode without any feedback, ``gyro_rms_unoptimised_feedback`` one
  with the pipeline's feedback hooks (what the hooks alone buy),
  ``gyro_rms_learned`` a fresh episode of the learned walk's
  controller (:meth:`lfdkit.subspace.walk.WalkResult.controller`); both
  measure ``sqrt(mean |omega|^2)`` of the torso gyro.  ``episodes`` and
  ``falls_learned`` count the learning episodes of the balanced run and the
  falls among them.  That fresh learned episode (``--walk-s`` long, 20 s by
  default) also gives ``walk_forward_m`` (displacement along the starting
  heading) and ``walk_heading_change_deg`` (unwrapped torso yaw, start to end).
* **NARX quality**: ``narx_error_ratio`` is the one-step gyro prediction RMS
  of the balanced run's final NARX predictor on that held-out episode (it
  trained on the episodes before it), on the predictor's own time grid (the
  gyro averaged over its decision windows), divided by the RMS of the
  persistence predictor ``s_{t+1} = s_t`` on the same data; 1 = no better
  than persistence.  ``narx_error_ratio_literal`` is the same for the literal
  pipeline's predictor (the one that chose its actions) on the verification
  episodes.
* **Turning**: the balanced pipeline learns the ``turn_left0`` clip and its
  learned controller walks ``--walk-s`` s at scale 1.0;
  ``turn_heading_change_deg`` is its heading change, beside the human's
  (``turn_human_heading_change_deg``: the clip's turn rate,
  :func:`lfdkit.subspace.heading.turn_rate_of_clip`, times ``--walk-s``).
* **Pushes**: ``--pushes`` random lateral pushes on the balanced walk at scale
  1.0 (:func:`lfdkit.subspace.pushes.push_trials` with its default impulse
  range and timing), the same pushes for the unoptimised pattern and for the
  learned controller (and for the unoptimised pattern with the feedback
  hooks, ``push_survival_unoptimised_feedback``); ``push_survival_*`` are the
  fractions survived.

Feedback: the learned walk's evaluation episodes carry the gyro feedback
hooks its pipeline learned with (:func:`lfdkit.subspace.walk.walk_hooks`:
for ``balanced`` the heading feedback of
:class:`lfdkit.subspace.heading.HeadingFeedback`, holding the clip's turn rate,
and the lateral balance feedback of :class:`lfdkit.subspace.balance.BalanceFeedback`,
ankle-roll damping plus swing-leg foot placement, whose gains the walk
learned from zero on pushed training episodes: training pushes come from seed
``1000 + seed``, never the evaluation pushes; ``balance_gains``,
``balance_pushed_episodes`` and ``balance_pushed_falls`` record them);
``--feedback none`` runs them without.  The floors compare the learned walk
with the unoptimised pattern; the ``*_feedback_alone`` targets compare it
with the unoptimised pattern carrying the same (learned) hooks, the share of
the learned pattern correction.
A ``*`` in the printed table marks an evaluation episode that fell.

Top-level figures are medians over the seeds (the walk's heading change as
the median of its magnitude); ``targets`` checks each floor:
literal learned scale >= 0.8 and >= 0.2 above the unoptimised one (and
reproduced: fresh episodes survive it at least 4 times in 5; the scale
that 4 in 5 fresh episodes walk >= 0.8 and >= 0.2 above the unoptimised one), balanced
learned gyro RMS >= 25 % below the unoptimised with at most 1 fall in 10
learning episodes, ``narx_error_ratio <= 0.5``, heading change <= 15 degrees
with >= 2.5 m forward, push survival of the learned gait >= 0.2 above the
unoptimised, the whole bench under 30 minutes.  ``wall_s`` is the bench's
wall time; ``wall_s_parts`` the time of each part summed over the seeds.
"""

from __future__ import annotations

import argparse
import time
from functools import partial
from typing import Any

import numpy as np

from lfdkit.cli.options import add_jobs_arguments, positive_float, positive_int

HELP = "what learning buys a humanoid walk (Chalodhorn et al. 2007/2010): stable scale, gyro RMS, NARX error, heading, pushes"

WALK_CLIP = "walk"
TURN_CLIP = "turn_left0"
SCAN_SCALES = tuple(round(0.1 * k, 1) for k in range(3, 11))
"""Scales of the unoptimised scan (0.3 .. 1.0)."""
REPRODUCE_STEP, REPRODUCE_STEPS = 0.025, 4
"""Below the learned literal scale, fresh episodes are tried at most 4 steps of 0.025 lower (to 0.1 below)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated integer seeds, one independent run each (default 0,1,2)")
    parser.add_argument("--literal-episodes", type=positive_int, default=40, help="learning-episode budget of the literal pipeline (default 40)")
    parser.add_argument("--balanced-episodes", type=positive_int, default=10,
                        help="learning episodes of the balanced pipeline, walk and turn (default 10: the floor is at most 1 fall in 10)")
    parser.add_argument("--episodes", type=positive_int, default=None, help="one budget for every learning run (overrides the two above)")
    parser.add_argument("--episode-s", type=positive_float, default=20.0, help="duration of a learning / scan episode (default 20 s)")
    parser.add_argument("--walk-s", type=positive_float, default=20.0,
                        help="duration of the evaluation walks at scale 1.0: gyro RMS, heading, distance, pushes (default 20 s)")
    parser.add_argument("--pushes", type=positive_int, default=20, help="pushes per controller (default 20)")
    parser.add_argument("--verify", type=positive_int, default=5,
                        help="fresh episodes of the learned literal controller at its learned scale (default 5)")
    parser.add_argument("--feedback", choices=("preset", "none"), default="preset",
                        help="evaluation episodes (both controllers) carry each pipeline's gyro feedback hooks "
                             "(lfdkit.subspace.walk.walk_hooks: heading, roll), or none (default preset)")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the PNG figures into this folder")
    add_jobs_arguments(parser, help="seeds run at once (default -1: every core)")


def parse_seeds(text: str) -> list[int]:
    """The seeds of ``--seeds`` (comma-separated integers, no repeats)."""
    try:
        seeds = [int(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--seeds must be comma-separated integers such as 0,1,2, got {text!r}") from None
    if not seeds:
        raise ValueError(f"--seeds must list at least one integer, got {text!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must not repeat a seed, got {text!r}")
    return seeds


def literal_preset() -> str:
    """The preset that stands for the literal pipeline (``"literal"``, else ``"sway"``: 3 eigenposes, leading plane)."""
    from lfdkit.subspace.walk import PRESETS

    return "literal" if "literal" in PRESETS else "sway"


# --- the parts of one seed ----------------------------------------------------------------
def _nominal(sim: Any, gait: Any, scale: float, duration_s: float, ramp_s: float, hooks=()) -> Any:
    from lfdkit.subspace.learning import NominalController, run_episode

    ctrl = NominalController.for_gait(gait, scale, sim.control_dt)
    return run_episode(sim, gait, ctrl, scale, duration_s, ramp_s, hooks=hooks)


def unoptimised_scan(sim: Any, gait: Any, duration_s: float, ramp_s: float, scales=SCAN_SCALES, hooks=()) -> tuple[float, list[dict]]:
    """Largest scale at which the unoptimised pattern survives ``duration_s`` (amplitude ramped up over ``ramp_s``).

    Fresh nominal episodes at ``scales`` (ascending) stop at the first fall above
    a survival; returns ``(scale, rows)`` with ``scale = 0`` when none survived.
    """
    best, rows = 0.0, []
    for s in scales:
        ep = _nominal(sim, gait, float(s), duration_s, ramp_s, hooks)
        rows.append({"scale": float(s), "fell": bool(ep.fell), "fall_time": ep.fall_time, "gyro_rms": ep.gyro_rms})
        if not ep.fell:
            best = float(s)
        elif best > 0:
            break
    return best, rows


def learned_controller(res: Any, sim: Any, scale: float, rng: Any) -> Any:
    """The controller that plays the learned walk at ``scale`` (:meth:`lfdkit.subspace.walk.WalkResult.controller`)."""
    return res.controller(scale, sim.control_dt, rng)


def evaluation_hooks(res: Any, feedback: str) -> tuple:
    """The feedback hooks of an evaluation episode: the pipeline's own (:meth:`lfdkit.subspace.walk.WalkResult.hooks`), or none."""
    return res.hooks() if feedback == "preset" else ()


def _learn(clip: str, preset: str, episodes: int, episode_s: float, seed: int, progress: bool) -> Any:
    from lfdkit.subspace.learning import LearningConfig
    from lfdkit.subspace.walk import learn_walk

    return learn_walk(clip, None, LearningConfig(max_episodes=episodes, episode_s=episode_s), rng=seed, progress=progress, retarget=preset)


def _learned_episode(res: Any, scale: float, duration_s: float, seed: int, hooks=(), stream: int = 0) -> Any:
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.learning import run_episode

    sim = HumanoidSim(res.spec)
    ctrl = learned_controller(res, sim, scale, np.random.default_rng([seed, 1] if stream == 0 else [seed, 1, stream]))
    return run_episode(sim, res.gait, ctrl, scale, duration_s, res.learning.config.ramp_s, hooks=hooks)


def human_heading_change_deg(clip: str, duration_s: float) -> float:
    """The human's heading change (degrees, + = left) over ``duration_s`` at the clip's turn rate (:func:`lfdkit.subspace.heading.turn_rate_of_clip`)."""
    from lfdkit.datasets.mocap import load_deepmimic_clip
    from lfdkit.subspace.heading import turn_rate_of_clip

    return float(np.rad2deg(turn_rate_of_clip(load_deepmimic_clip(clip))) * duration_s)


def _push_survival(res: Any, n_pushes: int, seed: int, hooks=()) -> dict:
    """Survival under the same ``n_pushes`` pushes: the unoptimised pattern (no feedback), the learned walk with ``hooks``, and the unoptimised pattern with ``hooks``."""
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.learning import NominalController
    from lfdkit.subspace.pushes import push_trials

    sim = HumanoidSim(res.spec)
    gait = res.gait
    out = {}
    nominal = lambda: NominalController.for_gait(gait, 1.0, sim.control_dt)  # noqa: E731
    runs = [("unoptimised", nominal, ()), ("learned", lambda: learned_controller(res, sim, 1.0, np.random.default_rng([seed, 2])), hooks)]
    if hooks:
        runs.append(("unoptimised_feedback", nominal, hooks))
    for name, make, h in runs:
        out[name] = push_trials(sim, gait, make, 1.0, n_pushes=n_pushes, seed=seed, ramp_s=res.learning.config.ramp_s, hooks=h)
    return out


def run_seed(seed: int, episodes: int | tuple, episode_s: float, walk_s: float, n_pushes: int, feedback: str = "preset", progress: bool = False,
             n_verify: int = 5) -> dict:
    """Every part of the bench for one seed: the record (JSON-ready) and, under ``"plot"``, the arrays of the figures.

    ``episodes`` is one budget or ``(literal, balanced)``.
    """
    lit_eps, bal_eps = (episodes, episodes) if isinstance(episodes, int) else (int(episodes[0]), int(episodes[1]))
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.controllers import decimate_episode
    from lfdkit.subspace.narx import episode_regressors, persistence_rmse

    wall: dict[str, float] = {}
    rec: dict[str, Any] = {"seed": int(seed)}
    plot: dict[str, Any] = {}

    # literal pipeline: the loop's largest stable scale vs the unoptimised pattern's
    lit = literal_preset()
    t0 = time.perf_counter()
    res_lit = _learn(WALK_CLIP, lit, lit_eps, episode_s, seed, progress)
    wall["literal_learning"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    unopt, scan = unoptimised_scan(HumanoidSim(res_lit.spec), res_lit.gait, episode_s, res_lit.learning.config.ramp_s,
                                   hooks=evaluation_hooks(res_lit, feedback))
    wall["literal_unoptimised_scan"] = time.perf_counter() - t0
    rec.update(literal_preset=lit, unoptimised_max_stable_scale=unopt, learned_max_stable_scale=float(res_lit.learning.max_stable_scale),
               literal_episodes=len(res_lit.learning.episodes), literal_falls=int(sum(e.fell for e in res_lit.learning.episodes)),
               unoptimised_scan=scan)
    # fresh episodes of the learned literal controller at its largest stable scale: do they hold, and how well
    # does the NARX predictor that chose their actions forecast them (held out, on the predictor's time grid)?
    t0 = time.perf_counter()
    lit_scale = float(res_lit.learning.max_stable_scale)
    rec.update(literal_verified=None, literal_verified_survivals=None, narx_error_ratio_literal=None)
    if lit_scale > 0 and res_lit.learning.predictor is not None:
        checks = [_learned_episode(res_lit, lit_scale, episode_s, seed, evaluation_hooks(res_lit, feedback), stream=k) for k in range(int(n_verify))]
        held_lit = [decimate_episode(c.gyro, c.actions, int(res_lit.learning.config.decision_steps)) for c in checks]
        held_lit = [h for h in held_lit if len(h[0]) > 3]
        survived = int(sum(not c.fell for c in checks))
        rec.update(literal_verified=survived >= 0.8 * len(checks), literal_verified_survivals=f"{survived}/{len(checks)}",
                   literal_verified_fraction=survived / len(checks), literal_verified_fall_times=[c.fall_time for c in checks],
                   narx_error_ratio_literal=None if not held_lit else res_lit.learning.predictor.rmse_on(held_lit) / persistence_rmse(held_lit))
        # the largest scale at or below it (steps of REPRODUCE_STEP, at most REPRODUCE_STEPS of them) that 4 in 5 fresh episodes walk
        rows = [{"scale": lit_scale, "survived": survived, "tries": len(checks)}]
        for k in range(1, REPRODUCE_STEPS + 1):
            if rows[-1]["survived"] >= 0.8 * rows[-1]["tries"]:
                break
            s_k = round(lit_scale - k * REPRODUCE_STEP, 6)
            if s_k <= 0:
                break
            fresh = [_learned_episode(res_lit, s_k, episode_s, seed, evaluation_hooks(res_lit, feedback), stream=j) for j in range(int(n_verify))]
            rows.append({"scale": s_k, "survived": int(sum(not c.fell for c in fresh)), "tries": len(fresh)})
        good = [r["scale"] for r in rows if r["survived"] >= 0.8 * r["tries"]]
        rec.update(literal_reproduced_scale=good[0] if good else None, literal_reproduction=rows)
    wall["literal_verification"] = time.perf_counter() - t0

    # balanced pipeline at full scale
    t0 = time.perf_counter()
    res_bal = _learn(WALK_CLIP, "balanced", bal_eps, episode_s, seed, progress)
    wall["balanced_learning"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    hooks = evaluation_hooks(res_bal, feedback)
    plain = _nominal(HumanoidSim(res_bal.spec), res_bal.gait, 1.0, walk_s, res_bal.learning.config.ramp_s)
    nominal = _nominal(HumanoidSim(res_bal.spec), res_bal.gait, 1.0, walk_s, res_bal.learning.config.ramp_s, hooks) if hooks else plain
    learned = _learned_episode(res_bal, 1.0, walk_s, seed, hooks)
    wall["balanced_evaluation"] = time.perf_counter() - t0
    lr = res_bal.learning
    rec.update(gyro_rms_unoptimised=plain.gyro_rms, unoptimised_fell=bool(plain.fell),
               gyro_rms_unoptimised_feedback=nominal.gyro_rms, unoptimised_feedback_fell=bool(nominal.fell), gyro_rms_learned=learned.gyro_rms,
               learned_fell=bool(learned.fell), balanced_max_stable_scale=float(lr.max_stable_scale), episodes=len(lr.episodes),
               falls_learned=int(sum(e.fell for e in lr.episodes)), walk_heading_change_deg=learned.heading_change_deg,
               walk_forward_m=learned.forward_distance)
    bal = getattr(res_bal, "balance", None)
    rec.update(balance_gains=None if bal is None else bal.gains.to_dict(), balance_pushed_episodes=None if bal is None else int(bal.pushed_episodes),
               balance_pushed_falls=None if bal is None else int(bal.pushed_falls))

    # NARX one-step error on the held-out learned episode vs persistence, on the predictor's time grid
    m = int(lr.config.decision_steps)
    held = [decimate_episode(learned.gyro, learned.actions, m)]
    narx = lr.predictor.rmse_on(held)
    pers = persistence_rmse(held)
    rec.update(narx_rmse=narx, persistence_rmse=pers, narx_error_ratio=narx / pers, narx_dt=m * learned.control_dt)
    z, s_t, s_next = episode_regressors(*held[0])
    plot.update(log_literal=res_lit.learning.log, log_balanced=lr.log, control_dt=m * learned.control_dt,
                gyro_measured=s_next, gyro_predicted=lr.predictor.predict(z, s_t, warn=False),
                walk_xy_learned=learned.xy, walk_xy_unoptimised=nominal.xy)

    # turning clip
    t0 = time.perf_counter()
    res_turn = _learn(TURN_CLIP, "balanced", bal_eps, episode_s, seed, progress)
    turn = _learned_episode(res_turn, 1.0, walk_s, seed, evaluation_hooks(res_turn, feedback))
    wall["turn"] = time.perf_counter() - t0
    rec.update(turn_heading_change_deg=turn.heading_change_deg, turn_fell=bool(turn.fell), turn_period_s=float(res_turn.gait.period_s))
    plot.update(turn_xy_learned=turn.xy)

    # pushes
    t0 = time.perf_counter()
    reports = _push_survival(res_bal, n_pushes, seed, hooks)
    wall["pushes"] = time.perf_counter() - t0
    rec.update(push_survival_unoptimised=float(reports["unoptimised"].survival), push_survival_learned=float(reports["learned"].survival),
               push_survival_unoptimised_feedback=None if "unoptimised_feedback" not in reports else float(reports["unoptimised_feedback"].survival),
               pushes={k: r.to_dict() for k, r in reports.items() if k != "unoptimised_feedback"})
    plot.update(pushes=rec["pushes"])
    rec["wall_s"] = wall
    rec["log_literal"] = res_lit.learning.log
    rec["log_balanced"] = lr.log
    rec["plot"] = plot
    return rec


def _run_job(seed: int, **kwargs: Any) -> dict:
    return run_seed(seed, **kwargs)


# --- summary --------------------------------------------------------------------------------
def _median(values) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(np.median(v)) if v else None


def summarise(records: list[dict], human_turn_deg: float | None, wall_s: float) -> dict:
    """Top-level medians over the seeds and the task's ``targets``."""
    med = {k: _median(r.get(k) for r in records) for k in (
        "unoptimised_max_stable_scale", "learned_max_stable_scale", "gyro_rms_unoptimised", "gyro_rms_learned",
        "narx_error_ratio", "narx_error_ratio_literal", "literal_verified_fraction", "literal_reproduced_scale", "walk_forward_m", "turn_heading_change_deg", "push_survival_unoptimised",
        "push_survival_learned", "push_survival_unoptimised_feedback", "gyro_rms_unoptimised_feedback")}
    heading = _median(None if r["walk_heading_change_deg"] is None else abs(r["walk_heading_change_deg"]) for r in records)
    gain = _median(r["learned_max_stable_scale"] - r["unoptimised_max_stable_scale"] for r in records)
    repro_gain = _median((r.get("literal_reproduced_scale") or 0.0) - r["unoptimised_max_stable_scale"] for r in records)
    gyro_ratio = _median(r["gyro_rms_learned"] / r["gyro_rms_unoptimised"] for r in records)
    fall_rate = _median(r["falls_learned"] / max(1, r["episodes"]) for r in records)
    push_gain = _median(None if r["push_survival_learned"] is None else r["push_survival_learned"] - r["push_survival_unoptimised"] for r in records)
    gyro_ratio_fb = _median(r["gyro_rms_learned"] / r["gyro_rms_unoptimised_feedback"] for r in records if r.get("gyro_rms_unoptimised_feedback"))
    push_gain_fb = _median(None if r.get("push_survival_unoptimised_feedback") is None else r["push_survival_learned"] - r["push_survival_unoptimised_feedback"]
                           for r in records)
    verified = [r["literal_verified"] for r in records if r.get("literal_verified") is not None]
    parts: dict[str, float] = {}
    for r in records:
        for k, v in r["wall_s"].items():
            parts[k] = parts.get(k, 0.0) + v
    targets = {
        "literal_learned_scale_at_least_0.8": med["learned_max_stable_scale"] >= 0.8,
        "literal_learned_0.2_above_unoptimised": gain is not None and gain >= 0.2 - 1e-9,
        # the learned scale holds: fresh episodes of the learned controller walk there at least 4 times in 5
        "literal_learned_scale_reproduced": med["literal_verified_fraction"] is not None and med["literal_verified_fraction"] >= 0.8 - 1e-9,
        # the largest scale that fresh episodes of the learned controller walk 4 times in 5: >= 0.8 and 0.2 above the unoptimised
        "literal_reproduced_scale_at_least_0.8": med["literal_reproduced_scale"] is not None and med["literal_reproduced_scale"] >= 0.8 - 1e-9,
        "literal_reproduced_0.2_above_unoptimised": repro_gain is not None and repro_gain >= 0.2 - 1e-9,
        "balanced_gyro_rms_25pct_lower": gyro_ratio is not None and gyro_ratio <= 0.75,
        "balanced_at_most_1_fall_in_10": fall_rate is not None and fall_rate <= 0.1 + 1e-9,
        "narx_error_ratio_at_most_0.5": med["narx_error_ratio"] is not None and med["narx_error_ratio"] <= 0.5,
        "narx_error_ratio_literal_at_most_0.5": med["narx_error_ratio_literal"] is not None and med["narx_error_ratio_literal"] <= 0.5,
        "walk_heading_at_most_15_deg": heading is not None and heading <= 15.0,
        "walk_forward_at_least_2.5_m": med["walk_forward_m"] is not None and med["walk_forward_m"] >= 2.5,
        "push_survival_0.2_above": push_gain is not None and push_gain >= 0.2 - 1e-9,
        # the learning's own share: against the unoptimised pattern carrying the same feedback hooks
        "balanced_gyro_rms_25pct_lower_than_with_feedback_alone": gyro_ratio_fb is not None and gyro_ratio_fb <= 0.75,
        "push_survival_0.2_above_feedback_alone": push_gain_fb is not None and push_gain_fb >= 0.2 - 1e-9,
        "under_30_min": wall_s < 1800.0,
    }
    return {
        "seeds": records,
        **{k: med[k] for k in ("narx_error_ratio", "walk_forward_m", "turn_heading_change_deg", "push_survival_unoptimised", "push_survival_learned")},
        "walk_heading_change_deg": heading,
        "turn_human_heading_change_deg": human_turn_deg,
        "medians": {**med, "walk_heading_change_deg": heading, "learned_minus_unoptimised_scale": gain, "gyro_rms_ratio": gyro_ratio,
                    "falls_per_episode": fall_rate, "push_survival_gain": push_gain, "gyro_rms_ratio_to_feedback_alone": gyro_ratio_fb,
                    "push_survival_gain_over_feedback_alone": push_gain_fb, "literal_verified": f"{sum(verified)}/{len(verified)}"},
        "targets": targets,
        "wall_s": wall_s,
        "wall_s_parts": parts,
    }


def _table(record: dict) -> None:
    f = lambda v, w=8, p=3: f"{'-':>{w}s}" if v is None else f"{v:{w}.{p}f}"  # noqa: E731
    print(f"{'seed':>4s} {'unopt s':>8s} {'learn s':>8s} {'fresh':>5s} {'repro s':>8s} {'gyro un':>8s} {'gyro ln':>8s} {'eps':>4s} {'falls':>5s} {'narx/p':>8s} "
          f"{'head':>8s} {'fwd [m]':>8s} {'turn':>8s} {'push un':>8s} {'push ln':>8s} {'wall [s]':>8s}")
    for r in record["seeds"]:
        print(f"{r['seed']:4d} {f(r['unoptimised_max_stable_scale'])} {f(r['learned_max_stable_scale'])} {r.get('literal_verified_survivals') or '-':>5s} {f(r.get('literal_reproduced_scale'))} "
              f"{f(r['gyro_rms_unoptimised'], 7)}{'*' if r['unoptimised_fell'] else ' '} "
              f"{f(r['gyro_rms_learned'], 7)}{'*' if r['learned_fell'] else ' '} {r['episodes']:4d} {r['falls_learned']:5d} {f(r['narx_error_ratio'])} {f(r['walk_heading_change_deg'], 8, 1)} "
              f"{f(r['walk_forward_m'])} {f(r['turn_heading_change_deg'], 7, 1)}{'*' if r['turn_fell'] else ' '} {f(r['push_survival_unoptimised'], 8, 2)} "
              f"{f(r['push_survival_learned'], 8, 2)} {sum(r['wall_s'].values()):8.1f}")
    m = record["medians"]
    print(f"{'med':>4s} {f(m['unoptimised_max_stable_scale'])} {f(m['learned_max_stable_scale'])} {f(m['literal_verified_fraction'], 5, 2)} {f(m['literal_reproduced_scale'])} "
          f"{f(m['gyro_rms_unoptimised'])} "
          f"{f(m['gyro_rms_learned'])} {'':4s} {'':5s} {f(m['narx_error_ratio'])} {f(m['walk_heading_change_deg'], 8, 1)} {f(m['walk_forward_m'])} "
          f"{f(m['turn_heading_change_deg'], 8, 1)} {f(m['push_survival_unoptimised'], 8, 2)} {f(m['push_survival_learned'], 8, 2)}")
    print(f"(scales: literal pipeline '{record['seeds'][0]['literal_preset']}'; gyro, heading |deg|, forward, pushes: balanced at scale 1.0; "
          f"human turn {f(record['turn_human_heading_change_deg'], 1, 1)} deg)")
    print("wall per part [s]:", ", ".join(f"{k} {v:.1f}" for k, v in record["wall_s_parts"].items()), f"| total {record['wall_s']:.1f}")
    print("targets:", ", ".join(f"{k}={'yes' if v else 'NO'}" for k, v in record["targets"].items()))


def run(args: argparse.Namespace) -> dict:
    from lfdkit.cli.options import cluster_from_args
    from lfdkit.core.parallel import sweep

    seeds = parse_seeds(args.seeds)
    if args.plots is not None:
        from lfdkit.core.files import check_output_path

        check_output_path(f"{args.plots}/learning.png")
    t0 = time.perf_counter()
    serial = args.jobs == 1 or len(seeds) == 1
    episodes = args.episodes if args.episodes is not None else (args.literal_episodes, args.balanced_episodes)
    job = partial(_run_job, episodes=episodes, episode_s=args.episode_s, walk_s=args.walk_s, n_pushes=args.pushes, feedback=args.feedback,
                  progress=serial, n_verify=args.verify)
    with cluster_from_args(args):
        records = sweep(job, seeds, n_jobs=args.jobs, desc="walk-learning seeds", backend=getattr(args, "backend", None))
    plots = [r.pop("plot") for r in records]
    human = human_heading_change_deg(TURN_CLIP, args.walk_s)
    record = summarise(records, human, time.perf_counter() - t0)
    record["settings"] = {"episodes": list(episodes) if isinstance(episodes, tuple) else episodes, "episode_s": args.episode_s, "walk_s": args.walk_s, "pushes": args.pushes,
                          "verify": args.verify,
                          "feedback": args.feedback,
                          "walk_clip": WALK_CLIP, "turn_clip": TURN_CLIP}
    if args.plots is not None:
        from lfdkit.viz.walk_learning import write_walk_learning_figures

        record["plots"] = [str(p) for p in write_walk_learning_figures(records, plots, args.plots)]
    _table(record)
    return record
