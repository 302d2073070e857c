"""Orientation demonstrations for :class:`~lfdkit.ds.orientation.QuaternionDS`: sets, clean-up, labels.

* :func:`orientation_demoset`: a :class:`~lfdkit.core.demonstration.DemoSet` from quaternion arrays;
* :func:`prepare_orientation_demos`: validation, sign continuity, the attractor ``q_att`` (Frechet
  mean of the end orientations), optionally every demonstration shifted to end there;
* :func:`orientation_labels`: the inputs ``x_i = log_{q_att} q_i`` and the labels
  ``y_i = Gamma_{q_i -> q_att}(log_{q_i} q_{i+1})`` (Algorithm 2 of the SEDS-on-neoDavid thesis).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_positive, check_quaternions
from lfdkit.stats import quaternion as quat

__all__ = ["orientation_demoset", "prepare_orientation_demos", "orientation_labels"]


def orientation_demoset(quaternions: Any, dt: float, positions: Any = None, name: str = "") -> Any:
    """A :class:`~lfdkit.core.demonstration.DemoSet` of orientation demonstrations.

    Parameters
    ----------
    quaternions : list of array_like, each shape (N_j, 4)
        Unit quaternions (w, x, y, z), one array per demonstration.
    dt : float
        Sampling period (s).
    positions : list of array_like, each shape (N_j, D), optional
        Positions recorded with the orientations; default the origin of 3-D space
        at every sample (an orientation-only recording).
    name : str

    Returns
    -------
    DemoSet
    """
    from lfdkit.core.demonstration import Demonstration, DemoSet

    dt = check_positive(dt, "dt")
    if isinstance(quaternions, np.ndarray) and quaternions.ndim == 2:
        quaternions = [quaternions]
    demos = []
    for j, q in enumerate(quaternions):
        q = check_quaternions(q, f"quaternions[{j}]")
        x = np.zeros((len(q), 3)) if positions is None else positions[j]
        demos.append(Demonstration(t=np.arange(len(q)) * float(dt), x=x, q=q))
    return DemoSet(tuple(demos), name=name, dt=float(dt))


def prepare_orientation_demos(
    demos: list[np.ndarray], shift_to_attractor: bool = False, end_tol_deg: float = 5.0
) -> tuple[list[np.ndarray], np.ndarray]:
    """Validate orientation demonstrations, remove sign flips, find (or impose) the attractor.

    Parameters
    ----------
    demos : list of array_like, each shape (N_j, 4), N_j >= 2
        Unit quaternions (w, x, y, z).
    shift_to_attractor : bool, default False
        Rotate each demonstration (left multiplication ``q_att e_j^* q``, ``e_j``
        its end) so that all end at the Frechet mean of the end points (all
        trajectories are shifted to end at the same attractor).
    end_tol_deg : float, default 5
        Without shifting, the largest accepted rotation angle between an end
        point and the attractor.

    Returns
    -------
    demos : list of ndarray, each (N_j, 4), sign-continuous and on ``q_att``'s hemisphere at the end
    q_att : ndarray, shape (4,)
    """
    if isinstance(demos, np.ndarray) and demos.ndim == 2:
        demos = [demos]
    if not isinstance(demos, (list, tuple)) or len(demos) == 0:
        raise ValueError(f"demos must be a non-empty list of (N, 4) quaternion arrays, got {type(demos).__name__}")
    clean = []
    for j, q in enumerate(demos):
        q = check_quaternions(q, f"demos[{j}]")
        if len(q) < 2:
            raise ValueError(f"demos[{j}] needs at least 2 samples, got {len(q)}")
        clean.append(quat.make_continuous(q))
    ends = np.stack([q[-1] for q in clean])
    q_att = quat.frechet_mean(ends)
    if shift_to_attractor:
        clean = [quat.make_continuous(quat.quat_multiply(quat.quat_multiply(q_att, quat.quat_conjugate(q[-1])), q))
                 for q in clean]
    else:
        ang = np.degrees(quat.rotation_angle(ends, q_att))
        if np.any(ang > end_tol_deg):
            i = int(np.argmax(ang))
            raise ValueError(
                f"demonstrations must end at one attractor orientation: demo {i} ends {ang[i]:.1f} deg from the "
                f"mean end orientation (tolerance {end_tol_deg:g} deg); pass shift_to_attractor=True to shift them"
            )
    clean = [q * (1.0 if q[-1] @ q_att >= 0 else -1.0) for q in clean]
    return clean, q_att


def orientation_labels(demos: list[np.ndarray], q_att: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inputs ``x_i = log_{q_att} q_i`` and labels ``y_i`` of Algorithm 2 (module docstring).

    Parameters
    ----------
    demos : list of ndarray, each (N_j, 4)
        Clean demonstrations (:func:`prepare_orientation_demos`).
    q_att : ndarray, shape (4,)

    Returns
    -------
    X : ndarray, shape (n, 3)
        Tangent coordinates of every sample at ``q_att``.
    Y : ndarray, shape (n, 3)
        ``Gamma_{q_i -> q_att}(log_{q_i} q_{i+1})`` in coordinates at ``q_att``; 0 for the last sample.
    Q : ndarray, shape (n, 4)
        The stacked samples (on ``q_att``'s hemisphere).
    """
    Xs, Ys, Qs = [], [], []
    for q in demos:
        qa = quat.align_sign(q, q_att)
        nxt = np.vstack([qa[1:], qa[-1:]])
        body = quat.quat_log(qa, nxt)  # (q_i)_body^des, in T_{q_i}
        att = quat.parallel_transport(qa, np.broadcast_to(q_att, qa.shape), body)
        Ys.append(quat.tangent_coords(q_att, att))
        Xs.append(quat.log_coords(q_att, qa))
        Qs.append(qa)
    return np.vstack(Xs), np.vstack(Ys), np.vstack(Qs)
