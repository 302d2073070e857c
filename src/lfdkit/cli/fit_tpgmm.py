"""``lfdkit fit tpgmm DATA --frames SPEC``: task-parameterized GMM over task frames (seed 002)."""

from __future__ import annotations

import argparse

from lfdkit.core.demonstration import DemoSet

HELP = "task-parameterized GMM over task frames (time-driven GMR reproduction, minimal intervention control)"

FRAMES_HELP = (
    "task frames: 'start-end' (default; a frame at each demo's start oriented along its initial direction, "
    "and one at its end, world-oriented, where the demo is held at rest for --hold of its duration), "
    "'demo' (the frames stored with the demonstrations), or 'npz:PATH' with arrays "
    "A (M, P, d, d) and b (M, P, d), one fixed frame set per demonstration in the data's coordinates"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frames", default="start-end", metavar="SPEC", help=FRAMES_HELP)
    p.add_argument("--components", default="3", help="number of components K, or 'bic' (default 3)")
    p.add_argument("--max-components", type=int, default=8, help="largest K tried with 'bic' (default 8)")
    p.add_argument("--samples", type=int, default=100, help="resample each demo to this many points (default 100)")
    p.add_argument("--reg", type=float, default=1e-4, help="relative covariance regularisation (default 1e-4)")
    p.add_argument("--hold", type=float, default=0.1,
                   help="start-end frames: rest phase appended on each demo's last point, as a fraction of its "
                        "duration; it makes the end frame tight at the end so reproductions for moved start "
                        "frames end on it (default 0.1; 0: none)")
    p.add_argument("--shrink", choices=("conditional", "joint"), default="conditional",
                   help="covariance shrinkage (0.2 towards a diagonal) of the covariance given time, keeping the "
                        "time correlations (default), or of the joint covariance (earlier behaviour)")


def frames_for(demos: DemoSet, spec: str, n_samples: int, hold: float = 0.1) -> DemoSet:
    """Attach task frames to (resampled) demonstrations according to ``spec`` (``hold``: see lasa_frame_task)."""
    import numpy as np

    from lfdkit.core.demonstration import Demonstration, TaskFrame
    from lfdkit.tpgmm.tasks import lasa_frame_task

    if spec == "start-end":
        if demos.n_dims != 2:
            raise ValueError(f"--frames start-end needs 2-D demonstrations, got {demos.n_dims}-D; use npz:PATH")
        return lasa_frame_task(demos=demos, n_samples=n_samples, hold=hold).demos
    if spec == "demo":
        return demos
    if spec.startswith("npz:"):
        with np.load(spec[4:], allow_pickle=False) as f:
            A, b = np.asarray(f["A"], dtype=float), np.asarray(f["b"], dtype=float)
        m, d = len(demos), demos.n_dims
        if A.ndim != 4 or A.shape[0] != m or A.shape[2:] != (d, d) or b.shape != A.shape[:3]:
            raise ValueError(f"{spec}: A must have shape ({m}, P, {d}, {d}) and b ({m}, P, {d}), got {A.shape}, {b.shape}")
        lengths = {dm.n_samples for dm in demos}
        if len(lengths) != 1:
            raise ValueError(f"demonstrations have different lengths {sorted(lengths)}; align them first")
        return demos.replace(demos=tuple(
            Demonstration(t=dm.t, x=dm.x, frames=tuple(TaskFrame(A[i, j], b[i, j], f"frame{j + 1}") for j in range(A.shape[1])))
            for i, dm in enumerate(demos)
        ))
    raise ValueError(f"--frames must be 'start-end', 'demo' or 'npz:PATH', got {spec!r}")


def fit(demos: DemoSet, args: argparse.Namespace):
    from lfdkit.tpgmm import TPGMM

    if args.components == "bic":
        k, cands = "bic", tuple(range(1, int(args.max_components) + 1))
    else:
        try:
            k, cands = int(args.components), (1, 2, 3, 4, 5, 6)
        except ValueError:
            raise ValueError(f"--components must be an integer or 'bic', got {args.components!r}") from None
    framed = frames_for(demos, args.frames, int(args.samples), float(getattr(args, "hold", 0.1)))
    model = TPGMM(k, candidates=cands, reg_covar=args.reg, shrink=getattr(args, "shrink", "conditional"),
                  rng=args.seed).fit(framed)
    model.frames_spec_ = args.frames
    return model
