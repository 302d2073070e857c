"""Property-based tests of the first-order DS models (LPV-DS, CLF-DM, GMR-DS) and the quaternion DS:
``from_dict`` with the arrays and parameters of a real fitted model replaced by random ones (random
shapes and dtypes, NaN/inf, huge and tiny values, empty arrays, single entries edited) either rebuilds
a model whose queries answer with finite values or raises ``ValueError``; ``velocity``, ``rollout`` and
``check_stability`` with random inputs give a finite result (a rollout freezes and flags a diverged
start) or raise ``ValueError``; never another exception type, never a hang.  Seeded, no example
database, bounded examples.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fuzz_tools import ARRAY, FLOATS, SPECIAL, check_rollout_and_stability, fuzz_settings, spiral_demos
from lfdkit.ds import GMRDS
from lfdkit.ds.clfdm import CLFDM
from lfdkit.ds.lpvds import LPVDS
from lfdkit.ds.orientation import QuaternionDS, generate_orientation_demos
from lfdkit.ds.orientation_demos import orientation_demoset
from lfdkit.stats import quaternion as quat

FUZZ = fuzz_settings(20)
NAMES = ["LPVDS", "LPVDS-poly", "CLFDM", "GMRDS", "QuaternionDS"]


def _qdemos():
    rng = np.random.default_rng(0)
    q_att = quat.random_quaternions(1, rng)[0]
    starts = quat.exp_coords(q_att, rng.uniform(-1, 1, (3, 3)) * 0.6)
    A = -0.08 * np.eye(3) + 0.04 * np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    return orientation_demoset(generate_orientation_demos(A, q_att, starts, 40), 0.02)


@pytest.fixture(scope="module")
def fitted():
    demos = spiral_demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        models = {
            "LPVDS": LPVDS(n_components=3, rng=0).fit(demos),
            "LPVDS-poly": LPVDS(n_components=3, lyapunov="poly", poly_grid=0, rng=0).fit(demos),
            "CLFDM": CLFDM(n_components=3, n_terms=2, n_init=1, max_iter=30, rng=0).fit(demos),
            "GMRDS": GMRDS(n_components=3, rng=0).fit(demos),
            "QuaternionDS": QuaternionDS(n_components=2, rng=0).fit(_qdemos()),
        }
    return models, {name: m.to_dict() for name, m in models.items()}


def _query(model):
    """One ordinary query of a rebuilt model; returns its numeric output."""
    if isinstance(model, QuaternionDS):
        return model.angular_velocity(model.q_att_[None] * 0.0 + np.array([1.0, 0.0, 0.0, 0.0]))
    X = np.array([[0.5, 0.2], [-1.0, 0.3]])
    return np.concatenate([model.velocity(X).ravel(), model.rollout(X, dt=0.05, n_steps=20).x.ravel()])


def _check(cls, params, arrays):
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            model = cls.from_dict(params, arrays)
    except ValueError:
        return
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            out = _query(model)
    except ValueError:
        return
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("name", NAMES)
@FUZZ
@given(data=st.data())
def test_from_dict_with_a_replaced_array(fitted, name, data):
    models, dicts = fitted
    params, arrays = dicts[name]
    key = data.draw(st.sampled_from(sorted(arrays)))
    arrays = dict(arrays)
    arrays[key] = data.draw(st.one_of(ARRAY, FLOATS))
    _check(type(models[name]), dict(params), arrays)


@pytest.mark.parametrize("name", NAMES)
@FUZZ
@given(data=st.data())
def test_from_dict_with_an_edited_entry_or_parameter(fitted, name, data):
    models, dicts = fitted
    params, arrays = dicts[name]
    params, arrays = dict(params), {k: np.array(v, dtype=float) for k, v in arrays.items()}
    if data.draw(st.booleans()):
        key = data.draw(st.sampled_from(sorted(k for k, v in arrays.items() if v.size)))
        a = arrays[key]
        idx = data.draw(st.integers(0, a.size - 1))
        how = data.draw(st.sampled_from(["set", "scale", "transpose", "drop"]))
        if how == "set":
            a.flat[idx] = data.draw(SPECIAL)
        elif how == "scale":
            factor = data.draw(SPECIAL)
            with np.errstate(all="ignore"):
                arrays[key] = a * factor
        elif how == "transpose":
            arrays[key] = np.ascontiguousarray(np.swapaxes(a, 0, -1)) if a.ndim > 1 else a[::-1].copy()
        else:
            del arrays[key]
    else:
        key = data.draw(st.sampled_from(sorted(params)))
        params[key] = data.draw(st.one_of(SPECIAL, st.integers(-3, 100), st.just(None), st.just("auto"),
                                          st.booleans(), st.text(max_size=3)))
    _check(type(models[name]), params, arrays)


STATES = st.one_of(
    hnp.arrays("<f8", st.sampled_from([(2,), (1, 2), (3, 2), (0, 2), (2, 3), (3,), ()]),
               elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
    hnp.arrays("<f8", st.sampled_from([(2,), (4, 2)]), elements=st.floats(-1e6, 1e6)),
)


@pytest.mark.parametrize("name", ["LPVDS", "LPVDS-poly", "CLFDM", "GMRDS"])
@FUZZ
@given(X=STATES, n_steps=st.integers(-1, 30), dt=st.sampled_from([0.05, 1e-3, 0.0, -1.0, np.nan, 10.0]))
def test_velocity_rollout_and_stability_check_with_random_inputs(fitted, name, X, n_steps, dt):
    model = fitted[0][name]
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            assert np.all(np.isfinite(model.velocity(X)))
        except ValueError:
            pass
    check_rollout_and_stability(model, X, dt, n_steps)


@FUZZ
@given(Q=hnp.arrays("<f8", st.sampled_from([(4,), (3, 4), (0, 4), (2, 3)]),
                    elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
       n_steps=st.integers(-1, 30), normalise=st.booleans())
def test_quaternion_ds_queries_with_random_inputs(fitted, Q, n_steps, normalise):
    model = fitted[0]["QuaternionDS"]
    if normalise:
        with np.errstate(all="ignore"):
            Q = Q / np.linalg.norm(Q, axis=-1, keepdims=True)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            assert np.all(np.isfinite(model.angular_velocity(Q)))
        except ValueError:
            pass
        try:
            res = model.rollout(Q, n_steps=n_steps)
        except ValueError:
            pass
        else:
            assert np.all(np.isfinite(res.x))
