"""SEDS model files re-checked on load (shapes, finiteness, priors on the simplex, SPD covariances,
every A_k + A_k^T negative definite and b_k = -A_k x*), ``check_stability`` counting non-finite
derivatives and refusing boxes whose states overflow, queries beyond float64's range raising
ValueError naming the row, and Ctrl-C during a fit surfacing as KeyboardInterrupt (the CLI: exit 130,
``interrupted``, no file left)."""

import os
import signal
import subprocess
import sys
import threading
import time
import timeit

import numpy as np
import pytest

import lfdkit
from lfdkit.core.serialization import ModelFileError
from lfdkit.datasets import load_lasa
from lfdkit.ds.seds import SEDS
from lfdkit.ds.seds import model as seds_model
from model_file_tools import rewrite
from model_file_tools import set_entry as _set


@pytest.fixture(scope="module")
def seds():
    return SEDS(n_components=2, progress=False, rng=0).fit(load_lasa("Angle").subsample(10))


@pytest.fixture(scope="module")
def seds_file(seds, tmp_path_factory):
    return seds.save(tmp_path_factory.mktemp("seds") / "seds.npz")


def _negative_prior(p):
    p[0], p[1] = -0.25, 1.25
    return p


def _asymmetric(c):
    c[0, 0, 1] += 0.1 * abs(c[0, 0, 0])
    return c


def _shifted_b(seds):
    # b_k = -A_k c for a point c away from the attractor: the local systems rest elsewhere
    return lambda b: -np.einsum("kij,j->ki", seds.params_.A, np.array([5.0, -3.0]))


@pytest.mark.parametrize("arrays, params, condition", [
    ({"A": lambda a: -a}, None, r"A_k \+ A_k\^T must be negative definite, got largest eigenvalue [0-9.e+]+ for k = 0"),
    ({"A": lambda a: a + 0.6 * np.abs(a).max() * np.eye(2)}, None, "A_k \\+ A_k\\^T must be negative definite"),
    ({"A": lambda a: a - a.transpose(0, 2, 1)}, None, "A_k \\+ A_k\\^T must be negative definite"),  # zero symmetric part
    ({"A": _set((1, 0, 1), np.nan)}, None, "A must be finite"),
    ({"A": _set((0, 0, 0), np.inf)}, None, "A must be finite"),
    ({"priors": _set(0, np.nan)}, None, "priors must be finite"),
    ({"priors": _negative_prior}, None, "priors must be >= 0"),
    ({"priors": lambda p: 2 * p}, None, "priors must sum to 1"),
    ({"attractor": _set(1, np.nan)}, None, "attractor must be finite"),
    ({"means": _set((0, 1), np.inf)}, None, "means must be finite"),
    ({"covs": lambda c: -c}, None, r"covs \(covariances S_k\)\[0\] must be symmetric positive definite"),
    ({"covs": _asymmetric}, None, r"covs \(covariances S_k\)\[0\] must be symmetric"),
    ({"covs": _set((1, 1, 1), np.nan)}, None, "covs .* must be finite"),
    ({"b": _set((0, 0), np.nan)}, None, "b must be finite"),
    ({"bbox": _set((0, 0), np.inf)}, None, "bbox must be finite"),
    ({"bbox": lambda b: b[::-1].copy()}, None, "bbox must hold the lower corner in row 0"),
    ({"means": lambda m: m[:, :1].copy()}, None, r"covs \(covariances S_k\) must have shape"),
    ({"A": lambda a: a[:1]}, None, r"A must have shape \(2, 2, 2\)"),
    ({"attractor": lambda x: x[:1]}, None, r"attractor must have shape \(2,\)"),
    ({"b": None}, None, "array 'b' is missing"),
    (None, {"n_components_": 3}, "'n_components_' must be the number of priors 2"),
    (None, {"stability_rate_": -0.1}, "'stability_rate_' must be > 0"),
    (None, {"ridge": float("nan")}, "'ridge' must be a finite number"),
    (None, {"objective": "bogus"}, "objective must be 'mse' or 'likelihood'"),
    (None, {"n_init": True}, "'n_init' must be an integer"),
    (None, {"eig_bounds": [1.0]}, "'eig_bounds' must be null or \\[lower, upper\\]"),
    (None, {"bic_scores": {"x": 1.0}}, "'bic_scores' must map each K to a number"),
    (None, {"bogus": 1}, r"parameters \['bogus'\] are unknown"),
    (None, {"cost": KeyError}, "parameter 'cost' is missing"),
])
def test_seds_load_rejects_a_tampered_file_naming_the_condition(seds_file, tmp_path, arrays, params, condition):
    lfdkit.load(rewrite(seds_file, tmp_path / "same.npz"))  # the rewrite itself keeps a loadable file
    bad = rewrite(seds_file, tmp_path / "bad.npz", arrays, params)
    with pytest.raises(ModelFileError, match=condition) as info:
        lfdkit.load(bad)
    assert str(bad) in str(info.value)  # names the file


