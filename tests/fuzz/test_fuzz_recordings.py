"""Property-based tests of every data loader: random shapes, dtypes, NaN/inf, huge and tiny values,
empty arrays, random bytes and damaged files either load a finite result or raise ``ValueError``.

Hypothesis runs seeded (``derandomize=True``) without an example database, with few examples, so the
suite stays fast and gives the same result on every machine.
"""

from __future__ import annotations

import json
import string
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from lfdkit.core import Demonstration, DemoSet
from lfdkit.datasets import load_dataset, load_demos, load_dsopt, load_lasa
from lfdkit.datasets.mocap import load_deepmimic_clip
from lfdkit.datasets.recordings import load_csv, load_npz, save_csv, save_npz

# extreme values overflow in norms and differences on their way to being refused: expected here
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning", "ignore::UserWarning")

FUZZ = settings(
    max_examples=60,
    derandomize=True,
    database=None,
    deadline=5000,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

DTYPES = ["<f8", ">f8", "<f4", "<f2", "<i8", "|i1", "|u1", "|b1", "<c16", "<U3", "|S3"]
FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300, 1.0, 0.5, 2.0**63]),
)


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory(prefix="lfdkit-fuzz-") as tmp:
        yield Path(tmp)


def _check_finite(ds: DemoSet) -> None:
    assert isinstance(ds, DemoSet) and len(ds) >= 1
    for demo in ds:
        for field in ("t", "x", "xdot", "xddot", "q"):
            value = getattr(demo, field)
            if value is not None:
                assert value.dtype == np.float64 and np.all(np.isfinite(value)), field


def _load_or_value_error(load, *args, **kwargs) -> None:
    try:
        ds = load(*args, **kwargs)
    except ValueError:
        return
    _check_finite(ds)


def _arrays(dtype=st.sampled_from(DTYPES)):
    return hnp.arrays(dtype=dtype, shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5))


NPZ_KEYS = st.one_of(
    st.builds(lambda i, f: f"demo_{i}_{f}", st.integers(0, 2), st.sampled_from(["t", "x", "xdot", "xddot", "q"])),
    st.sampled_from(["name", "units", "dt", "weights", "__meta__", "demo_x"]),
)


@FUZZ
@given(arrays=st.dictionaries(NPZ_KEYS, _arrays(), max_size=6), normalize=st.booleans())
def test_npz_recordings_of_random_arrays(folder, arrays, normalize):
    path = folder / "random.npz"
    np.savez(path, **arrays)
    _load_or_value_error(load_npz, path, normalize_quaternions=normalize)


@FUZZ
@given(
    n=st.integers(2, 6),
    d=st.integers(1, 3),
    t=st.lists(FLOATS, min_size=6, max_size=6),
    x=st.lists(FLOATS, min_size=18, max_size=18),
    q=st.one_of(st.none(), st.lists(FLOATS, min_size=24, max_size=24)),
    dtype=st.sampled_from(["<f8", "<f4", "<i8", "<c16", "|b1"]),
)
def test_npz_recordings_with_extreme_values(folder, n, d, t, x, q, dtype):
    arrays = {
        "demo_0_t": np.asarray(t[:n]).astype(dtype) if dtype != "<i8" else np.arange(n),
        "demo_0_x": np.asarray(x[: n * d]).reshape(n, d).astype(dtype, casting="unsafe"),
    }
    if q is not None:
        arrays["demo_0_q"] = np.asarray(q[: n * 4]).reshape(n, 4)
    path = folder / "extreme.npz"
    with np.errstate(all="ignore"):
        np.savez(path, **arrays)
    _load_or_value_error(load_npz, path)
    _load_or_value_error(load_npz, path, normalize_quaternions=True)


CELL = st.one_of(
    FLOATS.map(repr),
    st.integers(-3, 3).map(str),
    st.sampled_from(["", " ", "nan", "-inf", "1e999", "0x10", "abc", '"1"', '"', "1,5", "\x00", "é"]),
)
HEADERS = st.sampled_from(
    [
        "demo,t,x1",
        "demo,t,x1,x2",
        "demo,t,x1,xdot1",
        "demo,t,x1,qw,qx,qy,qz",
        "demo,t,x1,x2,xdot1,xdot2,xddot1,xddot2",
        "t,demo,x1",
        "demo,t",
        "",
    ]
)
LINES = st.one_of(
    st.lists(CELL, min_size=1, max_size=8).map(",".join),
    st.sampled_from(["# name: x", "# dt: 0.1", "# dt: abc", "# lfdkit-csv 1", "# lfdkit rows=2 sha256=" + "0" * 64]),
    st.text(string.printable, max_size=20),
)


