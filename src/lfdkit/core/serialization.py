"""Models on disk: JSON metadata + NPZ arrays, a format version and a class registry.

A model file is a single ``.npz`` archive (``np.savez``) holding

* ``__meta__``: a UTF-8 JSON document ``{"format": "lfdkit-model", "version": 1,
  "class": NAME, "params": {...}, "arrays": [names], "checksum": SHA256,
  "training_data": {"data": DATA, "demos": ..., "subsample": ...} or null}``;
* one entry per array named in ``arrays``.

Saving writes through :func:`lfdkit.core.files.atomic_write` (a temporary file beside the target,
flushed, ``fsync``ed and ``os.replace``d), so a failed save never destroys the previous file.

Loading reads the archive with :func:`lfdkit.core.files.read_npz`: every member must be an ``.npy``
array of a plain dtype whose header agrees with its size, and the arrays together must fit in
``max_bytes`` (:data:`MAX_MODEL_BYTES` by default), all checked before any data is read.  The JSON
header is bounded in size (:data:`MAX_HEADER_BYTES`) and nesting depth (:data:`MAX_HEADER_DEPTH`,
counted without recursing) and its members are type-checked.  Loading then looks ``NAME`` up in
:data:`MODEL_REGISTRY` (filled by the :func:`register_model` decorator when a model's module is
imported; :func:`lfdkit.io.load` imports every model family first), checks the SHA-256 of the
arrays and header against the stored checksum, and calls ``cls.from_dict(params, arrays)``.  Every
failure is a :class:`ModelFileError` (a ``ValueError``) naming the file and the broken condition.
It never unpickles and never imports a module named in the file.

A model class takes part by defining::

    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]   # JSON params, arrays
    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> Self
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.core.files import ArchiveError, atomic_write, check_output_path, json_nesting_depth, read_npz

__all__ = [
    "MODEL_REGISTRY",
    "register_model",
    "save_model",
    "load_model",
    "ModelFileError",
    "FORMAT_VERSION",
    "MAX_MODEL_BYTES",
    "MAX_HEADER_BYTES",
    "MAX_HEADER_DEPTH",
]

FORMAT_VERSION = 1
FORMAT_NAME = "lfdkit-model"
MODEL_REGISTRY: dict[str, type] = {}

MAX_MODEL_BYTES = 2**30
"""Default cap (1 GiB) on the bytes of a model file's arrays, checked from their headers before reading."""
MAX_HEADER_BYTES = 2**20
"""Cap (1 MiB) on the size of a model file's JSON header."""
MAX_HEADER_DEPTH = 64
"""Cap on the nesting depth of ``[`` / ``{`` in a model file's JSON header (checked without recursing)."""



class ModelFileError(ValueError):
    """A model file is missing, malformed, truncated, tampered with or of an unknown class."""


def register_model(name: str) -> Callable[[type], type]:
    """Class decorator: make ``cls`` loadable under ``name`` and give it ``save(path)``."""

    def deco(cls: type) -> type:
        if name in MODEL_REGISTRY and MODEL_REGISTRY[name] is not cls:
            raise ValueError(f"model class name {name!r} is already registered to {MODEL_REGISTRY[name]}")
        MODEL_REGISTRY[name] = cls
        cls._registry_name = name

        def save(self, path: str | Path) -> Path:
            """Save the fitted model to ``path`` (``.npz``); load it with ``lfdkit.load``."""
            return save_model(self, path)

        if "save" not in cls.__dict__:
            cls.save = save
        return cls

    return deco


