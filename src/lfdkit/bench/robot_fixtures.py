"""Shared pieces of the simulated-arm benchmarks (the reaching experiments of the SEDS-on-neoDavid thesis
and the iCub set-up of the closed-loop DMP thesis, METU 2010): models, placement, metrics.

* :func:`cshape_seds` -- the SEDS reaching model of the SEDS-on-neoDavid thesis trained on
  ``3D_Cshape_bottom.mat`` (that thesis's pre-processing, attractor at the origin);
* :func:`place_reach` -- the demonstrations' starts expressed around a target in
  the robot's workspace, with IK start configurations (residual reported);
* :func:`ideal_path` -- the policy integrated kinematically (perfect tracking);
* :func:`minimum_jerk_slerp`, :func:`cshape_pose_demos`, :func:`cshape_pose_models`,
  :func:`wam_pose_goal`, :func:`place_pose_reach` -- the full-pose reaching set-up:
  the C-shape positions paired with *synthetic* orientation demonstrations, a SEDS + QuaternionDS pair, the WAM goal pose and pose-IK starts;
* :func:`overshoot` -- how far the executed path leaves the ideal path's extent,
  per axis (the thesis reports "an overshoot of 10 cm along the x and y axes" with velocity-only references).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.datasets.dsopt import find_shared_dsopt as _find_dsopt
from lfdkit.robots.arm import WAM_TARGET, ArmSetup, inverse_kinematics
from lfdkit.robots.kernels import quat_from_rotation

__all__ = [
    "CSHAPE_PATH", "cshape_seds", "place_reach", "ideal_path", "overshoot", "path_deviation",
    "minimum_jerk_slerp", "cshape_pose_demos", "cshape_pose_models", "wam_pose_goal", "place_pose_reach",
]

CSHAPE_PATH = str(_find_dsopt("3D_Cshape_bottom.mat") or "../shared/data/dsopt/3D_Cshape_bottom.mat")
"""The real C-shape recordings beside the checkout (tests and benchmarks only; the library never needs them)."""


def cshape_seds(path: str = CSHAPE_PATH, n_components: int = 4, max_iter: int = 300, n_points: int = 100, rng: Any = 0,
                stability_rate: float | str = 0.05):
    """SEDS on the C-shape demonstrations (pre-processing of the SEDS-on-neoDavid thesis); returns ``(model, demos)``.

    ``demos`` are the pre-processed demonstrations (ending at the origin).  The
    fixed ``stability_rate`` (``A_k + A_k^T <= -2 eps I``, ``eps = 0.05``) makes the
    field pull firmly into the attractor, so the 4 s simulated reaches settle
    (``"auto"`` picks the smallest rate that reaches the attractor, 0.001 here).
    """
    import warnings

    from lfdkit.datasets import load_dataset
    from lfdkit.ds.seds import SEDS, khansari2011_preprocessing

    if not Path(path).exists():
        raise FileNotFoundError(f"C-shape data not found: {path}")
    demos = khansari2011_preprocessing(n_points=n_points)(load_dataset(f"dsopt:{path}"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # max_iter-limited fits warn; the model is still stable by construction
        model = SEDS(n_components=n_components, n_init=1, max_iter=int(max_iter), stability_rate=stability_rate, rng=rng,
                     progress=False).fit(demos)
    return model, demos


def place_reach(setup: ArmSetup, starts_rel: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Starts ``target + starts_rel`` (k, 3), their IK configurations (k, n) and IK residuals (k,) in metres."""
    task = setup.reduced("position")
    starts = np.asarray(target)[None, :] + np.asarray(starts_rel)
    qs, res = [], []
    for x in starts:
        q, r = inverse_kinematics(task, x, setup.q_home)
        qs.append(q)
        res.append(r)
    return starts, np.array(qs), np.array(res)


