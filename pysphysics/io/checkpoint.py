"""Checkpoints: the complete state of a run, to restart from.

One file, ``<run>/checkpoint.npz``, replaced atomically: the new state is written to a temporary
file in the same directory, flushed to disk, then renamed over the old one, so a run killed while
writing leaves the previous checkpoint intact (``os.replace`` is atomic on POSIX file systems).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .files import atomic_write

CHECKPOINT = "checkpoint.npz"
FORMAT = 1


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable or does not belong to this case."""


def write_checkpoint(run_dir, arrays: dict, meta: dict) -> Path:
    """Write particle ``arrays`` and JSON-able ``meta`` (time, step, integrator state, ...)."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    payload["__meta__"] = np.frombuffer(json.dumps({"format": FORMAT, **meta}).encode(), dtype=np.uint8)
    atomic_write(path, lambda f: np.savez(f, **payload), binary=True, fsync=True)
    return path


def read_checkpoint(run_dir):
    """Return ``(arrays, meta)`` of the checkpoint in ``run_dir``."""
    path = Path(run_dir) / CHECKPOINT
    if not path.is_file():
        raise CheckpointError(f"no checkpoint to restart from: {path} does not exist (a run writes "
                              "one every output.checkpoint_every frames, at its end and when a "
                              "signal stops it)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if k != "__meta__"}
            meta = json.loads(bytes(data["__meta__"]).decode())
    except Exception as e:  # a damaged file, whatever numpy or zipfile says about it
        raise CheckpointError(f"checkpoint {path} is unreadable ({type(e).__name__}: {e})") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} has format {meta.get('format')}, this version "
                              f"reads format {FORMAT}")
    return arrays, meta