def _checksum(arrays: dict[str, np.ndarray], header: dict) -> str:
    """SHA-256 over the arrays and the JSON header (class, params, training data)."""
    h = hashlib.sha256()
    h.update(json.dumps(header, sort_keys=True).encode("utf-8"))
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_model(model: Any, path: str | Path) -> Path:
    """Write ``model`` (a registered class) to ``path``; ``.npz`` is appended when missing.

    The path is checked first (:func:`lfdkit.core.files.check_output_path`: a folder, a device or an
    unwritable folder raises :class:`~lfdkit.core.files.OutputPathError`, a ``ValueError``), then the
    file is written through :func:`lfdkit.core.files.atomic_write`: a save that fails part-way (a
    full disk, a size limit, Ctrl-C) leaves the previous file as it was, and of concurrent saves to
    one path one complete file wins.
    """
    name = getattr(type(model), "_registry_name", None)
    if name is None:
        raise ValueError(f"{type(model).__name__} is not a registered lfdkit model and cannot be saved")
    params, arrays = model.to_dict()
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrays.items():
        if v.dtype == object:
            raise ValueError(f"array {k!r} of {name} has dtype object; only numeric arrays can be saved")
        if k == "__meta__":
            raise ValueError("array name '__meta__' is reserved")
    header = {"class": name, "params": params, "training_data": getattr(model, "training_data_", None)}
    try:
        json.dumps(header)
    except TypeError as exc:
        raise ValueError(f"parameters of {name} are not JSON-serialisable: {exc}") from None
    meta = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        **header,
        "arrays": sorted(arrays),
        "checksum": _checksum(arrays, header),
    }
    path = check_output_path(path, suffix=".npz")  # not a folder, not a device, a writable folder
    meta_text = json.dumps(meta).encode("utf-8")
    if len(meta_text) > MAX_HEADER_BYTES or json_nesting_depth(meta_text.decode("utf-8")) > MAX_HEADER_DEPTH:
        raise ValueError(
            f"the JSON header of {name} exceeds {MAX_HEADER_BYTES:,} bytes or {MAX_HEADER_DEPTH} levels of nesting "
            "and could not be loaded back"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:  # a temporary file beside path, fsynced, then os.replace'd
        np.savez(fh, __meta__=np.frombuffer(meta_text, dtype=np.uint8), **arrays)
    return path


def _read_meta(path: Path, raw: np.ndarray) -> dict:
    """The JSON header from the ``__meta__`` array, with its size, depth and member types checked."""
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise ModelFileError(f"{path}: '__meta__' must be a 1-D uint8 array of UTF-8 JSON, got {raw.dtype} {raw.shape}")
    if raw.size > MAX_HEADER_BYTES:
        raise ModelFileError(f"{path}: the JSON header has {raw.size:,} bytes, over the limit of {MAX_HEADER_BYTES:,}")
    try:
        text = raw.tobytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(f"{path} is not a readable lfdkit model file (header is not UTF-8: {exc})") from None
    depth = json_nesting_depth(text)
    if depth > MAX_HEADER_DEPTH:
        raise ModelFileError(f"{path}: the JSON header is nested {depth} deep, over the limit of {MAX_HEADER_DEPTH}")
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f"{path} is not a readable lfdkit model file (header: {type(exc).__name__}: {exc})") from None
    if not isinstance(meta, dict):
        raise ModelFileError(f"{path}: metadata must be a JSON object, got {type(meta).__name__}")
    if meta.get("format") != FORMAT_NAME:
        raise ModelFileError(f"{path}: format must be {FORMAT_NAME!r}, got {meta.get('format')!r:.100}")
    version = meta.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: format version {version!r:.100} is not supported (this lfdkit reads the integer {FORMAT_VERSION})"
        )
    names = meta.get("arrays")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
        raise ModelFileError(f"{path}: metadata 'arrays' must be a list of names, each once, got {names!r:.200}")
    if "__meta__" in names:
        raise ModelFileError(f"{path}: metadata 'arrays' must not name the reserved '__meta__'")
    if not isinstance(meta.get("checksum"), str):
        raise ModelFileError(f"{path}: metadata 'checksum' must be a string, got {meta.get('checksum')!r:.100}")
    training = meta.get("training_data")
    if training is not None and not isinstance(training, dict):
        raise ModelFileError(f"{path}: metadata 'training_data' must be a JSON object or null, got {training!r:.100}")
    return meta


