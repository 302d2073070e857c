"""Model files of LPV-DS, CLF-DM, GMR-DS and the quaternion DS re-checked on load (shapes, finiteness,
priors on the simplex, SPD covariances and each class's stability property), ``check_stability``
counting non-finite derivatives and refusing boxes whose states overflow, and velocity queries beyond
float64's range raising ValueError naming the row."""

import warnings

import numpy as np
import pytest

import lfdkit
from lfdkit.core.demonstration import DemoSet
from lfdkit.core.serialization import ModelFileError, save_model
from lfdkit.ds import GMRDS
from lfdkit.ds.clfdm import CLFDM
from lfdkit.ds.lpvds import LPVDS
from lfdkit.ds.orientation import QuaternionDS, generate_orientation_demos
from lfdkit.ds.orientation_demos import orientation_demoset
from lfdkit.stats import quaternion as quat
from model_file_tools import rewrite
from model_file_tools import set_entry as _set


def _position_demos():
    t = np.linspace(0.0, 1.0, 80)
    xs = [np.c_[(2.0 + 0.2 * i) * np.cos(2.0 * t) * (1 - t) ** 2, (1.0 - 0.1 * i) * np.sin(3.0 * t) * (1 - t) ** 2]
          for i in range(3)]
    return DemoSet.from_arrays(xs, dt=t[1], velocities=[np.gradient(x, t[1], axis=0) for x in xs])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds_loads")
    demos = _position_demos()
    rng = np.random.default_rng(0)
    q_att = quat.random_quaternions(1, rng)[0]
    starts = quat.exp_coords(q_att, rng.uniform(-1, 1, (3, 3)) * 0.6)
    A_true = -0.08 * np.eye(3) + 0.04 * np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    qdemos = orientation_demoset(generate_orientation_demos(A_true, q_att, starts, 60), 0.02)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        models = {
            "pqlf": LPVDS(n_components=3, rng=0).fit(demos),
            "qlf": LPVDS(n_components=3, lyapunov="qlf", rng=0).fit(demos),
            "clfdm": CLFDM(n_components=3, n_terms=2, n_init=1, max_iter=50, rng=0).fit(demos),
            "gmr": GMRDS(n_components=3, rng=0).fit(demos),
            "quat": QuaternionDS(n_components=2, rng=0).fit(qdemos),
        }
    return {name: (m, save_model(m, root / f"{name}.npz")) for name, m in models.items()}


def _load_fails(src, tmp_path, match, **edits):
    bad = rewrite(src, tmp_path / "bad.npz", **edits)
    with pytest.raises(ModelFileError, match=match) as info:
        lfdkit.load(bad)
    assert "bad.npz" in str(info.value)


@pytest.mark.parametrize("name", ["pqlf", "qlf", "clfdm", "gmr", "quat"])
def test_an_untouched_file_loads_and_answers_alike(files, name, tmp_path):
    model, path = files[name]
    same = lfdkit.load(rewrite(path, tmp_path / "same.npz"))
    if name == "quat":
        Q = quat.random_quaternions(5, np.random.default_rng(1))
        assert np.allclose(same.angular_velocity(Q), model.angular_velocity(Q))
    else:
        X = np.random.default_rng(1).normal(size=(5, 2))
        assert np.allclose(same.velocity(X), model.velocity(X))


@pytest.mark.parametrize("name", ["pqlf", "qlf"])
def test_lpvds_file_with_unstable_local_systems_is_refused(files, name, tmp_path):
    _load_fails(files[name][1], tmp_path, r"Lyapunov condition broken: A_k\^T P \+ P A_k must be negative definite",
                arrays={"A": lambda a: -a})


def test_lpvds_file_with_a_non_spd_p_is_refused(files, tmp_path):
    _load_fails(files["pqlf"][1], tmp_path, r"P \(Lyapunov matrix\) must be symmetric positive definite",
                arrays={"P": lambda a: -a})


def test_clfdm_file_with_an_indefinite_lyapunov_function_is_refused(files, tmp_path):
    src = files["clfdm"][1]
    _load_fails(src, tmp_path, r"P0 \(Lyapunov function: P0 > 0\) must be symmetric positive definite",
                arrays={"P0": lambda a: -a})
    _load_fails(src, tmp_path, r"P\[0\] \(Lyapunov function: asymmetric term weight\) must be positive semidefinite",
                arrays={"P": lambda a: a - 2 * np.abs(a).max() * np.eye(2)})
    _load_fails(src, tmp_path, "scale must be > 0", arrays={"scale": lambda a: -a})


