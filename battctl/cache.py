"""On-disk cache of expensive results, keyed by a hash of everything that affects them.

Maps and identified models take minutes to build from the full model; they are stored as
``.npz`` files (arrays plus a JSON metadata record: parameters, grids, battctl version) under
``$BATTCTL_CACHE`` (default ``~/.cache/battctl``).  The key is a SHA-256 of a canonical
encoding of the inputs: dataclasses field by field, arrays by dtype, shape and bytes, floats
by their exact representation -- so a changed parameter always misses.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import __version__ as _version  # noqa: F401  (kept in metadata)


def cache_dir() -> Path:
    """The cache folder: ``$BATTCTL_CACHE`` or ``~/.cache/battctl``."""
    return Path(os.environ.get("BATTCTL_CACHE", Path.home() / ".cache" / "battctl"))


#: Field metadata of a dataclass field added after keys were published (shipped maps carry theirs):
#: at its default the field is left out of the key, so the keys of existing results stay valid.
OMIT_DEFAULT = {"cache_key": "omit_default"}


def _feed(h, obj: Any) -> None:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dc:{type(obj).__module__}.{type(obj).__qualname__}(".encode())
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if f.metadata.get("cache_key") == "omit_default" and v == f.default:
                continue
            h.update(f.name.encode() + b"=")
            _feed(h, v)
        h.update(b")")
    elif callable(getattr(obj, "cache_token", None)):   # a tabulated curve (battctl.params.curves)
        h.update(b"tok:")
        _feed(h, obj.cache_token())
    elif isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"nd:{a.dtype.str}:{a.shape}:".encode())
        h.update(a.tobytes())
    elif isinstance(obj, (bool, np.bool_)):
        h.update(b"b1" if obj else b"b0")
    elif isinstance(obj, (int, np.integer)):
        h.update(f"i:{int(obj)}".encode())
    elif isinstance(obj, (float, np.floating)):
        h.update(f"f:{float(obj).hex()}".encode())
    elif isinstance(obj, str):
        h.update(b"s:" + obj.encode() + b"\0")
    elif obj is None:
        h.update(b"none")
    elif isinstance(obj, Mapping):
        h.update(b"map{")
        for k in sorted(obj, key=str):
            _feed(h, str(k))
            _feed(h, obj[k])
        h.update(b"}")
    elif isinstance(obj, (list, tuple)):
        h.update(f"seq{len(obj)}[".encode())
        for x in obj:
            _feed(h, x)
        h.update(b"]")
    else:
        raise TypeError(f"cannot hash an object of type {type(obj).__name__} for the cache key")


def key(*parts: Any) -> str:
    """SHA-256 hex digest of ``parts`` (dataclasses, arrays, numbers, strings, dicts, sequences)."""
    h = hashlib.sha256()
    for p in parts:
        _feed(h, p)
    return h.hexdigest()


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if callable(getattr(obj, "cache_token", None)):
        return repr(obj)
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(x) for x in obj]
    return obj


def save(path: os.PathLike, arrays: Mapping[str, np.ndarray], metadata: Mapping[str, Any]) -> Path:
    """Write ``arrays`` and ``metadata`` to ``path`` (.npz) atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(_jsonable(metadata))
    meta.setdefault("battctl_version", _version)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
    os.close(fd)
    try:
        np.savez(tmp, __metadata__=np.array(json.dumps(meta)), **{k: np.asarray(v) for k, v in arrays.items()})
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def load(path: os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a file written by :func:`save`: (arrays, metadata)."""
    with np.load(Path(path), allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files if k != "__metadata__"}
        meta = json.loads(str(f["__metadata__"])) if "__metadata__" in f.files else {}
    return arrays, meta


def cached_path(kind: str, digest: str) -> Path:
    """Where the cache keeps an object of ``kind`` with key ``digest``."""
    if not kind.isidentifier():
        raise ValueError(f"kind: {kind!r} must be a plain identifier")
    return cache_dir() / kind / f"{digest}.npz"
