"""Model files of SEDS: the parameters and arrays written by ``save`` and re-checked on load."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_is_fitted, check_param
from lfdkit.ds.base import check_model_params
from lfdkit.ds.seds import model as _m
from lfdkit.ds.seds.preparation import seds_hyperparameters

__all__ = ["seds_to_dict", "seds_from_dict"]


def seds_to_dict(model: Any) -> tuple[dict, dict[str, np.ndarray]]:
    """The JSON parameters and arrays of a fitted :class:`~lfdkit.ds.seds.SEDS` (its ``to_dict``)."""
    check_is_fitted(model, "params_")
    rate = model.stability_rate
    params = {
        "n_components": model.n_components if model.n_components in ("bic", "rollout") else int(model.n_components),
        "max_components": int(model.max_components),
        "objective": model.objective,
        "eig_bounds": None if model.eig_bounds is None else [None if b is None else float(b) for b in model.eig_bounds],
        "n_init": int(model.n_init),
        "solver": model.solver,
        "max_iter": None if model.max_iter is None else int(model.max_iter),
        "stability_rate": rate if rate == "auto" else float(rate),
        "ridge": float(model.ridge),
        "speed_weighting": float(model.speed_weighting),
        "attractor_tol": float(model.attractor_tol),
        "n_components_": int(model.n_components_),
        "bic_scores": None if model.bic_scores_ is None else {str(k): float(v) for k, v in model.bic_scores_.items()},
        "rollout_scores": None if getattr(model, "rollout_scores_", None) is None
        else {str(k): float(v) for k, v in model.rollout_scores_.items()},
        "stability_rate_": float(model.stability_rate_),
        "cost": float(model.cost_),
        "converged": bool(model.converged_),
        "solver_status": str(model.solver_status_),
        "n_iter": int(model.n_iter_),
        "fit_time": float(model.fit_time_),
        "training_data": getattr(model, "training_data_", None),
    }
    p = model.params_
    arrays = {"priors": p.priors, "means": p.means, "covs": p.covs, "A": p.A, "b": p.b,
              "attractor": model.attractor_, "bbox": model.bbox_}
    return params, arrays


def seds_from_dict(cls: type, params: dict, arrays: dict[str, np.ndarray]) -> Any:
    """Rebuild a saved :class:`~lfdkit.ds.seds.SEDS` (its ``from_dict``; the checks are listed there)."""

    def n_components(v: Any) -> Any:
        if isinstance(v, str):
            return v
        return check_param({"n_components": v}, "n_components", "int", "SEDS")

    def stability_rate(v: Any) -> Any:
        if isinstance(v, str):
            return v
        return check_param({"stability_rate": v}, "stability_rate", "positive", "SEDS")

    def max_iter(v: Any) -> Any:
        return None if v is None else check_param({"max_iter": v}, "max_iter", "int", "SEDS")

    def eig_bounds(v: Any) -> Any:
        if v is None:
            return None
        if not isinstance(v, list) or len(v) != 2:
            raise ValueError(f"SEDS parameter 'eig_bounds' must be null or [lower, upper], got {v!r:.100}")
        return tuple(check_param({"eig_bounds": b}, "eig_bounds", "float_or_none", "SEDS") for b in v)

    def scores(key: str) -> Any:
        def check(v: Any) -> Any:
            if v is None:
                return None
            if not isinstance(v, dict):
                raise ValueError(f"SEDS parameter {key!r} must be null or an object, got {v!r:.100}")
            out = {}
            for k, score in v.items():
                if not (isinstance(k, str) and k.isdigit()) or isinstance(score, bool) \
                        or not isinstance(score, (int, float)):
                    raise ValueError(f"SEDS parameter {key!r} must map each K to a number, got {k!r:.20}: "
                                     f"{score!r:.40}")
                out[int(k)] = float(score)
            return out
        return check

    def training_data(v: Any) -> Any:
        if v is not None and not isinstance(v, dict):
            raise ValueError(f"SEDS parameter 'training_data' must be null or an object, got {v!r:.100}")
        return v

    spec = {
        "n_components": n_components, "max_components": "int", "objective": "str", "eig_bounds": eig_bounds,
        "n_init": "int", "solver": "str", "max_iter": max_iter, "stability_rate": stability_rate,
        "ridge": "nonnegative", "speed_weighting": "float", "attractor_tol": "positive",
        "n_components_": "int", "bic_scores": scores("bic_scores"), "stability_rate_": "positive",
        "cost": "float", "converged": "bool", "solver_status": "str", "n_iter": "int",
        "fit_time": "nonnegative", "training_data": training_data,
    }
    if isinstance(params, dict) and "rollout_scores" in params:  # absent from files of older versions
        spec["rollout_scores"] = scores("rollout_scores")
    p = check_model_params(params, spec, "SEDS")
    model = cls(**{k: p[k] for k in ("n_components", "max_components", "objective", "eig_bounds", "n_init",
                                    "solver", "max_iter", "stability_rate", "ridge", "speed_weighting",
                                    "attractor_tol")})
    seds_hyperparameters(model)
    if p["n_iter"] < 0:
        raise ValueError(f"SEDS parameter 'n_iter' must be >= 0, got {p['n_iter']}")
    model.params_, model.attractor_, model.bbox_ = _m.check_seds_arrays(arrays)
    K, D = model.params_.n_components, model.params_.n_dims
    if p["n_components_"] != K:
        raise ValueError(f"SEDS parameter 'n_components_' must be the number of priors {K}, got {p['n_components_']}")
    model._terms = _m.precompute(model.params_)
    model.n_dims_ = D
    model.n_components_ = K
    model.bic_scores_ = p["bic_scores"]
    model.rollout_scores_ = p.get("rollout_scores")
    model.stability_rate_ = p["stability_rate_"]
    model.cost_ = p["cost"]
    model.converged_ = p["converged"]
    model.solver_status_ = p["solver_status"]
    model.n_iter_ = p["n_iter"]
    model.fit_time_ = p["fit_time"]
    if p["training_data"] is not None:
        model.training_data_ = p["training_data"]
    return model
