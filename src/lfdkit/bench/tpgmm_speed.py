"""``lfdkit bench tpgmm-speed``: learning and reproduction times of TP-GMM and the LQR gains.

The timings Calinon et al. 2014 report (Sec. II-A: learning 1-4 s, reproduction
below 1 ms), measured here on:

* ``learn_s``: EM with K = 3 on 6 demonstrations of 200 samples observed from 2 frames
  (the synthetic peg task, D = 6), median of repeats (published: 1-4 s; target < 0.2 s);
* ``reproduce_step_ms``: one online step with moving frames, product of Gaussians + GMR
  (:class:`lfdkit.tpgmm.OnlineReproducer`; published: < 1 ms; target < 0.1 ms);
* ``lqr_infinite_step_ms``: infinite-horizon gains of one step (discrete ARE of the 5-D
  double integrator, decoupled and solved in closed form by the compiled kernel
  :func:`lfdkit.control.lqr_kernels.di_dare_gains_batch`; target < 0.2 ms);
* ``lqr_finite_200_ms``: the backward Riccati recursion with the affine (feed-forward)
  term over a 200-step remaining horizon (compiled, d x d blocks; target < 5 ms).

Step timings are the median of 5 blocks of ``--steps`` calls (robust to a loaded machine).

The PyPI package ``rofunc`` (another TP-GMM implementation) is not installed in
this environment, so no side-by-side timing is made; the record says so.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

HELP = "TP-GMM learning / reproduction step / LQR gain timings (K=3, 6 demos x 200 samples, 2 frames)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the learning timing (default 5)")
    parser.add_argument("--steps", type=int, default=2000, help="timed online steps (default 2000)")


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _step_time(fn, n_steps: int) -> float:
    """Median over 5 blocks of the mean time per call (ms) of ``fn(n)`` for n in 0..n_steps-1."""
    blocks = []
    for _ in range(5):
        t0 = time.perf_counter()
        for n in range(n_steps):
            fn(n)
        blocks.append((time.perf_counter() - t0) / n_steps * 1e3)
    return float(np.median(blocks))


def run(args: argparse.Namespace) -> dict:
    from lfdkit.control import double_integrator_tracking_lqr, matrix_sqrt_factors, precision_from_covariance
    from lfdkit.control.lqr_kernels import di_dare_gains_batch
    from lfdkit.tpgmm import TPGMM, OnlineReproducer, peg_transport_task

    task = peg_transport_task(n_samples=200, rng=0)
    train = task.train
    TPGMM(n_components=3, rng=0).fit(train)  # warm-up
    learn_s = _median_time(lambda: TPGMM(n_components=3, rng=0).fit(train), max(1, args.repeats))
    learn7_s = _median_time(lambda: TPGMM(n_components=7, rng=0).fit(train), max(1, args.repeats // 2))
    rec = {"learn_s": learn_s, "learn_K7_s": learn7_s}
    n_steps = max(10, int(args.steps))
    for K in (3, 7):
        model = TPGMM(n_components=K, rng=0).fit(train)
        f = task.frames(6)
        T = len(model.t_ref_)
        A = np.ascontiguousarray(np.repeat(f.A, T, axis=0)[:, :, :, :])
        b = np.repeat(f.b, T, axis=0)
        b[:, 1, 1] += np.linspace(0.0, 0.1, T)  # cone 2 moving during the reproduction
        online = OnlineReproducer(model.params_)
        online.step(model.t_ref_[0], A[0], b[0])  # compile / load the kernel
        covs = np.stack([online.step(model.t_ref_[n], A[n], b[n])[1] for n in range(T)])
        tr = model.t_ref_
        rec[f"reproduce_step_ms{'' if K == 3 else '_K7'}"] = _step_time(lambda n: online.step(tr[n % T], A[n % T], b[n % T]), n_steps)
        if K == 3:
            cov = covs
            em_iter = int(model.n_iter_)

    Q = np.ascontiguousarray(precision_from_covariance(cov))
    dt = float(task.demos.dt)
    d = Q.shape[-1]
    R = np.eye(d)
    r_half, r_mhalf = matrix_sqrt_factors(R)
    di_dare_gains_batch(Q[:1], r_half, r_mhalf, dt)
    rec["lqr_infinite_step_ms"] = _step_time(lambda n: di_dare_gains_batch(Q[n % T : n % T + 1], r_half, r_mhalf, dt), n_steps)
    x_ref = np.cumsum(np.full((T, d), 1e-3), axis=0)
    double_integrator_tracking_lqr(Q, R, dt, x_ref=x_ref)
    rec["lqr_finite_200_ms"] = _median_time(lambda: double_integrator_tracking_lqr(Q, R, dt, x_ref=x_ref, check=False), 20) * 1e3
    # the same recursion in joint space (7 joints, 14 states)
    Q7 = np.ascontiguousarray(np.stack([np.eye(7) * q for q in np.linspace(10.0, 1e5, T)]))
    x7 = np.zeros((T, 7))
    double_integrator_tracking_lqr(Q7, np.eye(7), dt, x_ref=x7)
    rec["lqr_finite_200_joint7_ms"] = _median_time(lambda: double_integrator_tracking_lqr(Q7, np.eye(7), dt, x_ref=x7, check=False), 20) * 1e3
    rec.update({
        "setup": "K=3 (and K=7), 6 demos x 200 samples, 2 frames, D=6 (synthetic peg task); moving frames for the "
                 "online step; LQR on the 5-D task-space double integrator (finite: gains + feed-forward, "
                 "200-step horizon), joint7: the 7-joint version",
        "em_iterations": em_iter,
        "rofunc": "not installed in this environment: no side-by-side timing",
        "targets": {"learn_s": 0.2, "reproduce_step_ms": 0.1, "lqr_infinite_step_ms": 0.2, "lqr_finite_200_ms": 5.0},
    })
    print("TP-GMM speed (K=3, 6 demos x 200 samples, 2 frames, D=6)")
    for k, target in rec["targets"].items():
        unit = "s" if k.endswith("_s") else "ms"
        ok = "ok" if rec[k] < target else "OVER TARGET"
        print(f"  {k:<22} {rec[k]:10.4f} {unit}   (target < {target:g} {unit}) {ok}")
    print(f"  learn K=7: {rec['learn_K7_s']:.4f} s; reproduce step K=7: {rec['reproduce_step_ms_K7']:.4f} ms; "
          f"finite 200-step, 7 joints: {rec['lqr_finite_200_joint7_ms']:.3f} ms")
    print(f"  EM iterations (K=3): {em_iter};  rofunc: not installed, not compared")
    return rec
