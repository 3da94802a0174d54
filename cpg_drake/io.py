"""Atomic, plain-text file I/O (JSON, YAML text, npz without pickle)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def _AtomicWrite(path, write_fn, mode="w"):
    """Writes through a temporary file in the same directory, then renames,
    so that a reader never sees a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=".tmp")
    # mkstemp makes the file 0600; give it the usual umask-based mode.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as f:
            write_fn(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _JsonDefault(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def WriteJsonAtomic(path, data) -> None:
    """Writes ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, default=_JsonDefault, allow_nan=True)
    _AtomicWrite(path, lambda f: f.write(text + "\n"))


def WriteTextAtomic(path, text: str) -> None:
    """Writes ``text``, atomically."""
    _AtomicWrite(path, lambda f: f.write(text))


def WriteNpzAtomic(path, **arrays) -> None:
    """Writes an uncompressed-object-free npz archive, atomically."""
    for name, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"npz entry {name!r} has dtype=object; only "
                            f"numeric arrays are stored (no pickle)")
    _AtomicWrite(path, lambda f: np.savez(f, **arrays), mode="wb")


def ReadText(path, what: str = "file") -> str:
    """Reads a text file with an error that names the file and the problem."""
    path = Path(path)
    try:
        return path.read_text()
    except FileNotFoundError:
        raise ValueError(f"{what} not found: {path}") from None
    except OSError as e:
        raise ValueError(f"cannot read {what} {path}: {e}") from None


def ReadJson(path, what: str = "file"):
    """Reads JSON with an error that names the file and the problem."""
    path = Path(path)
    text = ReadText(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{what} {path} is not valid JSON (truncated or "
                         f"corrupt?): {e}") from None


def ReadNpz(path, what: str = "file", required=()):
    """Loads an npz archive with allow_pickle=False and checks its keys."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{what} not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except Exception as e:  # zipfile.BadZipFile, ValueError, OSError, ...
        raise ValueError(f"{what} {path} is truncated or corrupt: "
                         f"{type(e).__name__}: {e}") from None
    missing = [k for k in required if k not in out]
    if missing:
        raise ValueError(f"{what} {path} is missing arrays {missing}")
    return out
