"""Property-based tests of the queries of GMM, GMR, DMP, ClosedLoopDMP, TP-GMM and the shared
integrator: random inputs (shapes, NaN/inf, huge and tiny values, empty arrays, random step sizes
and horizons) give a finite result or ``ValueError``; never another exception type, never a hang
(rollouts are bounded by their memory cap).  Seeded, no example database, bounded examples.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.rollout import rollout
from lfdkit.dmp import DMP, ClosedLoopDMP
from lfdkit.stats.gmm import GMM
from lfdkit.stats.gmr import gmr, gmr_mean, precompute_gmr, responsibilities
from lfdkit.tpgmm import TPGMM
from lfdkit.tpgmm.frames import FrameSet
from fuzz_tools import fuzz_settings

FUZZ = fuzz_settings(40)

VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, 1e-300, -1e-300, 1e300, -1e300, 1e154, 5e-324]),
    st.floats(-10, 10),
)


def arrays(min_dims=0, max_dims=3):
    return hnp.arrays("<f8", hnp.array_shapes(min_dims=min_dims, max_dims=max_dims, min_side=0, max_side=4),
                      elements=VALUES)


def states(d):
    """Mostly well-shaped (n, D) or (D,) states with random values; sometimes any array."""
    return st.one_of(
        hnp.arrays("<f8", st.tuples(st.integers(1, 3), st.just(d)), elements=VALUES),
        hnp.arrays("<f8", st.just((d,)), elements=VALUES),
        hnp.arrays("<f8", st.tuples(st.integers(1, 3), st.just(d)), elements=st.floats(-5, 5)),
        arrays(),
    )


STEP = st.one_of(st.none(), st.floats(1e-4, 0.5), st.sampled_from([0.0, -0.1, np.nan, np.inf, 1e-300, 1e300, 1e-9]))
N_STEPS = st.one_of(st.none(), st.integers(-2, 60), st.sampled_from([10**12, 2**63 - 1]))


def _demos():
    t = np.linspace(0.0, 1.0, 40)
    return DemoSet(tuple(Demonstration(t=t, x=np.c_[np.sin(2 * t) + 0.02 * i, t**2 - 0.01 * i]) for i in range(3)))


@pytest.fixture(scope="module")
def models():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        X = np.random.default_rng(0).normal(size=(90, 3))
        gmm = GMM(n_components=2, rng=0).fit(X)
        rng = np.random.default_rng(3)
        t = np.tile(np.linspace(0.0, 1.0, 30), 3)
        T = np.empty((t.size, 2, 3))
        for p in range(2):
            T[:, p, 0] = t
            T[:, p, 1:] = np.c_[np.sin(3 * t), np.cos(2 * t)] + p + rng.normal(0, 0.05, (t.size, 2))
        return {
            "gmm": gmm,
            "dmp": DMP(n_basis=8, stiffness=50.0).fit(_demos()),
            "cl": ClosedLoopDMP(n_hidden=3, stiffness=25.0, max_iter=3, rng=0).fit(_demos()),
            "tp": TPGMM(n_components=3, time_input=True, init="kbins", n_init=1, rng=0).fit_tensor(T),
        }


def _finite_or_value_error(call):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call()
    except ValueError:
        return
    outs = out if isinstance(out, tuple) else (out,)
    for o in outs:
        assert np.all(np.isfinite(getattr(o, "x", o)))


@FUZZ
@given(X=states(3), method=st.sampled_from(["score_samples", "predict_proba", "predict", "score", "bic"]))
def test_gmm_queries(models, X, method):
    _finite_or_value_error(lambda: getattr(models["gmm"], method)(X))


@FUZZ
@given(X=states(2), which=st.sampled_from(["gmr", "gmr_mean", "responsibilities", "raw"]))
def test_gmr_queries(models, X, which):
    p = models["gmm"].params_
    pre = precompute_gmr(p, [0, 1], [2])
    call = {
        "gmr": lambda: gmr(pre, X),
        "gmr_mean": lambda: gmr_mean(pre, X),
        "responsibilities": lambda: responsibilities(pre, X),
        "raw": lambda: gmr(p, X, [0, 1], [2], covariance="mixture"),
    }[which]
    _finite_or_value_error(call)


@FUZZ
@given(x0=st.one_of(st.none(), states(2)), goal=st.one_of(st.none(), states(2)), dt=STEP, n_steps=N_STEPS,
       tau=st.one_of(st.none(), st.floats(1e-2, 10), st.sampled_from([0.0, np.nan, 1e300, 1e-300])))
def test_dmp_rollout(models, x0, goal, dt, n_steps, tau):
    _finite_or_value_error(lambda: models["dmp"].rollout(x0=x0, goal=goal, dt=dt, n_steps=n_steps, tau=tau))


@FUZZ
@given(x0=states(2), goal=states(2), dt=STEP, n_steps=N_STEPS,
       duration=st.one_of(st.none(), st.floats(1e-2, 5), st.sampled_from([0.0, np.inf, 1e300])))
def test_closed_loop_dmp_rollout(models, x0, goal, dt, n_steps, duration):
    _finite_or_value_error(lambda: models["cl"].rollout(x0, goal, dt=dt, n_steps=n_steps, duration=duration))


@FUZZ
@given(x0=states(2), dt=STEP.filter(lambda v: v is not None), n_steps=N_STEPS.filter(lambda v: v is not None),
       order=st.sampled_from([1, 2]), method=st.sampled_from(["euler", "rk4"]), gain=VALUES)
def test_core_rollout(x0, dt, n_steps, order, method, gain):
    f = (lambda x, t: -gain * x) if order == 1 else (lambda x, v, t: -gain * x - v)
    _finite_or_value_error(lambda: rollout(f, x0, dt, n_steps, order=order, method=method))


@FUZZ
@given(A=hnp.arrays("<f8", st.just((1, 2, 3, 3)), elements=st.one_of(st.floats(-3, 3), VALUES)),
       b=hnp.arrays("<f8", st.just((1, 2, 3)), elements=VALUES),
       t=st.one_of(st.none(), arrays(1, 1), hnp.arrays("<f8", st.integers(1, 5), elements=st.floats(0, 1))))
def test_tpgmm_reproduce(models, A, b, t):
    def call():
        frames = FrameSet(A, b)
        return models["tp"].reproduce(frames, t=t).mean

    _finite_or_value_error(call)