def test_seds_load_rejects_b_that_moves_the_attractor(seds, seds_file, tmp_path):
    bad = rewrite(seds_file, tmp_path / "bad.npz", {"b": _shifted_b(seds)})
    with pytest.raises(ModelFileError, match=r"b_k = -A_k x\* must be 0 in the attractor's frame"):
        lfdkit.load(bad)
    # rounding-level offsets (b = -A x* computed in the data's frame) still load
    eps = np.finfo(float).eps
    tiny = rewrite(seds_file, tmp_path / "tiny.npz", {"b": lambda b: b + eps * np.abs(seds.attractor_).max()})
    lfdkit.load(tiny)


def test_seds_unstable_file_no_longer_loads_and_rolls_out_to_1e20(seds, seds_file, tmp_path):
    """A_k -> -A_k loaded and rolled out to ~7e20 with diverged=False; the load now refuses it."""
    x0 = seds.bbox_[0] + 0.1 * (seds.bbox_[1] - seds.bbox_[0])
    bad = rewrite(seds_file, tmp_path / "unstable.npz", {"A": lambda a: -a})
    with pytest.raises(ModelFileError, match="negative definite"):
        lfdkit.load(bad)
    good = lfdkit.load(seds_file)
    res = good.rollout(x0, dt=0.01, n_steps=3000)
    assert np.all(np.isfinite(res.x)) and not res.diverged.any()
    assert np.abs(res.x).max() < 10 * np.abs(seds.bbox_).max()


def test_seds_load_round_trip_keeps_the_model(seds, seds_file):
    m = lfdkit.load(seds_file)
    X = np.random.default_rng(0).uniform(seds.bbox_[0], seds.bbox_[1], (50, 2))
    np.testing.assert_array_equal(m.velocity(X), seds.velocity(X))
    assert m.n_components_ == 2 and m.stability_rate_ == seds.stability_rate_ and m.cost_ == seds.cost_
    np.testing.assert_array_equal(m.bbox_, seds.bbox_)


# ---------------------------------------------------------------------------- check_stability
def _broken(seds, **edits):
    p = seds.params_
    fields = {k: getattr(p, k) for k in ("priors", "means", "covs", "A", "b")}
    fields.update(edits)
    return seds._copy_with(seds_model.SEDSParams(**fields))


def test_check_stability_counts_nonfinite_derivatives_as_violations(seds):
    nan_model = _broken(seds, A=np.full_like(seds.params_.A, np.nan))
    rep = nan_model.check_stability(n_samples=500)
    assert rep["n_violations"] == 500 and rep["n_nonfinite"] == 500
    assert rep["worst"] == np.inf and np.isnan(rep["max_sym_eig"])
    ok = seds.check_stability(n_samples=2000)
    assert ok["n_violations"] == 0 and ok["n_nonfinite"] == 0 and ok["worst"] < 0 and ok["max_sym_eig"] < 0


