"""The gait a humanoid imitates and the episodes it runs (Chalodhorn et al. 2007, 2010).

:func:`build_gait` is steps 1-2 of the learning loop (eigenposes of the human
cycle and the cylindrical embedding ``[r, h] = g(phi)``, a :class:`GaitModel`);
:func:`run_episode` is steps 3 and 6 (execute a controller's actions on the
robot, projected back to joint angles, and record the gyro), giving an
:class:`EpisodeRecord`.  :mod:`lfdkit.subspace.learning` runs the loop on them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from lfdkit.core.validation import check_positive
from lfdkit.subspace.clock import PhaseClock, fit_phase_clock
from lfdkit.subspace.cylindrical import CylindricalEmbedding
from lfdkit.subspace.eigenposes import Eigenposes

__all__ = ["GaitModel", "EpisodeRecord", "run_episode", "build_gait"]

@dataclass(frozen=True)
class GaitModel:
    """A gait in the action subspace: eigenposes + embedding + nominal phase rate.

    Attributes
    ----------
    eigenposes : Eigenposes
    embedding : CylindricalEmbedding
        ``g`` at full (human) scale.
    period_s : float
        Nominal duration of one gait cycle (one turn of phi).
    clock : PhaseClock, optional
        Maps the uniformly advancing clock phase to the gait phase,
        ``phi = c(theta)`` (:mod:`.clock`), so that uniform clock steps
        reproduce the training clip's timing; None = phi itself advances
        uniformly (the nominal pattern of Chalodhorn et al.).
    """

    eigenposes: Eigenposes
    embedding: CylindricalEmbedding
    period_s: float
    clock: PhaseClock | None = None

    @property
    def phase_rate(self) -> float:
        """Nominal dphi/dt (rad/s)."""
        return 2.0 * np.pi / self.period_s

    def posture(self, actions: np.ndarray) -> np.ndarray:
        """Joint angles (n, J) of actions (n, d) = (phi, r, h, ...): inverse cylindrical, then inverse PCA."""
        return self.eigenposes.inverse_transform(self.embedding.from_cylindrical(np.atleast_2d(actions)))

    def start_phase(self) -> float:
        """Phase of the first training posture (where a walk starts)."""
        return 0.0


@dataclass
class EpisodeRecord:
    """What one episode executed and sensed.

    ``actions[t]`` was commanded at step t and ``gyro[t]`` read at the end of it.
    """

    scale: float
    mode: str
    actions: np.ndarray
    gyro: np.ndarray
    height: np.ndarray
    tilt: np.ndarray
    xy: np.ndarray
    fell: bool
    fall_time: float | None
    control_dt: float
    postures: np.ndarray | None = None
    heading: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return len(self.gyro) * self.control_dt

    @property
    def gyro_rms(self) -> float:
        return float(np.sqrt(np.mean(self.gyro**2))) if len(self.gyro) else float("nan")

    @property
    def distance(self) -> float:
        """Planar displacement of the torso from start to end (m)."""
        return float(np.linalg.norm(self.xy[-1] - self.xy[0])) if len(self.xy) else 0.0

    @property
    def heading_change_deg(self) -> float | None:
        """Unwrapped change of the torso heading from start to end (degrees; + = left turn)."""
        if self.heading is None or len(self.heading) < 2:
            return None
        h = np.unwrap(self.heading)
        return float(np.rad2deg(h[-1] - h[0]))

    def path_length(self, every: int = 1) -> float:
        """Length (m) of the torso's planar path sampled every ``every`` steps (e.g. once a gait cycle)."""
        every = max(1, int(every))
        P = self.xy[::every]
        if (len(self.xy) - 1) % every:
            P = np.vstack([P, self.xy[-1]])
        return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()) if len(P) > 1 else 0.0

    @property
    def forward_distance(self) -> float:
        """Displacement along +x (the starting heading) (m)."""
        return float(self.xy[-1, 0] - self.xy[0, 0]) if len(self.xy) else 0.0

    def summary(self) -> dict:
        return {
            "scale": round(float(self.scale), 4),
            "mode": self.mode,
            "steps": int(len(self.gyro)),
            "fell": bool(self.fell),
            "fall_time": None if self.fall_time is None else round(float(self.fall_time), 3),
            "gyro_rms": round(self.gyro_rms, 5),
            "distance_m": round(self.distance, 4),
            "forward_m": round(self.forward_distance, 4),
            "heading_change_deg": None if self.heading_change_deg is None else round(self.heading_change_deg, 2),
        }


