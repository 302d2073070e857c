"""Datasets: the LASA handwriting motions, ds-opt recordings, synthetic reaching, user recordings, motion capture.

* :mod:`lfdkit.datasets.loaders`: :func:`load_dataset` and :func:`load_demos`
  read the ``DATA`` forms of the ``lfdkit`` command (``lasa:NAME``,
  ``dsopt:PATH``, ``reaching:ACTION[:train|test]``, ``PATH.csv`` / ``PATH.npz``);
  :func:`list_datasets` describes them;
* :mod:`lfdkit.datasets.lasa`: the LASA handwriting dataset (Khansari-Zadeh &
  Billard 2011; Lemme et al. 2015): 2-D, mm, 7 demonstrations of 1000 samples
  with the dataset's velocities;
* :mod:`lfdkit.datasets.dsopt`: ds-opt ``.mat`` files (Figueroa & Billard 2018);
* :mod:`lfdkit.datasets.recordings`: CSV / NPZ user recordings;
* :mod:`lfdkit.datasets.reaching`: synthetic minimum-jerk reaching demonstrations;
* :mod:`lfdkit.datasets.mocap`, :mod:`lfdkit.datasets.mocap_orientation`:
  DeepMimic motion-capture clips and their joint orientations.
"""

from lfdkit.datasets.dsopt import DSOPT_DEFAULT_DT, load_dsopt
from lfdkit.datasets.lasa import LASA_MULTI_MODELS, LASA_NAMES, LASA_SINGLE_PATTERN, lasa_names, load_lasa
from lfdkit.datasets.loaders import list_datasets, load_dataset, load_demos
from lfdkit.datasets.recordings import load_csv, load_npz, load_recording, save_csv, save_npz, save_recording

__all__ = [
    "load_dataset",
    "load_demos",
    "list_datasets",
    "lasa_names",
    "load_lasa",
    "LASA_NAMES",
    "LASA_SINGLE_PATTERN",
    "LASA_MULTI_MODELS",
    "load_dsopt",
    "DSOPT_DEFAULT_DT",
    "load_recording",
    "save_recording",
    "load_csv",
    "save_csv",
    "load_npz",
    "save_npz",
]
