"""Test helpers shared by the model-file tests: tamper with a saved model and keep its checksum valid.

A file edited this way passes the checksum, so what refuses it on load is the model's own
``from_dict`` checks (the point of those tests).
"""

import json

import numpy as np

from lfdkit.core.serialization import _checksum


def rewrite(src, dst, arrays=None, params=None):
    """Copy the model file ``src`` to ``dst`` with edited arrays/params and a recomputed, valid checksum.

    ``arrays`` maps a member name to a function of a copy of the array (or None: drop the member);
    ``params`` maps a parameter name to its new value (or ``KeyError``: drop the parameter).
    """
    with np.load(src) as z:
        members = {k: z[k] for k in z.files}
    meta = json.loads(members.pop("__meta__").tobytes().decode("utf-8"))
    for k, fn in (arrays or {}).items():
        if fn is None:
            del members[k]
        else:
            members[k] = fn(members[k].copy())
    for k, v in (params or {}).items():
        if v is KeyError:
            del meta["params"][k]
        else:
            meta["params"][k] = v
    header = {k: meta.get(k) for k in ("class", "params", "training_data")}
    meta["arrays"], meta["checksum"] = sorted(members), _checksum(members, header)
    np.savez(dst, __meta__=np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8), **members)
    return dst


def set_entry(index, value):
    """An array edit for :func:`rewrite`: ``a[index] = value``."""

    def edit(a):
        a[index] = value
        return a

    return edit
