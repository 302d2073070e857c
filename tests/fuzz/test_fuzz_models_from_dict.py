"""Property-based tests of ``from_dict`` of GMM, DMP, ClosedLoopDMP and TPGMM: the arrays and numeric
parameters of a real fitted model replaced by random ones (random shapes and dtypes, NaN/inf, huge and
tiny values, empty arrays, single entries set to NaN, inf, 0, a negative or an extreme value) either
rebuild a model whose query answers with finite values or ``ValueError``, or raise ``ValueError``;
never another exception type, never a hang.  Seeded, no example database, bounded examples.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import DMP, ClosedLoopDMP
from lfdkit.stats.gmm import GMM
from lfdkit.tpgmm import TPGMM
from fuzz_tools import ARRAY, FLOATS, SPECIAL, check_from_dict, fuzz_settings

FUZZ = fuzz_settings(50)


def _demos():
    t = np.linspace(0.0, 1.0, 40)
    return DemoSet(tuple(Demonstration(t=t, x=np.c_[np.sin(2 * t) + 0.02 * i, t**2 - 0.01 * i]) for i in range(3)))


def _tpgmm():
    rng = np.random.default_rng(3)
    t = np.tile(np.linspace(0.0, 1.0, 30), 3)
    X = np.empty((t.size, 2, 3))
    for p in range(2):
        X[:, p, 0] = t
        X[:, p, 1:] = np.c_[np.sin(3 * t), np.cos(2 * t)] + p + rng.normal(0, 0.05, (t.size, 2))
    return TPGMM(n_components=3, time_input=True, init="kbins", n_init=1, rng=0).fit_tensor(X)


def _gmm():
    X = np.random.default_rng(0).normal(size=(90, 2)) @ np.array([[1.0, 0.3], [0.0, 0.5]])
    return GMM(n_components=2, rng=0).fit(X)


def _query(model):
    """One ordinary query of a rebuilt model; returns its numeric output."""
    if isinstance(model, GMM):
        return model.score_samples(np.zeros((2, model.n_dims_)))
    if isinstance(model, DMP):
        return model.rollout(n_steps=20).x
    if isinstance(model, ClosedLoopDMP):
        return model.rollout(np.zeros(model.n_dims_), np.ones(model.n_dims_), n_steps=20).x
    p = model.params_
    from lfdkit.tpgmm.frames import FrameSet

    d = p.n_dims
    frames = FrameSet(np.broadcast_to(np.eye(d), (1, p.n_frames, d, d)).copy(), np.zeros((1, p.n_frames, d)))
    return model.reproduce(frames, t=np.linspace(0.0, 1.0, 5)).mean


@pytest.fixture(scope="module")
def fitted():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        models = {
            "GMM": _gmm(),
            "DMP": DMP(n_basis=8, stiffness=50.0).fit(_demos()),
            "ClosedLoopDMP": ClosedLoopDMP(n_hidden=3, stiffness=25.0, max_iter=3, rng=0).fit(_demos()),
            "TPGMM": _tpgmm(),
        }
    return {name: m.to_dict() for name, m in models.items()}, {name: type(m) for name, m in models.items()}


def _numeric_keys(params):
    return sorted(k for k, v in params.items() if isinstance(v, (int, float)) and not isinstance(v, bool))


@pytest.mark.parametrize("name", ["GMM", "DMP", "ClosedLoopDMP", "TPGMM"])
@FUZZ
@given(data=st.data())
def test_from_dict_with_a_replaced_array(fitted, name, data):
    dicts, classes = fitted
    params, arrays = dicts[name]
    key = data.draw(st.sampled_from(sorted(k for k, v in arrays.items() if v is not None)))
    arrays = dict(arrays)
    arrays[key] = data.draw(st.one_of(ARRAY, FLOATS))
    check_from_dict(classes[name].from_dict, dict(params), arrays, _query)


@pytest.mark.parametrize("name", ["GMM", "DMP", "ClosedLoopDMP", "TPGMM"])
@FUZZ
@given(data=st.data())
def test_from_dict_with_an_edited_entry_or_parameter(fitted, name, data):
    dicts, classes = fitted
    params, arrays = dicts[name]
    params, arrays = dict(params), {k: None if v is None else np.array(v, dtype=float) for k, v in arrays.items()}
    if data.draw(st.booleans()):
        key = data.draw(st.sampled_from(sorted(k for k, v in arrays.items() if v is not None and v.size)))
        a = arrays[key]
        idx = data.draw(st.integers(0, a.size - 1))
        how = data.draw(st.sampled_from(["set", "scale", "transpose"]))
        if how == "set":
            a.flat[idx] = data.draw(SPECIAL)
        elif how == "scale":
            with np.errstate(all="ignore"):
                arrays[key] = a * data.draw(SPECIAL)
        else:
            arrays[key] = np.ascontiguousarray(np.swapaxes(a, 0, -1)) if a.ndim > 1 else a[::-1].copy()
    else:
        keys = _numeric_keys(params)
        key = data.draw(st.sampled_from(keys))
        params[key] = data.draw(st.one_of(SPECIAL, st.integers(-3, 100), st.just(None)))
    check_from_dict(classes[name].from_dict, params, arrays, _query)