def test_check_stability_refuses_a_box_whose_states_overflow(seds):
    with pytest.raises(ValueError, match="box is too large"):
        seds.check_stability(n_samples=100, box=[[-1e300, -1e300], [1e300, 1e300]])
    with pytest.raises(ValueError, match="box must be finite"):
        seds.check_stability(n_samples=100, box=[[-np.inf, 0.0], [1.0, 1.0]])
    # a far but representable box is checked: the model stays stable there
    rep = seds.check_stability(n_samples=200, box=[[1e149, 1e149], [1.1e149, 1.1e149]])
    assert rep["n_violations"] == 0 and rep["n_nonfinite"] == 0 and rep["worst"] < 0


# ---------------------------------------------------------------------------- queries
@pytest.mark.parametrize("query", ["velocity", "acceleration", "jerk", "snap", "activations"])
def test_queries_beyond_float64_raise_naming_the_row(seds, query):
    X = np.array([[-20.0, 10.0], [1e300, 1e300], [-30.0, 5.0]])
    with pytest.raises(ValueError, match=r"not finite at X\[1\] = \[1\.e\+300 1\.e\+300\]"):
        getattr(seds, query)(X)
    with pytest.raises(ValueError, match=r"not finite at X\[0\]"):
        getattr(seds, query)(np.array([1e300, 1e300]))
    with pytest.raises(ValueError, match="X must be finite"):
        getattr(seds, query)(np.array([np.nan, 0.0]))
    out = getattr(seds, query)(X[[0, 2]])
    assert np.all(np.isfinite(out))


def test_velocity_single_state_path_matches_the_checked_path(seds):
    rng = np.random.default_rng(1)
    X = np.vstack([rng.uniform(seds.bbox_[0], seds.bbox_[1], (20, 2)), [[1e100, -1e100], [1e140, 3.0]],
                   [seds.attractor_]])
    V = seds.velocity(X)
    assert np.all(np.isfinite(V))
    for x, v in zip(X, V):
        np.testing.assert_array_equal(seds.velocity(x), v)
    np.testing.assert_array_equal(seds.velocity(seds.attractor_), np.zeros(2))
    with pytest.raises(ValueError, match=r"X must have shape \(2,\) or \(n, 2\)"):
        seds.velocity(np.zeros(3))


def test_higher_derivatives_that_overflow_raise_naming_the_order(seds):
    fast = seds.scaled(1e80)  # snap ~ A^4 xi overflows where velocity, acceleration and jerk do not
    X = [[-20.0, 10.0], [-30.0, 5.0]]
    with pytest.raises(ValueError, match=r"the snap is not finite at X\[0\] = \[-20\.  10\.\]"):
        fast.snap(X)
    assert all(np.all(np.isfinite(d)) for d in fast.derivatives(X, order=3))


def test_rollout_from_beyond_float64_flags_the_start_as_diverged(seds):
    res = seds.rollout(np.array([[1e300, 1e300], [-20.0, 10.0]]), n_steps=20)
    assert res.diverged.tolist() == [True, False]
    assert np.all(np.isfinite(res.x))


def test_single_state_velocity_stays_fast(seds):
    x = np.array([-20.0, 10.0])
    seds.velocity(x)
    t = min(timeit.repeat(lambda: seds.velocity(x), number=2000, repeat=5)) / 2000
    assert t < 200e-6  # a few microseconds on a loaded 2-core machine; far below one control tick


# ---------------------------------------------------------------------------- Ctrl-C
def _interrupting(*args, **kwargs):
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:
        raise SystemError("CPUDispatcher(<function _mse_gn_pass>) returned a result with an exception set") from exc


