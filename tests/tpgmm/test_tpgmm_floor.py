"""TP-GMM covariance floor growing with the distance from each frame (distance_covariance_floor)."""

import numpy as np
import pytest

from lfdkit.tpgmm import TPGMM, distance_covariance_floor, frame_passing_distances, peg_transport_task


def test_floor_closed_form():
    rng = np.random.default_rng(0)
    means = rng.normal(size=(2, 3, 4))  # (P, K, D)
    M = rng.normal(size=(2, 3, 4, 4))
    covs = M @ np.swapaxes(M, -1, -2) + 0.1 * np.eye(4)
    for power in (1.0, 2.0):
        out = distance_covariance_floor(means, covs, 0.3, dims=[1, 2], power=power)
        r = np.linalg.norm(means[..., [1, 2]], axis=-1)
        expect = covs.copy()
        for j in range(2):
            for i in range(3):
                expect[j, i, [1, 2], [1, 2]] += (0.3 * r[j, i] ** power) ** 2
        assert np.allclose(out, expect, rtol=0, atol=1e-14)
    assert not np.shares_memory(out, covs)
    # a component at a frame's origin gets no floor in that frame
    means[0, 1, [1, 2]] = 0.0
    out = distance_covariance_floor(means, covs, 5.0, dims=[1, 2])
    assert np.array_equal(out[0, 1], covs[0, 1])


def test_floor_is_added_after_em_and_survives_save_load(tmp_path):
    import lfdkit

    task = peg_transport_task(n_samples=80, rng=0)
    plain = TPGMM(n_components=4, rng=0).fit(task.train)
    floored = TPGMM(n_components=4, rng=0, distance_floor=1.0, floor_dims=(1, 2, 3), floor_power=2.0).fit(task.train)
    p, f = plain.params_, floored.params_
    assert np.array_equal(p.means, f.means) and np.array_equal(p.priors, f.priors)
    assert np.allclose(f.covs, distance_covariance_floor(p.means, p.covs, 1.0, [1, 2, 3], 2.0), rtol=0, atol=1e-15)
    assert np.all(f.covs[:, :, [1, 2, 3], [1, 2, 3]] > p.covs[:, :, [1, 2, 3], [1, 2, 3]])
    assert np.array_equal(f.covs[:, :, 4:, 4:], p.covs[:, :, 4:, 4:])
    loaded = lfdkit.load(floored.save(tmp_path / "floor.npz"))
    assert (loaded.distance_floor, tuple(loaded.floor_dims), loaded.floor_power) == (1.0, (1, 2, 3), 2.0)
    assert np.array_equal(loaded.reproduce(task.frames(8)).mean, floored.reproduce(task.frames(8)).mean)


def test_floor_lets_the_reference_enter_cone_2_when_both_cones_moved():
    # Test situation 9 of generator seed 1: cone 1 moved too, training recordings only moved cone 2.
    # Without the floor cone 1's frame is falsely precise near cone 2 and the reference misses the entry.
    task = peg_transport_task(rng=1)
    spread = max(frame_passing_distances(task.demos[i].x[:, :3], *task.meta["cones"][i])["entry"]
                 for i in task.train_idx)
    cones = task.meta["cones"][8]

    def entry(model):
        return frame_passing_distances(model.reproduce(task.frames(8)).mean[:, :3], *cones)["entry"]

    plain = entry(TPGMM(n_components=7, rng=1).fit(task.train))
    floored = entry(TPGMM(n_components=7, rng=1, distance_floor=1.0, floor_dims=(1, 2, 3), floor_power=2.0).fit(task.train))
    assert plain > 5.0 * spread
    assert floored <= spread


def test_floor_bad_input():
    task = peg_transport_task(n_samples=40, rng=0)
    with pytest.raises(ValueError, match="distance_floor"):
        TPGMM(n_components=2, distance_floor=-0.1).fit(task.train)
    with pytest.raises(ValueError, match="floor_power"):
        TPGMM(n_components=2, distance_floor=0.1, floor_power=0.0).fit(task.train)
    with pytest.raises(ValueError, match="floor_dims"):
        TPGMM(n_components=2, distance_floor=0.1, floor_dims=(1, 6)).fit(task.train)
