"""
A finished run's logs as the reports read them, stored compressed or not: ``progress.csv``, ``monitor.csv`` and the
per-env Monitor files may be ``.gz`` (``benchmark compress``); ``evaluations.npz`` is never compressed.
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from sb3_trpo_replay.atomic import atomic_path

#: A run folder's logs: SB3's log of each iteration, the training episodes, the periodic evaluations
PROGRESS_FILE = "progress.csv"
MONITOR_FILE = "monitor.csv"
EVALUATIONS_FILE = "evaluations.npz"
#: The CPU that ran a run, written by docs/benchmarks/paper8/collect.py as it copies the run
MACHINE_FILE = "machine.json"
#: The logs of a run folder that ``compress_run`` stores as ``.gz`` (glob patterns relative to the folder)
COMPRESSED_LOGS = (PROGRESS_FILE, MONITOR_FILE, "monitor/*.monitor.csv")


def read_machine(run_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The CPU of a run's ``machine.json`` (the evaluation's runs have one: docs/benchmarks/paper8/collect.py)."""
    path = Path(run_dir) / MACHINE_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def find_log(path: str | os.PathLike[str]) -> Path | None:
    """``path`` if it exists, else its compressed copy ``path.gz`` if that exists, else ``None``."""
    path = Path(path)
    compressed = path.with_name(path.name + ".gz")
    return path if path.is_file() else compressed if compressed.is_file() else None


def read_progress(run_dir: str | os.PathLike[str]):  # type: ignore[no-untyped-def]
    """A run folder's SB3 ``progress.csv`` (or its ``.gz``) as a data frame; ``None`` if the run has neither."""
    import pandas as pd

    found = find_log(Path(run_dir) / PROGRESS_FILE)
    return None if found is None else pd.read_csv(found)


def read_evaluations(run_dir: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """The steps of a run folder's periodic evaluations (``evaluations.npz``) and their returns, a row of episodes each."""
    path = Path(run_dir) / EVALUATIONS_FILE
    if not path.is_file():
        return None
    with np.load(path) as data:
        return data["timesteps"], data["results"]


def load_monitor(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """
    The environment steps at the end of each training episode of a run's ``monitor.csv`` (or its ``.gz``), and its
    return, read by SB3's own ``load_results`` (a compressed file is unpacked into a temporary folder first).
    """
    from stable_baselines3.common.monitor import load_results

    found = find_log(path)
    if found is None:
        raise FileNotFoundError(f"no {Path(path).name} (nor .gz) in {Path(path).parent}")
    if found.suffix != ".gz":
        return by_step(load_results(str(found.parent)))  # the only *monitor.csv file of the run's folder
    with tempfile.TemporaryDirectory() as folder:
        with gzip.open(found, "rb") as source, open(Path(folder) / found.stem, "wb") as target:
            shutil.copyfileobj(source, target)
        return by_step(load_results(folder))


def by_step(episodes: Any) -> tuple[np.ndarray, np.ndarray]:
    """The steps at the end of each episode of a Monitor data frame and its return, in order of steps."""
    returns = episodes["r"].to_numpy(dtype=np.float64)
    steps = episodes["steps"].to_numpy(dtype=np.float64) if "steps" in episodes else np.zeros(0)
    order = np.argsort(steps, kind="stable")
    return steps[order], returns[order]


def compress_run(run_dir: str | os.PathLike[str]) -> list[Path]:
    """
    Replace a run folder's :data:`COMPRESSED_LOGS` by ``.gz`` files (reproducible bytes: no name, time 0); return
    the files compressed. Each ``.gz`` is written whole before its plain file is removed.
    """
    done = []
    for pattern in COMPRESSED_LOGS:
        for path in sorted(Path(run_dir).glob(pattern)):
            target = path.with_name(path.name + ".gz")
            with atomic_path(target) as partial, open(path, "rb") as source, open(partial, "wb") as raw:
                with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=9) as packed:
                    shutil.copyfileobj(source, packed)
            path.unlink()
            done.append(target)
    return done
