"""Task-parameterized GMM with minimal intervention control (Calinon et al. 2014; Calinon 2016).

Notation: datapoints ``xi = [t, x]`` (D = 1 + d, time first), P task frames
``{A_{n,j}, b_{n,j}}`` mapping local to global coordinates (``xi = A u + b``),
K components with per-frame centers ``mu_i^(j)`` and covariances
``Sigma_i^(j)``.

* :mod:`.frames`: frames (fixed or moving, eq. 7 block frames) and the tensor dataset;
* :mod:`.frame_specs`: frames from text specifications (``"start-end"``, ``"move:DEG,DX,DY"``, ``"npz:PATH"``);
* :mod:`.params`: :class:`TPGMMParams`;
* :mod:`.em`: EM over frames (eq. 1), initialisation, covariance shrinkage and floor, BIC;
* :mod:`.estimator`: :class:`TPGMM` (fit, reproduce, rollout, save / load);
* :mod:`.reproduction`: temporary GMM (eq. 2) and GMR with time input (eq. 3; Calinon et al. 2007), the flow tube;
* :mod:`.mic`: minimal intervention control along the flow tube (eqs. 4-6; Todorov & Jordan 2002), via :mod:`lfdkit.control`;
* :mod:`.tasks`: the synthetic peg-transport task of Calinon et al. 2014 (Sec. III) and LASA-based frame tasks.
"""

from lfdkit.tpgmm.frames import (
    FrameSet,
    block_frame,
    lift_time,
    observe_in_frames,
    pan_tilt_from_direction,
    rotation_2d,
    rotation_from_pan_tilt,
    tensor_dataset,
)
from lfdkit.tpgmm.params import TPGMMParams
from lfdkit.tpgmm.em import (
    distance_covariance_floor,
    shrink_covariances,
    tpgmm_bic,
    tpgmm_e_step,
    tpgmm_em,
    tpgmm_initialize,
    tpgmm_m_step,
)
from lfdkit.tpgmm.estimator import TPGMM
from lfdkit.tpgmm.frame_specs import frames_from_spec, training_frames_from_spec
from lfdkit.tpgmm.mic import CONTROLLERS, MICResult, minimal_intervention_rollout
from lfdkit.tpgmm.reproduction import OnlineReproducer, Reproduction, gmr_per_step, product_of_transformed_gaussians, reproduce
from lfdkit.tpgmm.tasks import ConePose, FrameTask, frame_passing_distances, lasa_frame_task, moved_start_frames, peg_transport_task

__all__ = [
    "shrink_covariances",
    "distance_covariance_floor",
    "FrameSet",
    "block_frame",
    "lift_time",
    "observe_in_frames",
    "pan_tilt_from_direction",
    "rotation_2d",
    "rotation_from_pan_tilt",
    "tensor_dataset",
    "TPGMM",
    "TPGMMParams",
    "tpgmm_bic",
    "tpgmm_e_step",
    "tpgmm_em",
    "tpgmm_m_step",
    "tpgmm_initialize",
    "frames_from_spec",
    "training_frames_from_spec",
    "CONTROLLERS",
    "MICResult",
    "minimal_intervention_rollout",
    "OnlineReproducer",
    "Reproduction",
    "gmr_per_step",
    "product_of_transformed_gaussians",
    "reproduce",
    "ConePose",
    "FrameTask",
    "frame_passing_distances",
    "lasa_frame_task",
    "moved_start_frames",
    "peg_transport_task",
]
