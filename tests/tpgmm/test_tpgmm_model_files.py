"""A TP-GMM file re-checked on load: priors on the simplex, every per-frame covariance symmetric
positive definite, finite means and frames; a tampered file (checksum recomputed) raises
ModelFileError naming the condition."""


import numpy as np
import pytest

import lfdkit
from lfdkit.core.serialization import ModelFileError
from lfdkit.tpgmm import TPGMM
from model_file_tools import rewrite
from model_file_tools import set_entry as _set


@pytest.fixture(scope="module")
def tp_file(tmp_path_factory):
    rng = np.random.default_rng(3)
    X = np.concatenate([rng.normal(c, 0.3, (60, 2, 2)) for c in (0.0, 2.0)])  # N x P x D
    model = TPGMM(n_components=2, time_input=False, init="kmeans", n_init=1, rng=0).fit_tensor(X)
    return model.save(tmp_path_factory.mktemp("tp") / "tp.npz")


@pytest.mark.parametrize("arrays, condition", [
    ({"covs": _set((1, 0), np.diag([1.0, -1.0]))}, r"covs \(per-frame covariances\)\[1, 0\] must be symmetric positive"),
    ({"covs": _set((0, 1, 0, 1), 3.0)}, r"covs \(per-frame covariances\)\[0, 1\] must be symmetric"),
    ({"covs": _set((1, 1), np.zeros((2, 2)))}, r"\[1, 1\] must be symmetric positive definite"),
    ({"priors": _set(0, np.nan)}, "priors must be finite"),
    ({"priors": lambda p: np.array([1.2, -0.2])}, r"priors must be >= 0"),
    ({"priors": lambda p: p * 0.5}, "priors must sum to 1"),
    ({"means": _set((0, 0, 0), np.inf)}, "means must be finite"),
    ({"covs": lambda c: c[:, :, :1]}, r"covs \(per-frame covariances\) must have shape"),
    ({"reg": _set(0, np.nan)}, "reg must be finite"),
])
def test_tpgmm_load_rejects_a_tampered_file_naming_the_condition(tp_file, tmp_path, arrays, condition):
    lfdkit.load(rewrite(tp_file, tmp_path / "same.npz"))
    with pytest.raises(ModelFileError, match=condition):
        lfdkit.load(rewrite(tp_file, tmp_path / "bad.npz", arrays))


def test_tpgmm_from_dict_checks_hyperparameters_and_reproduce_refuses_overflow(tp_file, tmp_path):
    for params, condition in (({"max_iter": None}, "max_iter and n_init must be >= 1"),
                              ({"shrinkage": None}, "shrinkage must be a number"),
                              ({"n_components": float("inf")}, "n_components must be an integer >= 1")):
        with pytest.raises(ModelFileError, match=condition):  # were TypeError / OverflowError
            lfdkit.load(rewrite(tp_file, tmp_path / "bad.npz", None, params))
    from lfdkit.tpgmm.frames import FrameSet

    model = lfdkit.load(tp_file)
    d = model.params_.n_dims
    ok = FrameSet(np.broadcast_to(np.eye(d), (1, 2, d, d)).copy(), np.zeros((1, 2, d)))
    assert np.isfinite(model.reproduce(ok, t=np.array([0.0, 1.0])).mean).all()
    huge = FrameSet(np.broadcast_to(1e300 * np.eye(d), (1, 2, d, d)).copy(), np.zeros((1, 2, d)))
    with pytest.raises(ValueError, match=r"covs must be finite"):
        model.reproduce(huge, t=np.array([0.0, 1.0]))
    far = FrameSet(np.broadcast_to(np.eye(d), (1, 2, d, d)).copy(), np.array([[[1e308, 0.0], [-1e308, 0.0]]]))
    with pytest.raises(ValueError, match=r"the reproduced mean is not finite at t\[0\]"):
        model.reproduce(far, t=np.array([0.0, 1.0]))  # was a NaN flow tube


def test_reproduce_names_frames_that_are_not_frames(tp_file):
    model = lfdkit.load(tp_file)
    for bad in (None, 0.5, "frames"):
        with pytest.raises(ValueError, match="frames must be a FrameSet or a sequence of TaskFrame"):  # was TypeError
            model.reproduce(bad, t=np.array([0.0, 1.0]))
