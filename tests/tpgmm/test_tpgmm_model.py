"""TP-GMM: EM over frames (eq. 1), the product of Gaussians (eq. 2), GMR with time (eq. 3), bad input."""

import numpy as np
import pytest

from lfdkit import DemoSet, Demonstration, TaskFrame
from lfdkit.tpgmm import (
    TPGMM,
    FrameSet,
    OnlineReproducer,
    TPGMMParams,
    gmr_per_step,
    lift_time,
    observe_in_frames,
    peg_transport_task,
    product_of_transformed_gaussians,
    tensor_dataset,
    tpgmm_em,
)
from lfdkit.tpgmm.frames import rotation_2d


def _random_spd(rng, d, scale=1.0):
    M = rng.normal(size=(d, d))
    return scale * (M @ M.T / d + 0.2 * np.eye(d))


def _random_frames(rng, n_sit, d):
    A = np.empty((n_sit, 1, 2, d, d))
    b = rng.normal(0, 3.0, (n_sit, 1, 2, d))
    for m in range(n_sit):
        for j in range(2):
            A[m, 0, j] = rotation_2d(rng.uniform(-np.pi, np.pi)) * rng.uniform(0.7, 1.3)
    return A, b


def test_em_recovers_known_tpgmm_through_known_frames():
    # component 0 is generated in frame 0, component 1 in frame 1 (each exactly Gaussian in its own frame)
    rng = np.random.default_rng(0)
    d, n_sit, n_per = 2, 40, 40
    true_mu = np.array([[1.0, -2.0], [-1.5, 0.5]])
    true_cov = np.array([[[0.05, 0.02], [0.02, 0.03]], [[0.04, -0.01], [-0.01, 0.06]]])
    A, b = _random_frames(rng, n_sit, d)
    parts = []
    for m in range(n_sit):
        f = FrameSet(A[m], b[m])
        for i in range(2):
            local = rng.multivariate_normal(true_mu[i], true_cov[i], n_per)
            glob = local @ A[m, 0, i].T + b[m, 0, i]
            parts.append(observe_in_frames(glob, f))
    X = np.concatenate(parts)
    model = TPGMM(n_components=2, time_input=False, init="kmeans", n_init=3, reg_covar=1e-6, shrinkage=0.0, rng=1).fit_tensor(X)
    p = model.params_
    # tolerances: 1600 samples per component, so standard errors ~sqrt(0.06 / 1600) = 0.006 for the centers
    # (atol 0.05 ~ 8 SE) and ~sqrt(2 * 0.06^2 / 1600) = 0.002 for the covariance entries (atol 0.012 ~ 6 SE)
    # match components: component k whose frame-0 covariance is smallest is the frame-0 component
    k0 = int(np.argmin(np.linalg.det(p.covs[0])))
    k1 = 1 - k0
    assert np.allclose(p.priors, 0.5, atol=0.02)
    assert np.allclose(p.means[0, k0], true_mu[0], atol=0.05)
    assert np.allclose(p.means[1, k1], true_mu[1], atol=0.05)
    assert np.allclose(p.covs[0, k0], true_cov[0], atol=0.012)
    assert np.allclose(p.covs[1, k1], true_cov[1], atol=0.012)
    # the irrelevant frame sees a broad spread
    assert np.linalg.det(p.covs[1, k0]) > 100 * np.linalg.det(true_cov[0])


def test_identity_frame_reduces_to_gmm():
    from sklearn.mixture import GaussianMixture

    rng = np.random.default_rng(3)
    X = np.concatenate([rng.normal([0, 0], 0.5, (150, 2)), rng.normal([3, 1], 0.7, (150, 2))])
    init = TPGMMParams(np.array([0.5, 0.5]), np.array([[[0.5, 0.5], [2.0, 0.0]]]), np.tile(np.eye(2), (1, 2, 1, 1)))
    reg = np.full((1, 2), 1e-9)
    params, _, _, conv = tpgmm_em(X[:, None, :], init, reg, max_iter=500, tol=1e-12)
    assert conv
    sk = GaussianMixture(
        2, weights_init=init.priors, means_init=init.means[0], precisions_init=np.linalg.inv(init.covs[0]),
        reg_covar=1e-9, tol=1e-12, max_iter=500,
    ).fit(X)
    # both stop when the log-likelihood gain falls below 1e-12, short of the common fixed point; their
    # distance to it (measured ~6e-8 here, from EM run to a 1e-15 gain) bounds how far apart they can be
    fixed, _, _, _ = tpgmm_em(X[:, None, :], init, reg, max_iter=5000, tol=1e-15)
    gap = max(np.abs(a - b).max() for a, b in ((params.priors, fixed.priors), (params.means, fixed.means),
                                                (params.covs, fixed.covs)))
    gap_sk = max(np.abs(sk.weights_ - fixed.priors).max(), np.abs(sk.means_ - fixed.means[0]).max(),
                 np.abs(sk.covariances_ - fixed.covs[0]).max())
    assert 4.0 * (gap + gap_sk) < 1e-6
    assert np.allclose(params.priors, sk.weights_, atol=1e-6)
    assert np.allclose(params.means[0], sk.means_, atol=1e-6)
    assert np.allclose(params.covs[0], sk.covariances_, atol=1e-6)


