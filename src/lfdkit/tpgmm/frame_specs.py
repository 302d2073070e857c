"""Task frames from short text specifications: the frames of ``lfdkit fit tpgmm`` and ``lfdkit rollout``.

Training (:func:`training_frames_from_spec`, attaches frames to demonstrations):

* ``"start-end"``: a frame at each demonstration's start, oriented along its
  initial direction, and one at its end, world-oriented, with a rest phase
  appended on the last point (:func:`lfdkit.tpgmm.tasks.lasa_frame_task`; 2-D data);
* ``"demo"``: the frames stored with the demonstrations;
* ``"npz:PATH"``: arrays ``A (M, P, d, d)`` and ``b (M, P, d)``, one fixed
  frame set per demonstration in the data's coordinates.

Reproduction (:func:`frames_from_spec`, frame sets for a fitted model):

* ``"train"`` (or None / ""): the training situations;
* ``"move:DEG,DX,DY"``: each training situation with its first (start) frame
  rotated by DEG degrees about its origin and shifted by (DX, DY) (2-D models);
* ``"npz:PATH"``: arrays ``A (M, P, d, d)`` and ``b (M, P, d)`` in the output
  coordinates, lifted with an untransformed time coordinate (Calinon et al. 2014, eq. 7).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet, Demonstration, TaskFrame
from lfdkit.tpgmm.frames import FrameSet, lift_time
from lfdkit.tpgmm.tasks import lasa_frame_task, moved_start_frames

__all__ = ["TRAINING_FRAME_SPECS", "REPRODUCTION_FRAME_SPECS", "training_frames_from_spec", "frames_from_spec"]

TRAINING_FRAME_SPECS = ("start-end", "demo", "npz:PATH")
"""The forms :func:`training_frames_from_spec` accepts."""

REPRODUCTION_FRAME_SPECS = ("train", "move:DEG,DX,DY", "npz:PATH")
"""The forms :func:`frames_from_spec` accepts."""


def _load_frame_arrays(path: str) -> tuple[np.ndarray, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        if "A" not in f or "b" not in f:
            raise ValueError(f"npz:{path} must hold arrays 'A' and 'b', got {sorted(f.files)}")
        return np.asarray(f["A"], dtype=float), np.asarray(f["b"], dtype=float)


def training_frames_from_spec(demos: DemoSet, spec: str, n_samples: int = 100, hold: float = 0.1) -> DemoSet:
    """Demonstrations with the task frames of ``spec`` attached (see the module doc).

    Parameters
    ----------
    demos : DemoSet
    spec : {"start-end", "demo", "npz:PATH"}
    n_samples : int
        ``"start-end"``: samples of each resampled demonstration (before the rest phase).
    hold : float
        ``"start-end"``: rest phase on each demonstration's last point, as a
        fraction of its duration (0: none); it makes the end frame tight at the
        end, so reproductions for moved start frames end on it.

    Returns
    -------
    DemoSet
        Demonstrations carrying their frames (``Demonstration.frames``), ready for :meth:`TPGMM.fit`.
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    if spec == "start-end":
        if demos.n_dims != 2:
            raise ValueError(f"start-end frames need 2-D demonstrations, got {demos.n_dims}-D; use npz:PATH")
        return lasa_frame_task(demos=demos, n_samples=n_samples, hold=hold).demos
    if spec == "demo":
        return demos
    if isinstance(spec, str) and spec.startswith("npz:"):
        A, b = _load_frame_arrays(spec[4:])
        m, d = len(demos), demos.n_dims
        if A.ndim != 4 or A.shape[0] != m or A.shape[2:] != (d, d) or b.shape != A.shape[:3]:
            raise ValueError(f"{spec}: A must have shape ({m}, P, {d}, {d}) and b ({m}, P, {d}), got {A.shape}, {b.shape}")
        lengths = {dm.n_samples for dm in demos}
        if len(lengths) != 1:
            raise ValueError(f"demonstrations have different lengths {sorted(lengths)}; align them first")
        return demos.replace(demos=tuple(
            Demonstration(t=dm.t, x=dm.x, frames=tuple(TaskFrame(A[i, j], b[i, j], f"frame{j + 1}") for j in range(A.shape[1])))
            for i, dm in enumerate(demos)
        ))
    raise ValueError(f"training frames must be one of {', '.join(TRAINING_FRAME_SPECS)}, got {spec!r}")


def frames_from_spec(model: Any, spec: str | None) -> list[FrameSet]:
    """Frame sets for reproductions with a fitted :class:`~lfdkit.tpgmm.TPGMM` (see the module doc).

    Parameters
    ----------
    model : TPGMM
        Fitted.
    spec : {"train", "move:DEG,DX,DY", "npz:PATH"} or None

    Returns
    -------
    list of FrameSet
        One per situation.
    """
    m = 0 if model.train_frames_A_ is None else model.train_frames_A_.shape[0]
    if spec in (None, "", "train"):
        if m == 0:
            raise ValueError("this model records no training frames; give the frames as npz:PATH")
        return [model.training_frames(i) for i in range(m)]
    if spec.startswith("move:"):
        try:
            deg, dx, dy = (float(v) for v in spec[5:].split(","))
        except ValueError:
            raise ValueError(f"move:DEG,DX,DY needs three numbers, got {spec!r}") from None
        if model.n_dims_ != 3:
            raise ValueError("move:DEG,DX,DY is for 2-D position models (datapoints [t, x, y])")
        if m == 0:
            raise ValueError("this model records no training frames to move; give the frames as npz:PATH")
        return [moved_start_frames(model.training_frames(i), np.radians(deg), (dx, dy)) for i in range(m)]
    if spec.startswith("npz:"):
        A, b = _load_frame_arrays(spec[4:])
        d = model.n_dims_ - 1
        if A.ndim != 4 or A.shape[1] != model.n_frames_ or A.shape[2:] != (d, d) or b.shape != A.shape[:3]:
            raise ValueError(
                f"{spec}: A must have shape (M, {model.n_frames_}, {d}, {d}) and b (M, {model.n_frames_}, {d}), "
                f"got {A.shape} and {b.shape}"
            )
        La, Lb = lift_time(A, b)
        return [FrameSet(La[i][None], Lb[i][None], model.frame_names_) for i in range(A.shape[0])]
    raise ValueError(f"reproduction frames must be one of {', '.join(REPRODUCTION_FRAME_SPECS)}, got {spec!r}")
