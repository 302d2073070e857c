"""TP-GMM on LASA Angle with start-end frames: generalisation to a moved start frame, unit-aware tracking."""

import warnings

import numpy as np
import pytest

from lfdkit.tpgmm import TPGMM, lasa_frame_task, minimal_intervention_rollout, moved_start_frames
from lfdkit.tpgmm import shrink_covariances


@pytest.fixture(scope="module")
def angle():
    task = lasa_frame_task("Angle", n_samples=50)  # subsampled: 50 points + 5 at rest per demo
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # EM may stop at max_iter
        model = TPGMM(n_components=4, shrink="conditional", rng=0).fit(task.demos)  # as `lfdkit fit tpgmm`
    return task, model


def test_start_end_frames_construction(angle):
    task, model = angle
    for d in task.demos:
        start, end = d.frames
        assert np.allclose(end.A, np.eye(2)) and np.allclose(end.b, 0.0, atol=1e-9)  # LASA ends at the origin
        assert np.allclose(start.b, d.x[0])
        assert np.allclose(d.x[-task.meta["n_hold"]:], d.x[-1])  # the rest phase on the end frame
    f = model.training_frames(0)
    assert np.allclose(f.A[0, :, 0, 0], 1.0) and np.allclose(f.b[0, :, 0], 0.0)  # time untransformed (eq. 7)
    moved = moved_start_frames(f, np.radians(30.0), (-5.0, 5.0))
    assert np.allclose(moved.A[:, 1], f.A[:, 1]) and np.allclose(moved.b[:, 1], f.b[:, 1])  # end frame untouched
    assert np.allclose(moved.b[0, 0, 1:], f.b[0, 0, 1:] + [-5.0, 5.0])


def test_moved_start_reproduction_ends_on_the_end_frame_and_lqr_tracks_it(angle):
    task, model = angle
    for i in (0, 3, 6):
        frames = moved_start_frames(model.training_frames(i), np.radians(30.0), (-5.0, 5.0))
        rep = model.reproduce(frames)
        end = frames.b[0, 1, 1:]
        # the end frame's tight late covariance dominates the product (measured ~1 mm; was ~18 mm)
        assert np.linalg.norm(rep.mean[-1] - end) < 2.5
        # ... while it starts near the moved start frame's origin (measured 4-6 mm at 50 samples)
        assert np.linalg.norm(rep.mean[0] - frames.b[0, 0, 1:]) < 7.0
        for c in ("lqr-finite", "lqr-infinite", "pd"):
            res = minimal_intervention_rollout(model, frames, c)
            assert np.linalg.norm(res.x[0, -1] - rep.mean[-1]) < 1.0, c  # executed ends on the reference's end
            assert np.linalg.norm(res.x[0, -1] - end) < 3.0, c
            # tracks the reference (measured mean distance 2-5.3 mm, most of it where the reference
            # switches components; R = 1 in mm units gave straight lines ending ~20-30 mm off)
            assert np.linalg.norm(res.x[0, :-1] - res.x_ref, axis=1).mean() < 6.0, c


def test_auto_command_weight_is_unit_invariant(angle):
    task, model = angle
    frames = moved_start_frames(model.training_frames(0), np.radians(30.0), (-5.0, 5.0))
    mm = minimal_intervention_rollout(model, frames, "lqr-finite")
    # the same model in metres: centers and frame origins / 1000, covariances / 1e6 (time unchanged)
    s = np.diag([1.0, 1e-3, 1e-3])
    m = TPGMM(n_components=4)
    m.__dict__.update(model.__dict__)
    from lfdkit.tpgmm import TPGMMParams

    p = model.params_
    m.params_ = TPGMMParams(p.priors, p.means @ s, s @ p.covs @ s)
    fm = type(frames)(s @ frames.A @ np.linalg.inv(s), frames.b @ s, frames.names)
    metres = minimal_intervention_rollout(m, fm, "lqr-finite")
    assert np.allclose(metres.KP, mm.KP, rtol=1e-6, atol=1e-9)
    assert np.allclose(metres.R, mm.R * 1e6, rtol=1e-9)  # R scales as 1 / length^2, like Q
    assert np.allclose(metres.x * 1e3, mm.x, atol=1e-6)
    # an explicit R = 1 is not unit-aware: in mm it is much softer than the auto choice
    soft = minimal_intervention_rollout(model, frames, "lqr-finite", R=1.0)
    assert np.abs(soft.KP).max() < 0.2 * np.abs(mm.KP).max()


def test_conditional_shrinkage_keeps_the_regression_on_time():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(4, 4))
    S = M @ M.T + 0.5 * np.eye(4)
    out = shrink_covariances(S[None], 0.3, n_inputs=1)[0]
    assert np.allclose(out[0], S[0]) and np.allclose(out[:, 0], S[:, 0])  # input row / column kept
    assert np.allclose(np.diag(out), np.diag(S))
    c_in = S[1:, 1:] - np.outer(S[1:, 0], S[0, 1:]) / S[0, 0]
    c_out = out[1:, 1:] - np.outer(out[1:, 0], out[0, 1:]) / out[0, 0]
    off = ~np.eye(3, dtype=bool)
    assert np.allclose(c_out[off], 0.7 * c_in[off]) and np.allclose(np.diag(c_out), np.diag(c_in))
    joint = shrink_covariances(S[None], 0.3)[0]
    assert np.allclose(joint[off4 := ~np.eye(4, dtype=bool)], 0.7 * S[off4])


def test_frame_specs_give_the_cli_model(angle, tmp_path):
    """``lfdkit fit tpgmm --frames start-end`` and ``lfdkit rollout --frames move:...`` through the library."""
    from lfdkit.datasets import load_lasa
    from lfdkit.tpgmm import frames_from_spec, training_frames_from_spec

    task, model = angle
    framed = training_frames_from_spec(load_lasa("Angle"), "start-end", n_samples=50)
    for a, b in zip(framed, task.demos):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.frames[0].A, b.frames[0].A)
    moved = frames_from_spec(model, "move:30,-5,5")
    assert len(moved) == len(task.demos)
    expect = moved_start_frames(model.training_frames(2), np.radians(30.0), (-5.0, 5.0))
    assert np.array_equal(moved[2].A, expect.A) and np.array_equal(moved[2].b, expect.b)
    assert len(frames_from_spec(model, "train")) == len(task.demos)
    path = tmp_path / "f.npz"
    np.savez(path, A=np.tile(np.eye(2), (1, 2, 1, 1)), b=np.zeros((1, 2, 2)))
    (f,) = frames_from_spec(model, f"npz:{path}")
    assert f.A.shape == (1, 2, 3, 3) and np.allclose(f.A[0, :, 0, 0], 1.0)
    with pytest.raises(ValueError, match="three numbers"):
        frames_from_spec(model, "move:30,1")
    with pytest.raises(ValueError, match="reproduction frames"):
        frames_from_spec(model, "bogus")
    with pytest.raises(ValueError, match="training frames"):
        training_frames_from_spec(task.demos, "bogus")
