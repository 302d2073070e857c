"""``lfdkit bench tpgmm-speed``: learning and reproduction times of TP-GMM and the LQR gains (seed 002 §II-A, §III-A).

* ``learn_s``: EM with K = 3 on 6 demonstrations of 200 samples observed from 2 frames
  (the synthetic peg task, D = 6), median of repeats (seed: 1-4 s; target < 0.2 s);
* ``reproduce_step_ms``: one online step with moving frames, product of Gaussians + GMR
  (:class:`lfdkit.tpgmm.OnlineReproducer`; seed: < 1 ms; target < 0.1 ms);
* ``lqr_infinite_step_ms``: infinite-horizon gains of one step (discrete ARE of the 5-D
  double integrator; target < 0.2 ms);
* ``lqr_finite_200_ms``: the backward Riccati recursion over a 200-step remaining horizon
  (target < 5 ms).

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


def run(args: argparse.Namespace) -> dict:
    from lfdkit.control import double_integrator, finite_horizon_lqr, position_cost, precision_from_covariance
    from lfdkit.control.lqr import _dare_gain_kernel, _scalar_di_symplectic, _sqrt_factors
    from lfdkit.tpgmm import TPGMM, OnlineReproducer, peg_transport_task

    task = peg_transport_task(n_samples=200, rng=0)
    train = task.train
    TPGMM(3, rng=0).fit(train)  # warm-up
    learn_s = _median_time(lambda: TPGMM(3, rng=0).fit(train), max(1, args.repeats))
    model = TPGMM(3, rng=0).fit(train)

    f = task.frames(6)
    T = len(model.t_ref_)
    A = np.repeat(f.A, T, axis=0)
    b = np.repeat(f.b, T, axis=0)
    b[:, 1, 1] += np.linspace(0.0, 0.1, T)  # cone 2 moving during the reproduction
    online = OnlineReproducer(model.params_)
    n_steps = max(10, int(args.steps))
    idx = np.arange(n_steps) % T
    t0 = time.perf_counter()
    covs = []
    for n in idx:
        _, c = online.step(model.t_ref_[n], A[n], b[n])
        if len(covs) < T:
            covs.append(c)
    reproduce_ms = (time.perf_counter() - t0) / n_steps * 1e3

    cov = np.stack(covs)
    Q = precision_from_covariance(cov)
    dt = float(task.demos.dt)
    d = Q.shape[-1]
    R = np.eye(d)
    r_half, r_mhalf = _sqrt_factors(R)
    consts = _scalar_di_symplectic(dt)
    t0 = time.perf_counter()
    for n in idx:
        _dare_gain_kernel(Q[n % T], r_half, r_mhalf, consts)
    inf_ms = (time.perf_counter() - t0) / n_steps * 1e3

    Ad, Bd = double_integrator(d, dt)
    Qs = position_cost(Q)
    fin_ms = _median_time(lambda: finite_horizon_lqr(Ad, Bd, Qs, R, check=False), 20) * 1e3

    rec = {
        "learn_s": learn_s,
        "reproduce_step_ms": reproduce_ms,
        "lqr_infinite_step_ms": inf_ms,
        "lqr_finite_200_ms": fin_ms,
        "setup": "K=3, 6 demos x 200 samples, 2 frames, D=6 (synthetic peg task); moving frames for the online step",
        "em_iterations": int(model.n_iter_),
        "rofunc": "not installed in this environment: no side-by-side timing",
        "targets": {"learn_s": 0.2, "reproduce_step_ms": 0.1, "lqr_infinite_step_ms": 0.2, "lqr_finite_200_ms": 5.0},
    }
    print("TP-GMM speed (K=3, 6 demos x 200 samples, 2 frames, D=6)")
    for k, target in rec["targets"].items():
        unit = "s" if k.endswith("_s") else "ms"
        ok = "ok" if rec[k] < target else "OVER TARGET"
        print(f"  {k:<22} {rec[k]:10.4f} {unit}   (target < {target:g} {unit}) {ok}")
    print(f"  EM iterations: {model.n_iter_};  rofunc: not installed, not compared")
    return rec
