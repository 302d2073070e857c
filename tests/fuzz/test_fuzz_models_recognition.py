"""Property-based tests of OnlineRecognizer.recognize (both rules): random observations (shapes,
NaN/inf, huge and tiny values), sampling periods and start velocities give a result with finite
path errors or ``ValueError``; never another exception type, never a hang.  Seeded, no example
database, bounded examples."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import ClosedLoopDMP
from lfdkit.recognition import OnlineRecognizer
from fuzz_tools import fuzz_settings

FUZZ = fuzz_settings(30)
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.floats(-2, 2),
                   st.sampled_from([0.0, 1e300, -1e300, 1e154, 1e-300]))


def _demos(side):
    t = np.linspace(0, 1.0, 41)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    x = np.array([1.0, 0.0])[None] * (1 - s[:, None]) + np.c_[np.zeros_like(s), side * 0.4 * np.sin(np.pi * s)]
    return DemoSet((Demonstration(t=t, x=x),), dt=0.025)


@pytest.fixture(scope="module")
def recognizers():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lib = {name: ClosedLoopDMP(n_hidden=3, stiffness=25.0, cutoff_hz=None, max_iter=5, rng=0).fit(_demos(side))
               for name, side in (("up", 1.0), ("down", -1.0))}
    objects = {"origin": np.zeros(2), "far": np.array([0.0, 1.5])}
    return (OnlineRecognizer(library=lib, objects=objects).fit(),
            OnlineRecognizer(library=lib, objects=objects, predictive=4, sigma=0.05).fit())


@FUZZ
@given(observed=st.one_of(hnp.arrays("<f8", st.tuples(st.integers(0, 10), st.just(2)), elements=VALUES),
                          hnp.arrays("<f8", st.tuples(st.integers(2, 10), st.just(2)), elements=st.floats(-2, 2)),
                          hnp.arrays("<f8", hnp.array_shapes(min_dims=0, max_dims=3, max_side=4), elements=VALUES)),
       dt=st.one_of(st.floats(1e-3, 0.2), st.sampled_from([0.0, -1.0, np.nan, np.inf, 1e-300, 1e300])),
       xdot0=st.one_of(st.none(), hnp.arrays("<f8", st.sampled_from([(2,), (3,), (1, 2)]), elements=VALUES)),
       predictive=st.booleans())
def test_recognize(recognizers, observed, dt, xdot0, predictive):
    rec = recognizers[int(predictive)]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = rec.recognize(observed, dt, xdot0=xdot0)
    except ValueError:
        return
    assert np.isfinite(res.errors).all() and res.action in rec.library_