def test_product_of_transformed_gaussians_closed_form():
    rng = np.random.default_rng(4)
    P, K, D, T = 3, 2, 3, 4
    means = rng.normal(size=(P, K, D))
    covs = np.stack([[_random_spd(rng, D) for _ in range(K)] for _ in range(P)])
    params = TPGMMParams(np.array([0.3, 0.7]), means, covs)
    A = rng.normal(size=(T, P, D, D)) + 2 * np.eye(D)
    b = rng.normal(size=(T, P, D))
    mu, cov = product_of_transformed_gaussians(params, A, b)
    x = rng.normal(size=(5, D))
    for t in range(T):
        for k in range(K):
            lam = sum(np.linalg.inv(A[t, j] @ covs[j, k] @ A[t, j].T) for j in range(P))
            S = np.linalg.inv(lam)
            m = S @ sum(np.linalg.inv(A[t, j] @ covs[j, k] @ A[t, j].T) @ (A[t, j] @ means[j, k] + b[t, j]) for j in range(P))
            assert np.allclose(cov[t, k], S, atol=1e-10)
            assert np.allclose(mu[t, k], m, atol=1e-10)
            # proportionality: prod_j N(x | ...) / N(x | mu, S) is the same for every x
            from scipy.stats import multivariate_normal as mvn

            logprod = sum(mvn(A[t, j] @ means[j, k] + b[t, j], A[t, j] @ covs[j, k] @ A[t, j].T).logpdf(x) for j in range(P))
            ratio = logprod - mvn(m, S).logpdf(x)
            assert np.ptp(ratio) < 1e-8


def test_gmr_per_step_matches_gmr_package():
    from gmr import GMM

    rng = np.random.default_rng(5)
    K, D = 3, 4
    means = rng.normal(size=(K, D))
    covs = np.stack([_random_spd(rng, D) for _ in range(K)])
    priors = np.array([0.2, 0.5, 0.3])
    x_in = rng.normal(size=(6, 1))
    mean, cov_s, h = gmr_per_step(priors, means[None], covs[None], x_in, [0], [1, 2, 3], "squared-weights")
    _, cov_m, _ = gmr_per_step(priors, means[None], covs[None], x_in, [0], [1, 2, 3], "mixture")
    g = GMM(K, priors=priors, means=means, covariances=covs)
    for n in range(6):
        c = g.condition([0], x_in[n])
        mu = c.priors @ c.means
        assert np.allclose(mean[n], mu, atol=1e-10)
        assert np.allclose(h[n], c.priors, atol=1e-10)
        mix = sum(w * (S + np.outer(m, m)) for w, m, S in zip(c.priors, c.means, c.covariances)) - np.outer(mu, mu)
        assert np.allclose(cov_m[n], mix, atol=1e-10)
        seed = sum(w * w * S for w, S in zip(c.priors, c.covariances))
        assert np.allclose(cov_s[n], seed, atol=1e-10)


@pytest.fixture(scope="module")
def peg():
    task = peg_transport_task(rng=0)
    model = TPGMM(n_components=5, rng=0).fit(task.train)
    return task, model


