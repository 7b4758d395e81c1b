"""The run directory: where a run writes, what it holds, and refusing to clobber an earlier run.

A run directory is self-describing (``case.toml``, ``run.log``, ``summary.json``, the frames, the
checkpoint, gauges, and what the post-processing commands add under ``post/``). This room knows its
layout; the observers write into it and :mod:`pysphysics.runner` decides when.
"""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

from . import __version__
from .io.files import atomic_write_text


class RunDirectoryError(ValueError):
    """The run directory cannot be used as asked (it holds a run, or is not writable)."""


RUN_MARKERS = ("particles.pvd", "checkpoint.npz", "summary.json")


# Everything a run and the post-processing commands write into a run directory: what
# ``--overwrite`` clears, so no stale frame, gauge record or post-processing output of the earlier
# run is shown with the new one.
RUN_FILES = RUN_MARKERS + ("case.toml", "run.log", "failure_last_good.vtu", "failure_offending.vtu")
RUN_FOLDERS = ("particles", "gauges", "post")


def run_directory(case, out: str | os.PathLike | None = None) -> Path:
    if out:
        return Path(out)
    if case.output.directory:
        return Path(case.output.directory)
    return Path("runs") / case.case.name


def check_run_directory(run_dir: Path, overwrite: bool):
    """Refuse a run directory that holds a run (unless ``overwrite``) or cannot be made; changes
    nothing on disk, so a case refused after this leaves the directory as it was."""
    held = [m for m in RUN_MARKERS if (run_dir / m).exists()]
    if held and not overwrite:
        raise RunDirectoryError(
            f"run directory {run_dir} already holds a run ({', '.join(held)}): pass --overwrite to "
            f"replace it, --restart {run_dir} to continue it, or --out DIR for a new one")
    existing = run_dir
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise RunDirectoryError(f"cannot write to run directory {run_dir}: {existing} is not a "
                                "writable directory")


def prepare_run_directory(run_dir: Path, overwrite: bool):
    """Make the run directory (see :func:`check_run_directory`) and, with ``overwrite``, clear
    everything the earlier run and its post-processing wrote (:data:`RUN_FILES`,
    :data:`RUN_FOLDERS`, temporary files)."""
    import shutil

    check_run_directory(run_dir, overwrite)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / ".write_test"
        probe.write_text("")
        probe.unlink()
        if overwrite:
            for name in RUN_FOLDERS:
                if (run_dir / name).is_dir():
                    shutil.rmtree(run_dir / name)
            for f in [run_dir / m for m in RUN_FILES] + list(run_dir.glob(".*.tmp")):
                if f.is_file():
                    f.unlink()
    except OSError as e:
        raise RunDirectoryError(f"cannot write to run directory {run_dir}: "
                                f"{e.strerror or e}") from None


def write_json(path: Path, data: dict):
    atomic_write_text(path, json.dumps(data, indent=2, default=float) + "\n")


def environment_info(threads: int) -> dict:
    import numba

    from .jit import threading_layer

    return {
        "pysphysics": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
        "threads": threads,
        "threading_layer": threading_layer(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", ""),
        # libgomp's spin before the sleep: x1.26 on small cases on a quiet machine, x0.5 beside
        # other jobs (docs/performance.md, "Threads on a shared machine")
        "gomp_spincount": os.environ.get("GOMP_SPINCOUNT", ""),
    }