def load_model(path: str | Path, *, max_bytes: int = MAX_MODEL_BYTES) -> Any:
    """Load a model written by ``model.save(path)``.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` model file.
    max_bytes : int, default :data:`MAX_MODEL_BYTES`
        The most bytes the file's arrays may take, checked from their ``.npy`` headers before any is
        read.

    Returns
    -------
    model
        An instance of the registered class named in the file.

    Raises
    ------
    ModelFileError
        For every failure, naming the file and the broken condition: the file does not exist, is not
        an lfdkit model (a bare ``.npy``, not a zip, a member that is not an ``.npy`` array, an object
        dtype), is truncated or damaged (zip CRC, header sizes), its arrays exceed ``max_bytes``, its
        JSON header exceeds :data:`MAX_HEADER_BYTES` or :data:`MAX_HEADER_DEPTH` or has members of the
        wrong type (``version`` must be the integer :data:`FORMAT_VERSION`, ``class`` a string,
        ``params`` an object, ``arrays`` a list of names), it fails its checksum, names a class that
        is not registered, or the class cannot rebuild itself from it.
    """
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"model file {str(path)!r} does not exist")
    if path.is_dir():
        raise ModelFileError(f"{path} is not a readable lfdkit model file (it is a folder)")
    if not path.is_file():
        raise ModelFileError(f"{path} is not a readable lfdkit model file (not a regular file: a device or a pipe)")
    try:
        members = read_npz(path, max_bytes=max_bytes)
    except ArchiveError as exc:
        if exc.names is not None and "__meta__" not in exc.names:
            raise ModelFileError(f"{path} is not an lfdkit model file (no '__meta__' entry)") from None
        if "single .npy array" in str(exc):
            raise ModelFileError(f"{path} is not an lfdkit model file (a single .npy array, not an .npz archive)") from None
        raise ModelFileError(f"{path} is not a readable lfdkit model file ({exc})") from None
    if "__meta__" not in members:
        raise ModelFileError(f"{path} is not an lfdkit model file (no '__meta__' entry)")
    meta = _read_meta(path, members["__meta__"])
    names = meta["arrays"]
    missing = [n for n in names if n not in members]
    if missing:
        raise ModelFileError(f"{path}: arrays {missing} listed in the metadata are missing")
    extra = sorted(set(members) - set(names) - {"__meta__"})
    if extra:
        raise ModelFileError(f"{path}: arrays {extra} are in the file but not listed in the metadata")
    arrays = {n: members[n] for n in names}
    header = {k: meta.get(k) for k in ("class", "params", "training_data")}
    try:
        checksum = _checksum(arrays, header)
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"{path}: the header cannot be checksummed ({type(exc).__name__}: {exc})") from None
    if meta["checksum"] != checksum:
        raise ModelFileError(f"{path}: checksum mismatch, the file was modified or damaged")
    name = meta.get("class")
    cls = MODEL_REGISTRY.get(name) if isinstance(name, str) else None
    if cls is None:
        kind = "" if isinstance(name, str) else f" ('class' must be a string, got {type(name).__name__})"
        raise ModelFileError(
            f"{path}: unknown model class {name!r}{kind}; known classes: {sorted(MODEL_REGISTRY)}"
        )
    params = meta.get("params")
    if not isinstance(params, dict):
        raise ModelFileError(f"{path}: metadata 'params' must be a JSON object, got {type(params).__name__}")
    try:
        model = cls.from_dict(params, arrays)
    except (KeyError, ValueError, TypeError, IndexError, AttributeError, ArithmeticError) as exc:
        raise ModelFileError(f"{path}: could not rebuild {name} ({type(exc).__name__}: {exc})") from None
    training = meta.get("training_data")
    if isinstance(training, dict):
        model.training_data_ = training
    return model
