"""Property-based tests of ``load_model`` on damaged and hand-made files: random byte flips,
truncations, random JSON headers and random member arrays either load or raise ``ModelFileError``
(a ``ValueError``); never another exception type, never a hang.  Seeded, no example database.
"""

from __future__ import annotations

import json
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from lfdkit.core.serialization import FORMAT_NAME, FORMAT_VERSION, ModelFileError, _checksum, load_model, register_model

FUZZ = settings(
    max_examples=80,
    derandomize=True,
    database=None,
    deadline=5000,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
NAME = "_TestOnlyFuzzModel_test_fuzz_model_files"


@register_model(NAME)
class FuzzModel:
    """Rebuilds from ``params["scale"]`` (a number) and ``arrays["w"]`` (finite float64), else ValueError."""

    def __init__(self, scale: float, w: np.ndarray):
        self.scale, self.w = scale, w

    def to_dict(self):
        return {"scale": self.scale, "tags": ["a", {"b": [1, 2]}]}, {"w": self.w, "n": np.arange(3)}

    @classmethod
    def from_dict(cls, params, arrays):
        scale = float(params["scale"])
        w = np.asarray(arrays["w"], dtype=float)
        if not np.all(np.isfinite(w)):
            raise ValueError("w must be finite")
        return cls(scale, w)


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory(prefix="lfdkit-fuzz-model-") as tmp:
        yield Path(tmp)


@pytest.fixture(scope="module")
def good(folder) -> bytes:
    path = FuzzModel(1.5, np.random.default_rng(0).normal(size=(6, 3))).save(folder / "good.npz")
    return path.read_bytes()


def _load(path: Path) -> None:
    try:
        model = load_model(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
        return
    assert isinstance(model, FuzzModel) and np.all(np.isfinite(model.w))


@FUZZ
@given(
    flips=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=6),
    keep=st.one_of(st.none(), st.floats(0, 1)),
)
def test_byte_flips_and_truncations(folder, good, flips, keep):
    data = bytearray(good)
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    if keep is not None:
        data = data[: int(keep * len(data))]
    path = folder / "flipped.npz"
    path.write_bytes(bytes(data))
    _load(path)


JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=20,
)
HEADER = st.fixed_dictionaries(
    {},
    optional={
        "format": st.one_of(st.just(FORMAT_NAME), JSON),
        "version": st.one_of(st.just(FORMAT_VERSION), st.just(True), JSON),
        "class": st.one_of(st.just(NAME), JSON),
        "params": st.one_of(st.fixed_dictionaries({"scale": JSON}), JSON),
        "arrays": st.one_of(st.just(["w"]), st.just(["w", "n"]), st.lists(st.sampled_from(["w", "n", "x", "__meta__"]))),
        "training_data": JSON,
    },
)
ARRAYS = st.dictionaries(
    st.sampled_from(["w", "n", "x"]),
    hnp.arrays(
        dtype=st.sampled_from(["<f8", "<f4", "<i8", "|b1", "<c16", "<U2"]),
        shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
    ),
    max_size=3,
)


@FUZZ
@given(header=st.one_of(HEADER, JSON), arrays=ARRAYS, sign=st.booleans())
def test_random_json_headers_and_member_arrays(folder, header, arrays, sign):
    if isinstance(header, dict) and sign:  # a valid checksum, so that the later checks and from_dict are reached
        header["checksum"] = _checksum(arrays, {k: header.get(k) for k in ("class", "params", "training_data")})
    path = folder / "header.npz"
    with open(path, "wb") as fh:
        np.savez(fh, __meta__=np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8), **arrays)
    _load(path)


@FUZZ
@given(raw=st.binary(max_size=300), name=st.sampled_from(["__meta__", "__meta__.npy", "w.npy", "x"]))
def test_raw_zip_members_and_raw_headers(folder, raw, name):
    path = folder / "raw.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(name, raw)
    _load(path)
    with open(path, "wb") as fh:
        np.savez(fh, __meta__=np.frombuffer(raw, dtype=np.uint8))
    _load(path)
    path.write_bytes(raw)
    _load(path)
