"""Model files: round trips of a registered dummy model and every way a file can be bad."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import lfdkit
from lfdkit.core.serialization import (
    FORMAT_NAME,
    FORMAT_VERSION,
    MODEL_REGISTRY,
    ModelFileError,
    load_model,
    _checksum,
    register_model,
    save_model,
)

DUMMY_NAME = "_TestOnlyDummyModel_test_serialization"


@register_model(DUMMY_NAME)
class DummyModel:
    """A tiny model: JSON params plus a few arrays of different dtypes and shapes."""

    def __init__(self, scale: float, label: str, weights: np.ndarray, counts: np.ndarray):
        self.scale, self.label, self.weights, self.counts = scale, label, weights, counts

    def to_dict(self):
        params = {"scale": self.scale, "label": self.label, "nested": {"k": [1, 2, 3]}}
        return params, {"weights": self.weights, "counts": self.counts}

    @classmethod
    def from_dict(cls, params, arrays):
        return cls(params["scale"], params["label"], arrays["weights"], arrays["counts"])


def _model(rng, shape=(3, 4)) -> DummyModel:
    return DummyModel(float(rng.normal()), "démo ✓", rng.normal(size=shape), rng.integers(0, 9, size=shape[0]))


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as npz:
        meta = json.loads(npz["__meta__"].tobytes().decode("utf-8"))
        arrays = {k: npz[k] for k in npz.files if k != "__meta__"}
    return meta, arrays


def _write(path: Path, meta, arrays: dict, raw_meta: bytes | None = None, rechecksum: bool = False) -> Path:
    """Write an archive by hand; ``rechecksum`` re-signs edited metadata so later checks are reached."""
    if rechecksum:
        header = {k: meta.get(k) for k in ("class", "params", "training_data")}
        meta = dict(meta, checksum=_checksum(arrays, header))
    data = raw_meta if raw_meta is not None else json.dumps(meta).encode("utf-8")
    with open(path, "wb") as fh:
        np.savez(fh, __meta__=np.frombuffer(data, dtype=np.uint8), **arrays)
    return path


@pytest.fixture
def saved(tmp_path) -> tuple[Path, DummyModel]:
    model = _model(np.random.default_rng(0))
    return model.save(tmp_path / "model.npz"), model


# --- round trips -------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(4))
def test_round_trip_is_exact(tmp_path, seed):
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(1, 6)), int(rng.integers(1, 4)))
    model = _model(rng, shape)
    path = model.save(tmp_path / f"m{seed}.npz")
    back = lfdkit.load(path)
    assert type(back) is DummyModel
    assert back.scale == model.scale and back.label == model.label
    assert back.weights.dtype == np.float64 and back.counts.dtype == model.counts.dtype
    np.testing.assert_array_equal(back.weights, model.weights)  # bit for bit
    np.testing.assert_array_equal(back.counts, model.counts)


def test_save_appends_npz_suffix_and_creates_folders(tmp_path):
    model = _model(np.random.default_rng(1))
    path = save_model(model, tmp_path / "deep" / "er" / "model")
    assert path == tmp_path / "deep" / "er" / "model.npz" and path.is_file()
    assert isinstance(load_model(str(path)), DummyModel)


def test_file_layout_matches_the_documented_format(saved):
    path, model = saved
    meta, arrays = _read(path)
    assert meta["format"] == FORMAT_NAME and meta["version"] == FORMAT_VERSION
    assert meta["class"] == DUMMY_NAME
    assert meta["arrays"] == ["counts", "weights"]
    assert meta["params"]["nested"] == {"k": [1, 2, 3]}
    assert sorted(arrays) == ["counts", "weights"]


def test_training_data_round_trip(tmp_path):
    model = _model(np.random.default_rng(3))
    model.training_data_ = {"data": "lasa:Angle", "demos": "1,2", "subsample": 2}
    back = load_model(model.save(tmp_path / "m.npz"))
    assert back.training_data_ == model.training_data_
    fresh = load_model(_model(np.random.default_rng(3)).save(tmp_path / "n.npz"))
    assert not hasattr(fresh, "training_data_")


def test_params_must_be_json(tmp_path):
    class Bad(DummyModel):
        def to_dict(self):
            return {"scale": np.float32(1.0), "when": object()}, {}

    register_model(DUMMY_NAME + "_badjson")(Bad)
    with pytest.raises(ValueError, match="not JSON-serialisable"):
        Bad(1.0, "", np.zeros(1), np.zeros(1)).save(tmp_path / "x.npz")


def test_registry_refuses_a_second_class_under_the_same_name():
    assert MODEL_REGISTRY[DUMMY_NAME] is DummyModel
    with pytest.raises(ValueError, match="already registered"):
        register_model(DUMMY_NAME)(type("Other", (), {}))
    assert MODEL_REGISTRY[DUMMY_NAME] is DummyModel
    # registering the same class again is harmless
    assert register_model(DUMMY_NAME)(DummyModel) is DummyModel


# --- what save refuses -------------------------------------------------------------
def test_save_rejects_unregistered_classes(tmp_path):
    class NotAModel:
        def to_dict(self):
            return {}, {}

    with pytest.raises(ValueError, match="not a registered lfdkit model"):
        save_model(NotAModel(), tmp_path / "x.npz")


def test_save_rejects_object_arrays_and_reserved_names(tmp_path):
    model = _model(np.random.default_rng(2))
    model.counts = np.array([{"a": 1}, None], dtype=object)
    with pytest.raises(ValueError, match="dtype object"):
        model.save(tmp_path / "x.npz")

    class Reserved(DummyModel):
        def to_dict(self):
            return {}, {"__meta__": np.zeros(2)}

    register_model(DUMMY_NAME + "_reserved")(Reserved)
    with pytest.raises(ValueError, match="reserved"):
        Reserved(1.0, "", np.zeros(1), np.zeros(1)).save(tmp_path / "y.npz")
    assert not (tmp_path / "x.npz").exists() and not (tmp_path / "y.npz").exists()


# --- what load refuses -------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "nope.npz")


def test_directory_is_not_a_model(tmp_path):
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(tmp_path)


@pytest.mark.parametrize("content", [b"", b"hello, I am not a model\n" * 10, b"PK\x03\x04garbage"])
def test_garbage_file(tmp_path, content):
    path = tmp_path / "garbage.npz"
    path.write_bytes(content)
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(path)


def test_plain_npy_file(tmp_path):
    path = tmp_path / "array.npz"
    with open(path, "wb") as fh:
        np.save(fh, np.arange(5.0))
    with pytest.raises(ModelFileError, match="single .npy array"):
        load_model(path)


def test_npz_without_metadata(tmp_path):
    path = tmp_path / "plain.npz"
    np.savez(path, weights=np.ones(3))
    with pytest.raises(ModelFileError, match="no '__meta__' entry"):
        load_model(path)


def test_zip_that_is_not_an_npz(tmp_path):
    path = tmp_path / "other.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("readme.txt", "not numpy")
    with pytest.raises(ModelFileError, match="no '__meta__' entry"):
        load_model(path)


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.9, 0.99])
def test_truncated_file(saved, keep):
    path, _ = saved
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(path)


def test_flipped_byte_inside_an_array_is_caught(saved):
    path, model = saved
    data = bytearray(path.read_bytes())
    needle = model.weights.tobytes()[:16]
    at = data.find(needle)
    assert at > 0
    data[at + 3] ^= 0xFF
    path.write_bytes(bytes(data))
    # the zip CRC (or, failing that, our checksum) notices the damage
    with pytest.raises(ModelFileError, match="not a readable|checksum mismatch"):
        load_model(path)


def test_tampered_array_fails_the_checksum(saved):
    path, _ = saved
    meta, arrays = _read(path)
    arrays["weights"] = arrays["weights"].copy()
    arrays["weights"][0, 0] += 1e-12
    _write(path, meta, arrays)
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        load_model(path)


@pytest.mark.parametrize(
    "edit",
    [
        lambda m: m["params"].__setitem__("scale", 123.0),
        lambda m: m["params"]["nested"]["k"].append(4),
        lambda m: m.__setitem__("class", DUMMY_NAME + "_reserved"),
        lambda m: m.__setitem__("training_data", {"data": "lasa:Other"}),
    ],
)
def test_tampered_header_fails_the_checksum(saved, edit):
    path, _ = saved
    meta, arrays = _read(path)
    edit(meta)
    _write(path, meta, arrays)
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        load_model(path)


def test_tampered_dtype_or_shape_fails_the_checksum(saved):
    path, _ = saved
    meta, arrays = _read(path)
    for changed in (arrays["weights"].astype(np.float32), arrays["weights"].reshape(-1)):
        _write(path, meta, dict(arrays, weights=changed))
        with pytest.raises(ModelFileError, match="checksum mismatch"):
            load_model(path)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("format", "some-other-format", "format must be 'lfdkit-model'"),
        ("version", FORMAT_VERSION + 1, "format version 2 is not supported"),
        ("version", None, "format version None is not supported"),
        ("class", "NoSuchModel_xyz", "unknown model class 'NoSuchModel_xyz'"),
        ("class", 42, "unknown model class 42"),
        ("params", [1, 2], "'params' must be a JSON object"),
        ("arrays", "weights", "'arrays' must be a list of names"),
        ("arrays", ["weights", 3], "'arrays' must be a list of names"),
        ("checksum", "0" * 64, "checksum mismatch"),
    ],
)
def test_bad_metadata(saved, key, value, message):
    path, _ = saved
    meta, arrays = _read(path)
    meta[key] = value
    _write(path, meta, arrays, rechecksum=key in ("class", "params"))
    with pytest.raises(ModelFileError, match=message):
        load_model(path)


def test_unknown_class_error_lists_the_known_ones(saved):
    path, _ = saved
    meta, arrays = _read(path)
    meta["class"] = "Missing"
    _write(path, meta, arrays, rechecksum=True)
    with pytest.raises(ModelFileError, match=DUMMY_NAME):
        load_model(path)


@pytest.mark.parametrize("raw", [b"{not json", b"\xff\xfe\x00", b"[1, 2, 3]"])
def test_unreadable_metadata(saved, raw):
    path, _ = saved
    _, arrays = _read(path)
    _write(path, None, arrays, raw_meta=raw)
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file|must be a JSON object"):
        load_model(path)


def test_missing_arrays(saved):
    path, _ = saved
    meta, arrays = _read(path)
    del arrays["counts"]
    _write(path, meta, arrays)
    with pytest.raises(ModelFileError, match=r"arrays \['counts'\] listed in the metadata are missing"):
        load_model(path)


def test_from_dict_failure_is_reported(saved):
    path, _ = saved
    meta, arrays = _read(path)
    del meta["params"]["scale"]
    _write(path, meta, arrays, rechecksum=True)
    with pytest.raises(ModelFileError, match=f"could not rebuild {DUMMY_NAME} .KeyError"):
        load_model(path)


# --- pickles are never loaded --------------------------------------------------------
UNPICKLED: list[str] = []


def _record_unpickling(tag):
    UNPICKLED.append(tag)
    return tag


class Booby:
    """Unpickling this object calls ``_record_unpickling`` (what a malicious pickle would do)."""

    def __reduce__(self):
        return (_record_unpickling, ("ran",))


def test_pickled_object_array_is_never_unpickled(saved):
    path, _ = saved
    meta, arrays = _read(path)
    arrays["weights"] = np.array([Booby(), Booby()], dtype=object)
    _write(path, meta, arrays)  # np.savez pickles object arrays when writing
    UNPICKLED.clear()
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(path)
    assert UNPICKLED == []


def test_pickled_metadata_is_never_unpickled(tmp_path):
    path = tmp_path / "evil.npz"
    with open(path, "wb") as fh:
        np.savez(fh, __meta__=np.array([Booby()], dtype=object))
    UNPICKLED.clear()
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(path)
    assert UNPICKLED == []


def test_pickle_file_is_never_unpickled(tmp_path):
    import pickle

    path = tmp_path / "evil.npz"
    path.write_bytes(pickle.dumps(Booby()))
    UNPICKLED.clear()
    with pytest.raises(ModelFileError, match="not a readable lfdkit model file"):
        load_model(path)
    assert UNPICKLED == []


# --- header and archive safety -----------------------------------------------------------------
def _npy_member(shape, descr="<f8", data=b"") -> bytes:
    """An .npy file whose header claims ``shape`` and whose data is ``data`` (possibly short)."""
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue() + data


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def test_json_nested_100000_deep_is_refused_without_recursing(saved):
    path, _ = saved
    _, arrays = _read(path)
    _write(path, None, arrays, raw_meta=b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(ModelFileError, match=r"nested 100000 deep, over the limit of 64"):
        load_model(path)


def test_brackets_inside_strings_do_not_count_as_nesting(tmp_path):
    model = _model(np.random.default_rng(5))
    model.label = "[[[[{{{{" * 50
    back = load_model(model.save(tmp_path / "m.npz"))
    assert back.label == model.label


def test_oversized_json_header_is_refused(saved):
    path, _ = saved
    meta, arrays = _read(path)
    meta["params"]["padding"] = "x" * (2**20)
    _write(path, meta, arrays)
    with pytest.raises(ModelFileError, match=r"JSON header has 1,048,\d{3} bytes, over the limit of 1,048,576"):
        load_model(path)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("version", True, "format version True is not supported"),
        ("version", 1.0, "format version 1.0 is not supported"),
        ("version", "1", "format version '1' is not supported"),
        ("class", ["x"], r"unknown model class \['x'\] \('class' must be a string, got list\)"),
        ("params", "x", "'params' must be a JSON object, got str"),
        ("arrays", ["weights", "weights", "counts"], "'arrays' must be a list of names, each once"),
        ("arrays", {"weights": 1}, "'arrays' must be a list of names"),
        ("checksum", 5, "'checksum' must be a string"),
        ("training_data", [1], "'training_data' must be a JSON object or null"),
    ],
)
def test_header_member_types_are_checked(saved, key, value, message):
    path, _ = saved
    meta, arrays = _read(path)
    meta[key] = value
    _write(path, meta, arrays, rechecksum=key != "checksum")
    with pytest.raises(ModelFileError, match=message):
        load_model(path)


def test_raw_zip_member_meta_is_refused(tmp_path):
    for name in ("__meta__", "__meta__.npy"):
        path = _zip(tmp_path / "raw.npz", {name: json.dumps({"format": FORMAT_NAME}).encode()})
        with pytest.raises(ModelFileError, match=f"raw.npz is not a readable lfdkit model file .member '{name}' is not"):
            load_model(path)


def test_meta_of_the_wrong_dtype_is_refused(tmp_path):
    path = tmp_path / "m.npz"
    np.savez(path, __meta__=np.arange(3.0))
    with pytest.raises(ModelFileError, match=r"'__meta__' must be a 1-D uint8 array of UTF-8 JSON, got float64"):
        load_model(path)


@pytest.mark.parametrize("shape", [(100_000_000_000, 2), (2**62, 2**62)])
def test_huge_array_claimed_by_a_header_is_refused_before_allocation(saved, shape):
    path, _ = saved
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("huge.npy", _npy_member(shape))
    with pytest.raises(ModelFileError, match=r"array 'huge' of shape .* over the limit of 1,073,741,824 bytes"):
        load_model(path)


def test_max_bytes_is_overridable(saved):
    path, model = saved
    with pytest.raises(ModelFileError, match="over the limit of 100 bytes"):
        load_model(path, max_bytes=100)
    assert load_model(path, max_bytes=10_000).label == model.label


def test_header_that_disagrees_with_the_member_size_is_refused(saved):
    path, _ = saved
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("short.npy", _npy_member((10,), data=b"\x00" * 16))
    with pytest.raises(ModelFileError, match=r"member 'short.npy' holds 16 data bytes, its header claims 80"):
        load_model(path)


def test_structured_dtype_is_refused(saved):
    path, _ = saved
    meta, arrays = _read(path)
    arrays["weights"] = np.zeros(2, dtype=[("a", "<f8"), ("b", "<i4")])
    _write(path, meta, arrays)
    with pytest.raises(ModelFileError, match=r"array 'weights' has dtype .* which only a pickle could hold"):
        load_model(path)


def test_arrays_not_listed_in_the_header_are_refused(saved):
    path, _ = saved
    meta, arrays = _read(path)
    _write(path, meta, dict(arrays, stowaway=np.ones(2)))
    with pytest.raises(ModelFileError, match=r"arrays \['stowaway'\] are in the file but not listed"):
        load_model(path)


def test_save_is_atomic_and_keeps_no_temporary(tmp_path):
    path = _model(np.random.default_rng(6)).save(tmp_path / "m.npz")
    _model(np.random.default_rng(7)).save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def test_a_pipe_is_refused_without_blocking(tmp_path):
    import os

    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_model(fifo)
