"""Models on disk: JSON metadata + NPZ arrays, a format version and a class registry.

A model file is a single ``.npz`` archive (``np.savez``) holding

* ``__meta__``: a UTF-8 JSON document ``{"format": "lfdkit-model", "version": 1,
  "class": NAME, "params": {...}, "arrays": [names], "checksum": SHA256,
  "training_data": {"data": DATA, "demos": ..., "subsample": ...} or null}``;
* one entry per array named in ``arrays``.

Loading looks ``NAME`` up in :data:`MODEL_REGISTRY` (filled by the
:func:`register_model` decorator when a model's module is imported; :func:`lfdkit.io.load`
imports every model family first), checks the
SHA-256 of the arrays and header against the stored checksum, and calls
``cls.from_dict(params, arrays)``.  It never unpickles (``allow_pickle=False``)
and never imports a module named in the file.

A model class takes part by defining::

    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]   # JSON params, arrays
    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> Self
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MODEL_REGISTRY", "register_model", "save_model", "load_model", "ModelFileError", "FORMAT_VERSION"]

FORMAT_VERSION = 1
FORMAT_NAME = "lfdkit-model"
MODEL_REGISTRY: dict[str, type] = {}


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
    """Write ``model`` (a registered class) to ``path``; ``.npz`` is appended when missing."""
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
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    meta_bytes = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, __meta__=meta_bytes, **arrays)
    return path


def load_model(path: str | Path) -> Any:
    """Load a model written by ``model.save(path)``.

    Raises
    ------
    ModelFileError
        When the file does not exist, is not an lfdkit model, is truncated or
        damaged, fails its checksum, has an unsupported version or names a
        class that is not registered.
    """
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"model file {str(path)!r} does not exist")
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):  # a bare .npy array, not an archive
            raise ModelFileError(f"{path} is not an lfdkit model file (a single .npy array, not an .npz archive)")
        with loaded as npz:
            if "__meta__" not in npz.files:
                raise ModelFileError(f"{path} is not an lfdkit model file (no '__meta__' entry)")
            meta = json.loads(npz["__meta__"].tobytes().decode("utf-8"))
            if not isinstance(meta, dict):
                raise ModelFileError(f"{path}: metadata must be a JSON object")
            names = meta.get("arrays")
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                raise ModelFileError(f"{path}: metadata 'arrays' must be a list of names")
            missing = [n for n in names if n not in npz.files]
            if missing:
                raise ModelFileError(f"{path}: arrays {missing} listed in the metadata are missing")
            arrays = {n: npz[n] for n in names}
    except ModelFileError:
        raise
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{path} is not a readable lfdkit model file ({type(exc).__name__}: {exc})") from None
    if meta.get("format") != FORMAT_NAME:
        raise ModelFileError(f"{path}: format must be {FORMAT_NAME!r}, got {meta.get('format')!r}")
    if meta.get("version") != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: format version {meta.get('version')!r} is not supported (this lfdkit reads {FORMAT_VERSION})"
        )
    header = {k: meta.get(k) for k in ("class", "params", "training_data")}
    if meta.get("checksum") != _checksum(arrays, header):
        raise ModelFileError(f"{path}: checksum mismatch, the file was modified or damaged")
    name = meta.get("class")
    cls = MODEL_REGISTRY.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ModelFileError(f"{path}: unknown model class {name!r}; known classes: {sorted(MODEL_REGISTRY)}")
    params = meta.get("params")
    if not isinstance(params, dict):
        raise ModelFileError(f"{path}: metadata 'params' must be a JSON object")
    try:
        model = cls.from_dict(params, arrays)
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise ModelFileError(f"{path}: could not rebuild {name} ({type(exc).__name__}: {exc})") from None
    training = meta.get("training_data")
    if isinstance(training, dict):
        model.training_data_ = training
    return model
