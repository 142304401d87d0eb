"""
Crash-safe file writes: write to a temporary name in the same folder, flush it to disk, then rename it over the
target. Every file of the package that readers take as complete (models, checkpoints, a benchmark run's
``summary.json``: the marker that the run is done) is written this way; :func:`json_safe` makes any value
JSON-compatible.
"""

import json
import os
import pathlib
import shutil
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

__all__ = ["atomic_path", "json_safe", "write_json_atomic"]


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
    """
    Yield a temporary path beside ``path``; when the block succeeds, the temporary file (or folder) is
    flushed to disk and renamed to ``path`` in one step (``os.replace``). A process killed inside the block
    leaves ``path`` as it was (only a ``.tmp-*`` leftover, which readers ignore); an exception removes the
    temporary file.
    """
    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    unique = f"{os.getpid()}-{uuid.uuid4().hex[:8]}"  # (a pid alone repeats: a restarted container, two threads)
    tmp = target.with_name(f".{target.name}.tmp-{unique}")
    try:
        yield tmp
        _fsync(tmp)
        if tmp.is_dir() and target.is_dir():
            # os.replace cannot replace a non-empty folder: move the old one aside first
            old = target.with_name(f".{target.name}.old-{unique}")
            os.replace(target, old)
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
        _fsync_dir(target.parent)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> None:
    """
    Write JSON (indented, in the data's key order) with :func:`atomic_path`: the file is either absent, as it
    was, or complete and on disk.

    :param path: the destination
    :param data: JSON-compatible data (see :func:`json_safe`)
    """
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")


def json_safe(value: Any) -> Any:
    """
    Make a value JSON- (and ``yaml.safe_dump``-) compatible: tuples and sets become lists, numpy values Python
    numbers, non-finite floats strings, classes ``module.Name``, paths strings, other objects their ``repr``.

    :param value: any value
    :return: the converted value
    """
    if isinstance(value, dict):
        return {str(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple | set):
        return [json_safe(item) for item in value]
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if np.isfinite(value) else str(value)
    if isinstance(value, np.generic):
        return json_safe(value.item())
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    text = repr(value)
    attributes = getattr(value, "__dict__", None)
    if " at 0x" in text and isinstance(attributes, dict):
        # e.g. SB3 schedules: show their parameters instead of an address
        simple = {key: item for key, item in attributes.items() if isinstance(item, bool | int | float | str)}
        text = f"{type(value).__name__}({', '.join(f'{key}={item!r}' for key, item in simple.items())})"
    return text


def _fsync(path: pathlib.Path) -> None:
    files = [p for p in path.rglob("*") if p.is_file()] if path.is_dir() else [path]
    for file in files:
        with open(file, "rb") as handle:
            os.fsync(handle.fileno())
    if path.is_dir():
        _fsync_dir(path)


def _fsync_dir(path: pathlib.Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. platforms without directory file descriptors
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)
