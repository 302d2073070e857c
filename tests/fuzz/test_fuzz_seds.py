"""Property-based tests of SEDS: ``from_dict`` with the arrays and parameters of a real fitted model
replaced by random ones (random shapes and dtypes, NaN/inf, huge and tiny values, empty arrays,
single entries edited, whole arrays scaled or negated) either rebuilds a model whose queries answer
with finite values or raises ``ValueError``; ``velocity``, ``derivatives``, ``activations``,
``rollout`` and ``check_stability`` with random inputs give a finite result (a rollout freezes and
flags a diverged start) or raise ``ValueError``; never another exception type, never a hang.
Seeded, no example database, bounded examples.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fuzz_tools import ARRAY, FLOATS, SPECIAL, check_rollout_and_stability, fuzz_settings, spiral_demos
from lfdkit.ds.seds import SEDS

FUZZ = fuzz_settings(60)


@pytest.fixture(scope="module")
def fitted():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = SEDS(n_components=2, progress=False, rng=0).fit(spiral_demos())
    return model, model.to_dict()


def _query(model):
    """Ordinary queries of a rebuilt model; returns their numeric outputs."""
    X = np.array([[0.5, 0.2], [-1.0, 0.3]])
    res = model.rollout(X, dt=0.05, n_steps=20)
    assert not res.diverged.any()
    return np.concatenate([model.velocity(X).ravel(), model.velocity(X[0]), res.x.ravel(),
                           np.ravel(model.derivatives(X, order=4))])


def _check(params, arrays):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = SEDS.from_dict(params, arrays)
    except ValueError:
        return
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = _query(model)
    except ValueError:
        return
    assert np.all(np.isfinite(out))
    # a model that loads keeps the SEDS promise
    A = model.params_.A
    assert np.linalg.eigvalsh(A + A.transpose(0, 2, 1)).max() < 0


@FUZZ
@given(data=st.data())
def test_from_dict_with_a_replaced_array(fitted, data):
    params, arrays = fitted[1]
    key = data.draw(st.sampled_from(sorted(arrays)))
    arrays = dict(arrays)
    arrays[key] = data.draw(st.one_of(ARRAY, FLOATS))
    _check(dict(params), arrays)


@FUZZ
@given(data=st.data())
def test_from_dict_with_an_edited_entry_or_parameter(fitted, data):
    params, arrays = fitted[1]
    params, arrays = dict(params), {k: np.array(v, dtype=float) for k, v in arrays.items()}
    if data.draw(st.booleans()):
        key = data.draw(st.sampled_from(sorted(k for k, v in arrays.items() if v.size)))
        a = arrays[key]
        idx = data.draw(st.integers(0, a.size - 1))
        how = data.draw(st.sampled_from(["set", "scale", "transpose", "negate", "drop"]))
        if how == "set":
            a.flat[idx] = data.draw(SPECIAL)
        elif how == "scale":
            with np.errstate(all="ignore"):
                arrays[key] = a * data.draw(SPECIAL)
        elif how == "transpose":
            arrays[key] = np.ascontiguousarray(np.swapaxes(a, 0, -1)) if a.ndim > 1 else a[::-1].copy()
        elif how == "negate":
            arrays[key] = -a
        else:
            del arrays[key]
    else:
        key = data.draw(st.sampled_from(sorted(params)))
        params[key] = data.draw(st.one_of(SPECIAL, st.integers(-3, 100), st.just(None), st.just("auto"),
                                          st.just("bic"), st.booleans(), st.text(max_size=3),
                                          st.lists(st.one_of(st.none(), st.floats()), max_size=3),
                                          st.dictionaries(st.text(max_size=2), st.floats(), max_size=2)))
    _check(params, arrays)


STATES = st.one_of(
    hnp.arrays("<f8", st.sampled_from([(2,), (1, 2), (3, 2), (0, 2), (2, 3), (3,), ()]),
               elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
    hnp.arrays("<f8", st.sampled_from([(2,), (4, 2)]), elements=st.floats(-1e6, 1e6)),
    hnp.arrays("<f8", st.sampled_from([(2,), (3, 2)]), elements=st.sampled_from([1e300, -1e155, 1e154, 1e-300, 0.0])),
)


@FUZZ
@given(X=STATES, order=st.sampled_from([1, 2, 3, 4, 0, 5, True]))
def test_queries_with_random_inputs(fitted, X, order):
    model = fitted[0]
    for query in (model.velocity, model.activations, lambda x: model.derivatives(x, order)):
        try:
            out = query(X)
        except ValueError:
            continue
        assert np.all(np.isfinite(out))


@FUZZ
@given(X=STATES, n_steps=st.integers(-1, 30), dt=st.sampled_from([0.05, 1e-3, 0.0, -1.0, np.nan, 10.0, 1e300]))
def test_rollout_and_stability_check_with_random_inputs(fitted, X, n_steps, dt):
    check_rollout_and_stability(fitted[0], X, dt, n_steps)
