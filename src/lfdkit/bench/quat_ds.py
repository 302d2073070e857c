"""Benchmark: the orientation DS (:class:`~lfdkit.ds.orientation.QuaternionDS`) on motion-capture orientation sets.

``lfdkit bench quat-ds [--sets turn_left_pelvis,...] [--components 3] [--stability-rate 0.01] [--n-starts 1000] [--json FILE]``

Sets (:data:`lfdkit.datasets.mocap_orientation.ORIENTATION_SETS`): the world orientation of a
body segment over DeepMimic clips shipped by ``pybullet`` (pelvis in the
turning clips, right forearm in the punch and right shin in the kick, from the
start to the farthest orientation).  Demonstrations are shifted to a common
attractor.  Per set:

* ``fit_s``: wall time of :meth:`QuaternionDS.fit`;
* ``dtw_geodesic``: DTW (sum of geodesic rotation angles in radians along the
  optimal path) between the rollout from each demonstration's start and that
  demonstration, rolled out for twice its length, mean over demonstrations;
* ``final_angle_deg``: rotation angle between each rollout's last orientation
  and the attractor (mean);
* ``convergence_fraction``: of ``--n-starts`` uniformly random orientations,
  the fraction within ``--tol-deg`` of the attractor after ``--max-steps`` steps;
* ``lyapunov_violations``: samples out of 10^5 random orientations where
  ``V(q_des(q)) >= V(q)``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

HELP = "orientation DS (unit quaternions) on motion-capture sets: geodesic DTW, final angle, convergence, fit time"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sets", default=None, help="comma-separated set names (default: all)")
    parser.add_argument("--components", type=int, default=3, help="number of Gaussians K (default 3)")
    parser.add_argument("--stability-rate", type=float, default=0.01,
                        help="required relative decrease r of V per step, V(q_next) <= (1 - r) V(q) (default 0.01)")
    parser.add_argument("--n-starts", type=int, default=1000, help="random orientations of the convergence test (default 1000)")
    parser.add_argument("--max-steps", type=int, default=5000, help="steps of the convergence test (default 5000)")
    parser.add_argument("--tol-deg", type=float, default=1.0, help="convergence tolerance in degrees (default 1)")


def geodesic_dtw(a: np.ndarray, b: np.ndarray) -> float:
    """DTW of two quaternion sequences (n, 4), (m, 4) with the rotation angle as point cost (radians)."""
    n, m = len(a), len(b)
    C = np.abs(a @ b.T)
    cost = 2.0 * np.arccos(np.clip(C, -1.0, 1.0))
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        row = cost[i - 1]
        prev = D[i - 1]
        cur = D[i]
        for j in range(1, m + 1):
            cur[j] = row[j - 1] + min(prev[j - 1], prev[j], cur[j - 1])
    return float(D[n, m])


def evaluate_set(name: str, args: argparse.Namespace, rng: np.random.Generator) -> dict:
    from lfdkit.datasets.mocap_orientation import ORIENTATION_SETS, mocap_orientation_demos
    from lfdkit.ds.orientation import QuaternionDS
    from lfdkit.ds.orientation_demos import orientation_demoset, prepare_orientation_demos
    from lfdkit.stats import quaternion as quat

    clips, segment, stroke = ORIENTATION_SETS[name]
    demos, dt = mocap_orientation_demos(clips, segment, stroke)
    t0 = time.perf_counter()
    model = QuaternionDS(n_components=args.components, stability_rate=args.stability_rate, shift_to_attractor=True,
                         rng=0).fit(orientation_demoset(demos, dt))
    fit_s = time.perf_counter() - t0
    shifted, _ = prepare_orientation_demos(demos, shift_to_attractor=True)
    dtws, finals = [], []
    for d in shifted:
        traj = model.rollout(d[0], 2 * len(d)).x[0]
        dtws.append(geodesic_dtw(traj, quat.align_sign(d, model.q_att_)))
        finals.append(float(np.degrees(quat.rotation_angle(traj[-1], model.q_att_))))
    starts = quat.random_quaternions(args.n_starts, rng)
    end = model.rollout(starts, args.max_steps, tol_deg=args.tol_deg).final()
    conv = float(np.mean(np.degrees(quat.rotation_angle(end, model.q_att_)) < args.tol_deg))
    Q = quat.random_quaternions(100_000, rng)
    V0 = model.lyapunov_value(Q)
    V1 = model.lyapunov_value(model.desired_orientation(Q))
    viol = int(np.sum((V1 >= V0) & (V0 > 1e-12)))
    return {"set": name, "clips": list(clips), "segment": segment, "n_demos": len(demos),
            "n_samples": int(sum(len(d) for d in demos)), "K": int(model.A_.shape[0]), "fit_s": fit_s,
            "dtw_geodesic": float(np.mean(dtws)), "final_angle_deg": float(np.mean(finals)),
            "convergence_fraction": conv, "lyapunov_violations": viol,
            "max_margin": float(model.margins_.max())}


def run(args: argparse.Namespace) -> dict:
    from lfdkit.datasets.mocap_orientation import ORIENTATION_SETS

    names = list(ORIENTATION_SETS) if not args.sets else [s.strip() for s in args.sets.split(",") if s.strip()]
    unknown = [n for n in names if n not in ORIENTATION_SETS]
    if unknown:
        raise ValueError(f"unknown orientation sets {unknown}; expected some of {sorted(ORIENTATION_SETS)}")
    rng = np.random.default_rng(0)
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(x, **k):
            return x
    records = [evaluate_set(n, args, rng) for n in tqdm(names, desc="quat-ds sets", leave=False)]
    print(f"{'set':<22}{'demos':>6}{'K':>3}{'fit_s':>7}{'dtw_geo':>9}{'final_deg':>10}{'conv':>6}{'viol':>6}")
    for r in records:
        print(f"{r['set']:<22}{r['n_demos']:>6}{r['K']:>3}{r['fit_s']:>7.2f}{r['dtw_geodesic']:>9.2f}"
              f"{r['final_angle_deg']:>10.2f}{r['convergence_fraction']:>6.3f}{r['lyapunov_violations']:>6}")
    keys = ("fit_s", "dtw_geodesic", "final_angle_deg", "convergence_fraction")
    summary = {k: float(np.mean([r[k] for r in records])) for k in keys}
    print(f"{'mean':<22}{'':>9}{summary['fit_s']:>7.2f}{summary['dtw_geodesic']:>9.2f}"
          f"{summary['final_angle_deg']:>10.2f}{summary['convergence_fraction']:>6.3f}")
    return {"benchmark": "quat-ds", "records": records, **summary}
