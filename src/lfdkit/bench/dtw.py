"""Benchmark: numba-compiled DTW against a pure-Python double loop.

``lfdkit bench dtw [--n-samples 1000] [--repeats 50] [--python-repeats 1] [--json FILE]``
times :func:`lfdkit.core.dtw.dtw_distance` on two seeded 2-D trajectories of
``n_samples`` points (the JIT is compiled and warmed up before timing; the
median of ``repeats`` calls is reported) and the textbook pure-Python
recursion on the same inputs (fastest of ``python_repeats`` calls, it is slow),
checks that both give the same distance, and reports the speed ratio.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

HELP = "time numba DTW against a pure-Python double loop on two 2-D trajectories"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n-samples", type=int, default=1000, help="samples per trajectory (default 1000)")
    parser.add_argument("--repeats", type=int, default=50, help="timed numba calls, median reported (default 50)")
    parser.add_argument("--python-repeats", type=int, default=1, help="timed pure-Python calls (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the trajectories (default 0)")


def _dtw_python(a: list[list[float]], b: list[list[float]]) -> float:
    """Reference DTW: sum of Euclidean distances along the optimal path, pure Python."""
    n, m = len(a), len(b)
    inf = math.inf
    C = [[inf] * (m + 1) for _ in range(n + 1)]
    C[0][0] = 0.0
    for i in range(1, n + 1):
        ai = a[i - 1]
        row, up = C[i], C[i - 1]
        for j in range(1, m + 1):
            row[j] = math.dist(ai, b[j - 1]) + min(up[j - 1], up[j], row[j - 1])
    return C[n][m]


def _trajectories(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two smooth, differently timed 2-D curves with a little noise."""
    s = np.linspace(0.0, 1.0, n)
    warp = s**1.5
    a = np.column_stack([np.cos(3 * s), np.sin(2 * s)]) + 0.01 * rng.standard_normal((n, 2))
    b = np.column_stack([np.cos(3 * warp), np.sin(2 * warp)]) + 0.01 * rng.standard_normal((n, 2))
    return a, b


def run(args: argparse.Namespace) -> dict:
    from lfdkit.core.dtw import dtw_distance

    n = int(args.n_samples)
    repeats = int(args.repeats)
    py_repeats = int(args.python_repeats)
    if n < 2 or repeats < 1 or py_repeats < 1:
        raise ValueError(
            f"need --n-samples >= 2, --repeats >= 1, --python-repeats >= 1, got {n}, {repeats}, {py_repeats}"
        )
    a, b = _trajectories(n, np.random.default_rng(args.seed))

    t0 = time.perf_counter()
    d_numba = dtw_distance(a, b)  # compiles (or loads the cache) and warms up
    warmup_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        dtw_distance(a, b)
        times.append(time.perf_counter() - t0)
    numba_s = float(np.median(times))

    al, bl = a.tolist(), b.tolist()
    py_times = []
    for _ in range(py_repeats):
        t0 = time.perf_counter()
        d_python = _dtw_python(al, bl)
        py_times.append(time.perf_counter() - t0)
    python_s = float(min(py_times))

    if not math.isclose(d_numba, d_python, rel_tol=1e-9):
        raise RuntimeError(f"numba DTW {d_numba!r} differs from the pure-Python reference {d_python!r}")
    ratio = python_s / numba_s
    print(f"DTW of two {n}-sample 2-D trajectories (distance {d_numba:.6g})")
    print(f"  {'implementation':<16}{'seconds':>12}")
    print(f"  {'numba (median)':<16}{numba_s:>12.6f}   of {repeats} calls, first call {warmup_s:.3f} s")
    print(f"  {'pure Python':<16}{python_s:>12.6f}   best of {py_repeats}")
    print(f"  speed-up: {ratio:.0f}x")
    return {
        "n_samples": n,
        "numba_s": numba_s,
        "python_s": python_s,
        "ratio": ratio,
        "numba_repeats": repeats,
        "python_repeats": py_repeats,
        "numba_first_call_s": warmup_s,
        "distance": d_numba,
    }