def test_reproductions_in_training_situations_stay_close(peg):
    task, model = peg
    for i in task.train_idx:
        rep = model.reproduce(task.frames(i))
        err = np.linalg.norm(rep.mean[:, :3] - task.demos[i].x[:, :3], axis=1)
        assert err.mean() < 0.03  # metres
        assert err[-1] < 0.03
        # the demonstration lies inside the flow tube most of the time (3 sd along the error direction)
        e = task.demos[i].x[:, :3] - rep.mean[:, :3]
        maha = np.einsum("ni,nij,nj->n", e, np.linalg.inv(rep.cov[:, :3, :3]), e)
        assert np.mean(maha < 3.0**2 * 3) > 0.85
    # the flow tube is wider in the middle than at the cones (Calinon et al. 2014, Fig. 3)
    rep = model.reproduce(task.frames(0))
    vol = np.linalg.det(rep.cov[:, :3, :3])
    n = len(vol)
    assert vol[n // 2] > 10 * vol[2] and vol[n // 2] > 10 * vol[-3]


def test_online_step_matches_batch_reproduction_with_moving_frames(peg):
    task, model = peg
    T = len(model.t_ref_)
    f = task.frames(6)
    A = np.repeat(f.A, T, axis=0)
    b = np.repeat(f.b, T, axis=0)
    b[:, 1, 1] += np.linspace(0.0, 0.1, T)  # cone 2 slides along x during the reproduction
    moving = FrameSet(A, b, f.names)
    rep = model.reproduce(moving)
    online = OnlineReproducer(model.params_)
    for n in (0, 57, 120, T - 1):
        m, c = online.step(model.t_ref_[n], A[n], b[n])
        assert np.allclose(m, rep.mean[n], atol=1e-9)
        assert np.allclose(c, rep.cov[n], atol=1e-12)
    held = model.reproduce(moving.hold(T - 1))
    assert np.allclose(held.mean[-1], rep.mean[-1], atol=1e-9)


def test_bic_selects_true_number_of_components():
    rng = np.random.default_rng(7)
    centers = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    X = np.concatenate([rng.normal(c, 0.4, (120, 2)) for c in centers])[:, None, :]
    model = TPGMM(n_components="bic", max_components=5, time_input=False, init="kmeans", n_init=2, rng=0).fit_tensor(X)
    assert model.n_components_ == 3
    assert min(model.bic_scores_, key=model.bic_scores_.get) == 3


def test_save_load_round_trip(peg, tmp_path):
    import lfdkit

    task, model = peg
    path = model.save(tmp_path / "tp.npz")
    loaded = lfdkit.load(path)
    a = model.reproduce(task.frames(7))
    b = loaded.reproduce(task.frames(7))
    assert np.array_equal(a.mean, b.mean) and np.array_equal(a.cov, b.cov)
    assert np.allclose(loaded.training_frames(2).A, model.training_frames(2).A)


def test_bad_input():
    with pytest.raises(ValueError, match="singular A"):
        FrameSet(np.zeros((1, 1, 2, 2)), np.zeros((1, 1, 2)))
    t = np.linspace(0, 1, 20)
    f = (TaskFrame(np.eye(2), np.zeros(2), "a"), TaskFrame(np.eye(2), np.ones(2), "b"))
    d1 = Demonstration(t=t, x=np.random.default_rng(0).normal(size=(20, 2)), frames=f)
    d2 = Demonstration(t=t, x=np.random.default_rng(1).normal(size=(20, 2)), frames=f[:1])
    with pytest.raises(ValueError, match="same number of frames"):
        TPGMM(n_components=2).fit(DemoSet((d1, d2)))
    d3 = Demonstration(t=np.linspace(0, 1, 25), x=np.zeros((25, 2)), frames=f)
    with pytest.raises(ValueError, match="same number of samples"):
        TPGMM(n_components=2).fit(DemoSet((d1, d3)))
    with pytest.raises(ValueError, match="n_components"):
        TPGMM(n_components=0).fit(DemoSet((d1, d1)))
    model = TPGMM(n_components=2, rng=0).fit(DemoSet((d1, d1.replace(x=d1.x + 0.1))))
    with pytest.raises(ValueError, match="2 frames"):
        model.reproduce(f[:1])


def test_tensor_dataset_and_lifting():
    A, b = lift_time(rotation_2d(0.3), np.array([1.0, 2.0]))
    assert A[0, 0] == 1 and np.all(A[0, 1:] == 0) and b[0] == 0
    t = np.linspace(0, 1, 10)
    x = np.column_stack([t, t**2])
    d = Demonstration(t=t, x=x, frames=(TaskFrame(rotation_2d(0.3), np.array([1.0, 2.0])),))
    X = tensor_dataset(DemoSet((d,)))
    assert X.shape == (10, 1, 3)
    assert np.allclose(X[:, 0, 0], t)  # time not transformed (eq. 7)
    assert np.allclose(X[:, 0, 1:] @ rotation_2d(0.3).T + [1.0, 2.0], x)


def test_lqr_reproduction_passes_the_frames_in_training_situations():
    from lfdkit.tpgmm import frame_passing_distances, minimal_intervention_rollout

    task = peg_transport_task(rng=0)
    model = TPGMM(n_components=7, rng=0).fit(task.train)
    cones = task.meta["cones"]
    spread = [frame_passing_distances(task.demos[i].x[:, :3], *cones[i]) for i in task.train_idx]
    tol = {k: max(s[k] for s in spread) for k in spread[0]}  # the recordings' own spread, ~4-7 mm
    assert max(tol.values()) < 0.01
    for i in task.train_idx:
        res = minimal_intervention_rollout(model, task.frames(i), "lqr-finite", R=1.0)
        dist = frame_passing_distances(res.x[0, :-1, :3], *cones[i])
        for k, v in dist.items():
            assert v <= tol[k], (i, k, v, tol[k])
        # the executed path deviates from x_hat only inside the flow tube (minimal intervention)
        e = res.x[0, :-1] - res.x_ref
        maha = np.einsum("ni,nij,nj->n", e, np.linalg.inv(res.cov), e)
        assert maha.max() < 4.0  # within 2 standard deviations of Sigma_hat at every step
    res_inf = minimal_intervention_rollout(model, task.frames(0), "lqr-infinite", R=1.0)
    assert np.all(np.isfinite(res_inf.u)) and np.all(res_inf.u_ff == 0)


def test_estimator_contract_frames_keyword_and_rollout_result(peg, tmp_path):
    from lfdkit.core.estimator import clone
    from lfdkit.core.rollout import RolloutResult
    from lfdkit.tpgmm import MICResult

    task, model = peg
    with pytest.raises(TypeError):
        TPGMM(3)  # keyword-only
    assert model.get_params()["n_components"] == 5 and repr(model) == "TPGMM(n_components=5, rng=0)"
    assert not hasattr(clone(model), "params_")
    # frames= keyword (TaskFrame sequences or FrameSets) gives the model of the frames carried by the demos
    bare = task.train.replace(demos=tuple(d.replace(frames=()) for d in task.train))
    frames = [d.frames for d in task.train]
    by_kw = TPGMM(n_components=5, rng=0).fit(bare, frames=frames)
    assert np.array_equal(by_kw.params_.means, model.params_.means)
    by_sets = TPGMM(n_components=5, rng=0).fit(bare, frames=[task.frames(i) for i in task.train_idx])
    assert np.array_equal(by_sets.params_.covs, model.params_.covs)
    with pytest.raises(ValueError, match="one entry per demonstration"):
        TPGMM(n_components=5).fit(bare, frames=frames[:2])
    # the rollout is a RolloutResult of one start, with the controller's data
    res = model.rollout(task.frames(7), "lqr-finite", R=1.0)
    T, d = len(model.t_ref_), model.n_dims_ - 1
    assert isinstance(res, MICResult) and isinstance(res, RolloutResult)
    assert res.x.shape == (1, T + 1, d) and res.xddot.shape == (1, T + 1, d) and res.t.shape == (T + 1,)
    assert np.array_equal(res.xddot[0, :T], res.u) and np.all(res.xddot[0, T] == 0)
    assert np.allclose(np.diff(res.t), model.dt_) and res.n_steps_taken[0] == T and not res.diverged[0]
    assert res.trajectories()[0].shape == (T + 1, d)
    np.testing.assert_allclose(res.final()[0], res.x[0, -1])


def test_bic_uses_max_components():
    rng = np.random.default_rng(7)
    X = np.concatenate([rng.normal(c, 0.4, (60, 2)) for c in ([0.0, 0.0], [4.0, 0.0])])[:, None, :]
    model = TPGMM(n_components="bic", max_components=3, time_input=False, init="kmeans", rng=0).fit_tensor(X)
    assert sorted(model.bic_scores_) == [1, 2, 3]
    with pytest.raises(ValueError, match="max_components"):
        TPGMM(n_components="bic", max_components=0).fit_tensor(X)
