"""The estimator contract held by every lfdkit model.

Every model follows the conventions of scikit-learn's estimators (Pedregosa et al. 2011):

* ``__init__`` takes keyword-only hyper-parameters and only stores them, under the same names;
* ``fit(demos, ...)`` takes a :class:`~lfdkit.core.demonstration.DemoSet` (goals, frames and
  objects as keywords with those names), learns, and returns ``self``;
* learned state ends in ``_`` (``attractor_``, ``gmm_``, ...); :func:`check_is_fitted` raises
  :class:`~lfdkit.core.validation.NotFittedError` before ``fit``;
* ``rollout(...)`` returns one :class:`~lfdkit.core.rollout.RolloutResult`;
* ``get_params`` / ``set_params`` / ``repr`` come from the signature of ``__init__``
  (:class:`Estimator`), so a model can be copied with ``type(m)(**m.get_params())``;
* ``to_dict`` / ``from_dict`` and ``@register_model`` make it loadable by :func:`lfdkit.load`.

One name per concept across all models: ``n_components`` (``"bic"`` with ``max_components``),
``n_init`` (random restarts), ``reg_covar`` (covariance regularisation, relative to the data's
scale), ``ridge`` (a ridge penalty), ``stability_rate`` (the guaranteed exponential decay rate
of a Lyapunov function), ``stiffness`` / ``damping`` (the DMP gains, ``K`` and ``D`` in the
equations), ``max_iter``, ``n_jobs``, ``rng``.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

__all__ = ["Estimator", "clone"]


class Estimator:
    """Base class: parameters are the keyword-only arguments of ``__init__``.

    Subclasses store every constructor argument as an attribute of the same name and do
    nothing else in ``__init__``.
    """

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        names = []
        for p in list(sig.parameters.values())[1:]:
            if p.kind is p.VAR_KEYWORD or p.kind is p.VAR_POSITIONAL:
                raise TypeError(f"{cls.__name__}.__init__ must not take *args or **kwargs")
            names.append(p.name)
        return names

    def get_params(self) -> dict[str, Any]:
        """The constructor arguments, by name (a new dict; values are not copied)."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> Estimator:
        """Set constructor arguments by name; unknown names raise ``ValueError``. Returns ``self``."""
        valid = set(self._param_names())
        unknown = sorted(set(params) - valid)
        if unknown:
            raise ValueError(f"{type(self).__name__} has no parameters {unknown}; valid: {sorted(valid)}")
        for name, value in params.items():
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        sig = inspect.signature(type(self).__init__)
        parts = []
        for name, value in self.get_params().items():
            default = sig.parameters[name].default
            if default is not inspect.Parameter.empty and _same(value, default):
                continue
            parts.append(f"{name}={_short_repr(value)}")
        return f"{type(self).__name__}({', '.join(parts)})"


def clone(model: Estimator) -> Estimator:
    """A new, unfitted model with the same constructor arguments."""
    return type(model)(**model.get_params())


def _same(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return False
    try:
        return bool(a == b) and type(a) is type(b)
    except (TypeError, ValueError):
        return False


def _short_repr(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"array(shape={value.shape})"
    if isinstance(value, np.random.Generator):
        return "Generator(...)"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
