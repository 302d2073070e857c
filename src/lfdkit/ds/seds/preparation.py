"""What SEDS checks and prepares before it optimises: its hyper-parameters, and demonstrations
differentiated when they carry no velocities and shifted to a common end when they end apart."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.preprocessing import differentiate, shift_to_origin
from lfdkit.core.validation import check_array, check_positive
from lfdkit.ds.seds.restarts import check_eig_bounds, resolve_solver

__all__ = ["seds_hyperparameters", "prepare_demos", "check_int"]


def check_int(value: Any, name: str, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools refused), or ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def seds_hyperparameters(model: Any) -> dict[str, Any]:
    """The checked hyper-parameters of a :class:`~lfdkit.ds.seds.SEDS` (``ValueError`` naming a bad one)."""
    if model.n_components in ("bic", "rollout"):
        K = model.n_components
    elif isinstance(model.n_components, str):
        raise ValueError(f"n_components must be an integer >= 1, 'bic' or 'rollout', got {model.n_components!r}")
    else:
        K = check_int(model.n_components, "n_components", 1)
    kmax = check_int(model.max_components, "max_components", 1)
    if model.objective not in ("mse", "likelihood"):
        raise ValueError(f"objective must be 'mse' or 'likelihood', got {model.objective!r}")
    bounds = check_eig_bounds(model.eig_bounds)
    n_init = check_int(model.n_init, "n_init", 1)
    if model.solver not in ("auto", "lm", "ipopt", "trust-constr"):
        raise ValueError(f"solver must be 'auto', 'lm', 'ipopt' or 'trust-constr', got {model.solver!r}")
    max_iter = None if model.max_iter is None else check_int(model.max_iter, "max_iter", 1)
    if model.solver_options is not None and not isinstance(model.solver_options, dict):
        raise ValueError(f"solver_options must be a dict or None, got {type(model.solver_options).__name__}")
    if model.solver_options and {"max_iter", "maxiter"} & set(model.solver_options):
        raise ValueError("pass the iteration cap as SEDS(max_iter=...), not in solver_options")
    if isinstance(model.stability_rate, str):
        if model.stability_rate != "auto":
            raise ValueError(f"stability_rate must be a positive float or 'auto', got {model.stability_rate!r}")
        rate = "auto"
    else:
        rate = check_positive(model.stability_rate, "stability_rate")
    ridge = check_positive(model.ridge, "ridge", strict=False)
    tol = check_positive(model.attractor_tol, "attractor_tol")
    sw = model.speed_weighting
    if isinstance(sw, bool) or not isinstance(sw, (int, float, np.floating, np.integer)) or not 0.0 <= sw <= 1.0:
        raise ValueError(f"speed_weighting must be a number in [0, 1], got {sw!r}")
    if sw > 0 and resolve_solver(model.solver, model.objective, bounds or (None, None)) != "lm":
        raise ValueError(
            "speed_weighting > 0 needs the Levenberg-Marquardt solver (objective 'mse', no eig_bounds, "
            f"solver 'auto' or 'lm'), got objective={model.objective!r}, eig_bounds={model.eig_bounds}, "
            f"solver={model.solver!r}")
    return dict(K=K, kmax=kmax, bounds=bounds, n_init=n_init, max_iter=max_iter, rate=rate, ridge=ridge,
                tol=tol, sw=float(sw))


def prepare_demos(demos: DemoSet, attractor: Any, tol: float) -> tuple[DemoSet, np.ndarray, np.ndarray, bool, bool]:
    """Velocities, common end point and frame: ``(demos, attractor, offset, differentiated, shifted)``.

    ``attractor`` is where the training demonstrations end (their frame); ``offset``
    is added to it (and to the bounding box) to express the model in the data's frame.
    """
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    differentiated = not demos.has_velocities
    if differentiated:
        demos = differentiate(demos)
    D = demos.n_dims
    extent = float(np.max(np.ptp(demos.stacked("x"), axis=0))) or 1.0
    shifted = False
    if attractor is None and demos.meta.get("attractor") is None and demos.end_spread() > tol * extent:
        demos = shift_to_origin(demos)
        shifted = True
    offset = np.zeros(D)
    if attractor is None and demos.meta.get("origin_offsets") is not None:
        # trained on demonstrations shifted to end at the origin: the model is expressed
        # where the raw demonstrations end on average (a translation keeps stability)
        offset = np.mean(np.asarray(demos.meta["origin_offsets"], dtype=np.float64), axis=0)
    if attractor is None and demos.meta.get("attractor") is not None:
        attractor = demos.meta["attractor"]
    if attractor is None:
        return demos, demos.attractor(), offset, differentiated, shifted
    # explicit attractor (e.g. after drop_near_attractor cut some demos short):
    # at least one demonstration must reach it
    attractor = check_array(attractor, "attractor", shape=(D,))
    ends = np.array([d.x[-1] for d in demos])
    spread = float(np.min(np.linalg.norm(ends - attractor, axis=1)))
    if spread > tol * extent:
        raise ValueError(
            f"the demonstrations must reach the attractor: no end point is closer than {spread:.4g} to "
            f"{np.array2string(np.asarray(attractor), precision=4)} (tolerance {tol:g} x extent "
            f"{extent:.4g} = {tol * extent:.4g}); leave attractor=None to shift each demonstration to "
            "end at the origin (lfdkit.core.preprocessing.shift_to_origin)"
        )
    return demos, np.asarray(attractor, dtype=np.float64), offset, differentiated, shifted