def ideal_path(policy_velocity, x0: np.ndarray, target: np.ndarray, dt: float = 1e-3, duration: float = 3.0) -> np.ndarray:
    """RK4 integration of ``xdot = v(x, target)`` from ``x0``: the path of a perfectly tracking arm, (T, 3)."""
    n = int(round(duration / dt))
    out = np.empty((n + 1, x0.shape[0]))
    x = np.asarray(x0, dtype=float).copy()
    out[0] = x
    for k in range(n):
        k1 = policy_velocity(x)
        k2 = policy_velocity(x + 0.5 * dt * k1)
        k3 = policy_velocity(x + 0.5 * dt * k2)
        k4 = policy_velocity(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = x
    return out


def overshoot(x: np.ndarray, ideal: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per-axis excursion (m) of the executed path ``x (T, 3)`` beyond the box spanned by the ideal path and the target."""
    lo = np.minimum(ideal.min(axis=0), target)
    hi = np.maximum(ideal.max(axis=0), target)
    return np.maximum(0.0, x.max(axis=0) - hi) + np.maximum(0.0, lo - x.min(axis=0))


def path_deviation(x: np.ndarray, ideal: np.ndarray, stride: int = 5) -> float:
    """Largest distance (m) of an executed point to the ideal path."""
    pts = x[::stride]
    d = np.linalg.norm(pts[:, None, :] - ideal[None, ::stride, :], axis=2).min(axis=1)
    return float(d.max())


# --------------------------------------------------------------------------- full-pose reaching
def minimum_jerk_slerp(q_start: Any, q_goal: Any, t: np.ndarray) -> np.ndarray:
    """Orientations ``slerp(q_start, q_goal, s(tau))`` with the minimum-jerk profile ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``.

    ``tau = (t - t_0) / (t_end - t_0)``; returns (N, 4) unit quaternions (w, x, y, z)
    starting at ``q_start`` and ending at ``q_goal``, with zero angular velocity and
    acceleration at both ends.
    """
    from lfdkit.stats import quaternion as quat

    t = np.asarray(t, dtype=float)
    tau = (t - t[0]) / (t[-1] - t[0])
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    return quat.slerp(q_start, q_goal, s)


def _random_start_orientations(q_goal: np.ndarray, n: int, angle_deg: tuple[float, float], rng: Any) -> np.ndarray:
    from lfdkit.stats import quaternion as quat

    rng = np.random.default_rng(rng)
    axes = rng.standard_normal((n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.radians(rng.uniform(angle_deg[0], angle_deg[1], size=n))
    rot = quat.quat_from_rotvec(axes * ang[:, None])
    return quat.quat_multiply(rot, np.broadcast_to(q_goal, (n, 4)))


def cshape_pose_demos(q_goal: Any, path: str = CSHAPE_PATH, n_points: int = 100, angle_deg: tuple[float, float] = (20.0, 45.0),
                      rng: Any = 0):
    """Pose-reaching demonstrations: the C-shape positions with synthetic orientation trajectories.

    The positions are the real, position-only recordings of ``3D_Cshape_bottom.mat``
    (pre-processing of the SEDS-on-neoDavid thesis, ending at the origin).  **The orientations are
    synthetic**: for each demonstration a start orientation is drawn by rotating
    ``q_goal`` about a random axis by a random angle in ``angle_deg`` and the
    trajectory is :func:`minimum_jerk_slerp` to ``q_goal`` over the
    demonstration's duration.

    Returns
    -------
    DemoSet
        ``x`` (N, 3) metres, ``q`` (N, 4) on every demonstration.
    """
    from lfdkit.datasets import load_dataset
    from lfdkit.ds.seds import khansari2011_preprocessing

    if not Path(path).exists():
        raise FileNotFoundError(f"C-shape data not found: {path}")
    q_goal = np.asarray(q_goal, dtype=float)
    if q_goal.shape != (4,) or abs(np.linalg.norm(q_goal) - 1.0) > 1e-6:
        raise ValueError(f"q_goal must be a unit quaternion (w, x, y, z) of shape (4,), got {np.asarray(q_goal).shape}")
    demos = khansari2011_preprocessing(n_points=n_points)(load_dataset(f"dsopt:{path}"))
    starts = _random_start_orientations(q_goal, len(demos), angle_deg, rng)
    return demos.replace(demos=tuple(d.replace(q=minimum_jerk_slerp(q0, q_goal, d.t)) for d, q0 in zip(demos.demos, starts)),
                         name=f"{demos.name} + synthetic minimum-jerk orientations")


def cshape_pose_models(q_goal: Any, path: str = CSHAPE_PATH, n_components: int = 4, max_iter: int = 300,
                       n_points: int = 100, orientation_components: int = 2, rng: Any = 0):
    """SEDS (positions) and QuaternionDS (orientations) on :func:`cshape_pose_demos`; returns ``(seds, quat_ds, demos)``."""
    import warnings

    from lfdkit.ds.orientation import QuaternionDS
    from lfdkit.ds.seds import SEDS

    demos = cshape_pose_demos(q_goal, path, n_points=n_points, rng=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pos = SEDS(n_components=n_components, n_init=1, max_iter=int(max_iter), rng=rng, progress=False).fit(demos)
    ori = QuaternionDS(n_components=orientation_components, rng=rng).fit(demos)
    return pos, ori, demos


def wam_pose_goal(setup: ArmSetup, target: np.ndarray = WAM_TARGET) -> tuple[np.ndarray, np.ndarray]:
    """Goal configuration and tool orientation for a pose reach to ``target``: position IK from the home
    configuration, the orientation it ends with (so the goal pose is reachable and well conditioned).

    Returns ``(q_goal (n,), quat_goal (4,))``.
    """
    task = setup.reduced("full")
    q, res = inverse_kinematics(setup.reduced("position"), target, setup.q_home)
    if res > 1e-4:
        raise ValueError(f"target {np.asarray(target).tolist()} is out of reach of {setup.name} (residual {res:.3g} m)")
    R = np.ascontiguousarray(task.kinematics(q).pose[:3, :3])
    return q, quat_from_rotation(R, np.array([1.0, 0.0, 0.0, 0.0]))


def place_pose_reach(setup: ArmSetup, starts_rel: np.ndarray, quats: np.ndarray, target: np.ndarray,
                     q_init: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Start poses ``(target + starts_rel, quats)``: IK configurations (k, n) and the position (m) / orientation (deg)
    residuals (k,) of each; returns ``(starts, q0s, pos_res, ang_res)``.

    Pose IK (:func:`~lfdkit.robots.arm.pose_inverse_kinematics`) from ``q_init`` (default
    home), then from home and 8 seeded perturbations of ``q_init`` until one converges;
    the best is kept and its residuals are reported (never dropped silently)."""
    from lfdkit.robots.arm import pose_inverse_kinematics

    task = setup.reduced("full")
    starts = np.asarray(target)[None, :] + np.asarray(starts_rel)
    q_init = setup.q_home if q_init is None else np.asarray(q_init, dtype=float)
    rng = np.random.default_rng(0)
    inits = [q_init, setup.q_home] + [q_init + rng.uniform(-0.6, 0.6, q_init.shape) for _ in range(8)]
    qs, pr, ar = [], [], []
    for x, qq in zip(starts, np.asarray(quats)):
        best = None
        for q_start in inits:  # DLS can stall at a joint limit: restart from seeded perturbations
            q, p_res, a_res = pose_inverse_kinematics(task, x, qq, q_start)
            if best is None or p_res + np.radians(a_res) * 0.1 < best[1] + np.radians(best[2]) * 0.1:
                best = (q, p_res, a_res)
            if p_res < 1e-6 and a_res < 1e-4:
                break
        q, p_res, a_res = best
        qs.append(q)
        pr.append(p_res)
        ar.append(a_res)
    return starts, np.array(qs), np.array(pr), np.array(ar)