def test_quaternion_ds_file_breaking_the_contraction_is_refused(files, tmp_path):
    _load_fails(files["quat"][1], tmp_path, r"stability condition broken: \(I \+ A_k\)\^T P \(I \+ A_k\) <= \(1 - r\) P",
                arrays={"A": lambda a: -3.0 * a})
    _load_fails(files["quat"][1], tmp_path, "q_att must hold unit quaternions", arrays={"q_att": lambda a: 2 * a})


@pytest.mark.parametrize("name", ["pqlf", "clfdm", "gmr", "quat"])
def test_nan_negative_prior_and_non_spd_covariance_are_refused(files, name, tmp_path):
    src = files[name][1]
    _load_fails(src, tmp_path, "A must be finite|means must be finite",
                arrays={"A" if name in ("pqlf", "quat") else "means": _set((0, 0, 0) if name in ("pqlf", "quat")
                                                                          else (0, 0), np.nan)})
    _load_fails(src, tmp_path, "attractor must be finite|q_att must be finite",
                arrays={"q_att" if name == "quat" else "attractor": _set(0, np.nan)})
    _load_fails(src, tmp_path, r"priors must be >= 0", arrays={"priors": lambda p: p * np.r_[-1.0, np.ones(len(p) - 1)]})
    _load_fails(src, tmp_path, "priors must sum to 1", arrays={"priors": lambda p: 2 * p})
    _load_fails(src, tmp_path, r"covs\[0\] must be symmetric positive definite", arrays={"covs": _set(0, -np.eye(
        files[name][0].gmm_.covs.shape[-1] if name == "quat" else np.load(src)["covs"].shape[-1]))})


def test_unknown_or_mistyped_parameters_are_refused(files, tmp_path):
    _load_fails(files["pqlf"][1], tmp_path, r"parameters \['bogus'\] are unknown", params={"bogus": 1})
    _load_fails(files["clfdm"][1], tmp_path, "parameter 'n_terms' must be an integer", params={"n_terms": "2"})
    _load_fails(files["gmr"][1], tmp_path, "parameter 'n_dims' must be an integer", params={"n_dims": 2.5})
    _load_fails(files["quat"][1], tmp_path, "stability_rate in \\(0, 1\\)", params={"stability_rate": 1.5})


def test_check_stability_counts_nan_derivatives_as_violations(files):
    model = files["pqlf"][0]
    ok = model.check_stability(2000)
    assert ok["n_violations"] == 0 and ok["worst"] < 0 and ok["n_nonfinite"] == 0
    broken = LPVDS.from_dict(*model.to_dict())
    broken.A_ = np.full_like(model.A_, np.nan)
    res = broken.check_stability(2000)
    assert res["n_violations"] == 2000 and res["n_nonfinite"] == 2000 and res["worst"] == np.inf


@pytest.mark.parametrize("name", ["pqlf", "qlf", "clfdm", "gmr"])
def test_check_stability_refuses_a_box_whose_states_overflow(files, name):
    model = files[name][0]
    with pytest.raises(ValueError, match="box is too large"):
        model.check_stability(100, box=[[-1e300, -1e300], [1e300, 1e300]])
    res = model.check_stability(1000)
    assert res["n_samples"] == 1000 and res["n_nonfinite"] == 0
    if name != "gmr":  # GMR-DS has no stability guarantee
        assert res["n_violations"] == 0 and res["worst"] < 0


@pytest.mark.parametrize("name", ["pqlf", "clfdm", "gmr"])
def test_velocity_beyond_float64_range_names_the_row(files, name):
    model = files[name][0]
    X = np.array([[0.1, 0.2], [1e300, 1e300]])
    with np.errstate(all="ignore"):
        finite = np.all(np.isfinite(model._velocity(X)))
    if finite:  # an LPV-DS stays finite there: nothing to refuse
        assert np.all(np.isfinite(model.velocity(X)))
        X = np.array([[0.1, 0.2], [1.5e308, 1.5e308]])
    with pytest.raises(ValueError, match=r"the velocity is not finite at X\[1\]"):
        with np.errstate(all="ignore"):
            model.velocity(X)
    with pytest.raises(ValueError, match=r"the velocity is not finite at X\[0\]"):
        with np.errstate(all="ignore"):
            model.velocity(X[1])
    assert np.all(np.isfinite(model.velocity(X[:1])))