@FUZZ
@given(
    bom=st.booleans(),
    header=HEADERS,
    lines=st.lists(LINES, max_size=12),
    newline=st.sampled_from(["\n", "\r\n", "\r"]),
    normalize=st.booleans(),
)
def test_csv_recordings_of_random_cells(folder, bom, header, lines, newline, normalize):
    path = folder / "random.csv"
    text = newline.join([header, *lines]) + newline
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))
    _load_or_value_error(load_csv, path, normalize_quaternions=normalize)


@FUZZ
@given(data=st.binary(max_size=600), suffix=st.sampled_from([".csv", ".npz", ".mat"]))
def test_random_bytes_under_every_loader(folder, data, suffix):
    path = folder / f"bytes{suffix}"
    path.write_bytes(data)
    if suffix == ".mat":
        _load_or_value_error(load_dsopt, path)
    else:
        _load_or_value_error(load_dataset, str(path))


@pytest.fixture(scope="module")
def written(folder):
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    ds = DemoSet(
        tuple(Demonstration(t=np.arange(5) * 0.1, x=rng.normal(size=(5, 2)), xdot=rng.normal(size=(5, 2)), q=q)
              for _ in range(3)),
        name="fuzz",
        units="m",
        dt=0.1,
    )
    return {s: _save(ds, folder / f"ok{s}") for s in (".csv", ".npz")}


def _save(ds, path):
    (save_csv if path.suffix == ".csv" else save_npz)(ds, path)
    return path.read_bytes()


@FUZZ
@given(
    suffix=st.sampled_from([".csv", ".npz"]),
    flips=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), max_size=4),
    keep=st.one_of(st.none(), st.floats(0, 1)),
)
def test_damaged_recordings_written_by_lfdkit(folder, written, suffix, flips, keep):
    data = bytearray(written[suffix])
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    if keep is not None:
        data = data[: int(keep * len(data))]
    path = folder / f"damaged{suffix}"
    path.write_bytes(bytes(data))
    _load_or_value_error(load_dataset, str(path))


@FUZZ
@given(spec=st.text(max_size=30), demos=st.one_of(st.none(), st.text(",0123456789- a", max_size=8)))
def test_dataset_specifications_and_demo_lists(spec, demos):
    for load, args in ((load_lasa, (spec,)), (load_demos, ("lasa:" + spec, demos)), (load_demos, ("lasa:Angle", demos))):
        try:
            result = load(*args)
        except ValueError:
            continue
        _check_finite(result)


@FUZZ
@given(
    text=st.one_of(
        st.text(max_size=60),
        st.builds(json.dumps, st.recursive(st.one_of(st.none(), st.floats(), st.integers(), st.text(max_size=4)),
                                           lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                                   st.dictionaries(st.sampled_from(["Frames", "Loop", "x"]), inner, max_size=3)),
                                           max_leaves=30)),
        st.builds(lambda rows, loop: json.dumps({"Loop": loop, "Frames": rows}),
                  st.lists(st.lists(FLOATS, min_size=44, max_size=44), max_size=4), st.sampled_from(["wrap", "none", 3])),
        st.just("[" * 50_000),
    )
)
def test_motion_clip_files(folder, text):
    path = folder / "clip.txt"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        clip = load_deepmimic_clip(str(path))
    except ValueError:
        return
    assert np.all(np.isfinite(clip.root_pos)) and clip.frame_dt > 0


@FUZZ
@given(cells=st.lists(_arrays(st.sampled_from(["<f8", "<i8", "|b1", "<c16"])), max_size=3), dt=st.one_of(st.none(), FLOATS))
def test_dsopt_files_of_random_cells(folder, cells, dt):
    from scipy.io import savemat

    data = np.empty(len(cells), dtype=object)
    for i, c in enumerate(cells):
        data[i] = c
    content = {"data": data} if cells else {"other": np.zeros(2)}
    if dt is not None:
        content["dt"] = dt
    path = folder / "cells.mat"
    try:
        savemat(path, content)
    except (ValueError, TypeError):  # scipy cannot write some of these; nothing to load then
        return
    _load_or_value_error(load_dsopt, path)