def run_episode(
    sim: Any,
    gait: GaitModel,
    controller: Any,
    scale: float,
    duration_s: float = 20.0,
    ramp_s: float = 2.0,
    record_postures: bool = False,
    hooks: Sequence[Any] = (),
) -> EpisodeRecord:
    """Execute one episode on the black-box simulator and record it.

    The robot starts in the mean posture (the subspace origin); the pattern's
    amplitude ramps linearly from 0 to its full value over ``ramp_s`` seconds.
    The episode ends early when the robot falls (``sim.is_fallen()``).

    Parameters
    ----------
    sim : HumanoidSim-like
        Needs ``reset(posture)``, ``step(posture) -> gyro (3,)``, ``control_dt``,
        ``torso_height()``, ``torso_tilt()``, ``torso_xy()``, ``is_fallen()``.
    gait : GaitModel
    controller : NominalController or PredictiveController
    scale : float
        Recorded in the result (the controller's ``g`` already carries it).
    hooks : sequence, optional
        Objects that take part in every step, each with any of the methods
        ``reset(sim)`` (after the robot is reset), ``command(t, q, gyro) -> q``
        (adjusts the posture command (J,) at step t; ``gyro`` (3,) is the last
        reading; e.g. a heading feedback) and ``before_step(t, sim)`` (e.g. a
        push applied to the robot).
    """
    check_positive(duration_s, "duration_s")
    n = int(round(duration_s / sim.control_dt))
    d = gait.embedding.n_dims_
    A = np.zeros((n, d))
    G = np.zeros((n, 3))
    H = np.zeros(n)
    tilt = np.zeros(n)
    XY = np.zeros((n + 1, 2))
    has_heading = hasattr(sim, "torso_heading")
    HD = np.zeros(n + 1)
    P = np.zeros((n, gait.eigenposes.n_joints_)) if record_postures else None
    s_prev = s_t = sim.reset(gait.posture(np.zeros((1, d)))[0])
    XY[0] = sim.torso_xy()
    if has_heading:
        HD[0] = sim.torso_heading()
    hooks = tuple(hooks)
    for h in hooks:
        if hasattr(h, "reset"):
            h.reset(sim)
    commands = [h for h in hooks if hasattr(h, "command")]
    perturbs = [h for h in hooks if hasattr(h, "before_step")]
    a_prev = None
    fell, fall_time, T = False, None, n
    for t in range(n):
        ramp = min(1.0, (t + 1) * sim.control_dt / ramp_s) if ramp_s > 0 else 1.0
        a = controller.act(t, s_t, s_prev, a_prev, ramp)
        q = gait.posture(a[None, :])[0]
        for h in commands:
            q = h.command(t, q, s_t)
        for h in perturbs:
            h.before_step(t, sim)
        gyro = sim.step(q)
        A[t], G[t], H[t], tilt[t], XY[t + 1] = a, gyro, sim.torso_height(), sim.torso_tilt(), sim.torso_xy()
        if P is not None:
            P[t] = q
        if has_heading:
            HD[t + 1] = sim.torso_heading()
        s_prev, s_t, a_prev = s_t, gyro, a
        if not np.all(np.isfinite(gyro)) or sim.is_fallen():
            fell, fall_time, T = True, (t + 1) * sim.control_dt, t + 1
            break
    return EpisodeRecord(
        float(scale),
        controller.mode,
        A[:T],
        G[:T],
        H[:T],
        tilt[:T],
        XY[: T + 1],
        fell,
        fall_time,
        sim.control_dt,
        None if P is None else P[:T],
        HD[: T + 1] if has_heading else None,
    )


def build_gait(
    angles: np.ndarray,
    period_s: float,
    n_components: int = 3,
    n_harmonics: int = 4,
    reducer: str | Any = "pca",
    phase_clock: bool = False,
    phase_plane: str = "leading",
) -> GaitModel:
    """Steps 1-2: eigenposes and the cylindrical embedding of a joint-angle cycle (T, J).

    With ``phase_clock`` the gait also gets the clip's phase clock
    (:func:`~lfdkit.subspace.clock.fit_phase_clock` of the frames' phases), so
    the nominal pattern keeps the clip's timing (off by default; the
    ``"lipm-steps"`` preset of :mod:`lfdkit.subspace.walk` turns it on).

    ``n_components > 3`` gives the hyperdimensional embedding (several
    cylindrical frames sharing ``phi``: ``[r, h_1..h_{n-2}] = g(phi)``);
    ``phase_plane="fundamental"`` takes ``phi`` in the plane of the cycle's first
    harmonic (:func:`~lfdkit.subspace.cylindrical.fundamental_plane_basis`), which
    keeps it monotone where the leading-eigenpose angle steps backwards.
    """
    eig = Eigenposes(n_components=n_components, reducer=reducer).fit(angles)
    Y = eig.transform(angles)
    emb = CylindricalEmbedding(n_harmonics=n_harmonics, phase_plane=phase_plane).fit(Y)
    clock = fit_phase_clock(emb.to_cylindrical(Y)[:, 0]) if phase_clock else None
    return GaitModel(eig, emb, float(period_s), clock)