def test_ctrl_c_inside_compiled_code_surfaces_as_keyboard_interrupt(monkeypatch):
    """numba reports a KeyboardInterrupt in a compiled kernel as SystemError; fit raises KeyboardInterrupt."""
    monkeypatch.setattr(SEDS, "_check_hyperparameters", _interrupting)
    with pytest.raises(KeyboardInterrupt):
        SEDS(n_components=2, progress=False).fit(load_lasa("Angle").subsample(10))


def test_an_interrupt_that_a_callback_swallows_is_delivered_again(monkeypatch):
    """numba drops a KeyboardInterrupt raised in its callbacks while it compiles; the fit still stops."""
    def swallow_then_work(*args, **kwargs):
        try:
            signal.raise_signal(signal.SIGINT)
            for _ in range(100):
                time.sleep(0.001)
        except KeyboardInterrupt:
            pass  # what a callback called from C does with it
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10:
            time.sleep(0.01)
        raise AssertionError("the interrupt was lost")

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT has a handler of the test runner")
    hook = sys.unraisablehook
    monkeypatch.setattr(SEDS, "_check_hyperparameters", swallow_then_work)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        SEDS(n_components=2, progress=False).fit(load_lasa("Angle").subsample(10))
    assert time.monotonic() - t0 < 2.0
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler and sys.unraisablehook is hook


def test_other_system_errors_of_fit_stay_system_errors(monkeypatch):
    def fail(*args, **kwargs):
        raise SystemError("something else")

    monkeypatch.setattr(SEDS, "_check_hyperparameters", fail)
    with pytest.raises(SystemError, match="something else"):
        SEDS(n_components=2, progress=False).fit(load_lasa("Angle").subsample(10))


def test_cli_reports_an_interrupt_wrapped_in_system_error_as_interrupted(monkeypatch, tmp_path, capsys):
    from lfdkit.cli import fit_seds
    from lfdkit.cli.main import main

    monkeypatch.setattr(fit_seds, "fit", _interrupting)
    out = tmp_path / "M.npz"
    assert main(["fit", "seds", "lasa:Angle", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err and "SystemError" not in err
    assert not out.exists() and os.listdir(tmp_path) == []


def _reader(stream, chunks):
    while True:
        b = os.read(stream.fileno(), 4096)
        if not b:
            return
        chunks.append(b)


@pytest.mark.parametrize("after", [0.3, 1.0])
def test_ctrl_c_during_a_seds_fit_exits_130_leaving_no_file(tmp_path, after):
    """A real ``lfdkit fit seds`` interrupted by SIGINT while its optimisation runs (compiled kernels)."""
    out = tmp_path / "M.npz"
    # ten restarts of K = 12 take many seconds even on a fast machine: the signal lands mid-optimisation
    cmd = [sys.executable, "-m", "lfdkit.cli.main", "fit", "seds", "lasa:Angle", "--components", "12",
           "--n-init", "10", "--max-iter", "500", "--out", str(out)]
    # a test run started in the background of a shell inherits SIGINT ignored; give the child the
    # default disposition, as an interactive terminal does, so that Python installs its Ctrl-C handler
    p = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={**os.environ, "MPLBACKEND": "Agg"},
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    chunks = []
    reader = threading.Thread(target=_reader, args=(p.stderr, chunks), daemon=True)
    reader.start()
    t0 = time.monotonic()
    while b"SEDS K=12 runs" not in b"".join(chunks) and p.poll() is None and time.monotonic() - t0 < 60:
        time.sleep(0.05)  # the optimisation has started
    time.sleep(after)
    assert p.poll() is None, b"".join(chunks).decode()
    t_sig = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        raise
    stopped = time.monotonic() - t_sig
    reader.join(5)
    err = b"".join(chunks).decode()
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1].strip().endswith("interrupted"), err
    assert "Traceback" not in err and "Error" not in err, err
    assert stopped < 3.0  # typically 0.2-0.7 s; the margin is for a loaded machine
    assert not out.exists() and os.listdir(tmp_path) == []  # no model, no temporary file
