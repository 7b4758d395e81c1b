"""Checkpoints: the complete state of a run, to restart from.

One file, ``<run>/checkpoint.npz``, replaced atomically: the new state is written to a temporary
file in the same directory, flushed to disk, then renamed over the old one, so a run killed while
writing leaves the previous checkpoint intact (``os.replace`` is atomic on POSIX file systems).

A parallel run (:mod:`pysphysics.parallel`) writes one part per rank, each its own particles,
into ``<run>/checkpoint_parts/`` under a name that holds the step (a new generation never
overwrites the old one); once every part is on disk, rank 0 replaces ``checkpoint.npz`` by a
manifest (the meta and the parts' names, no arrays) and removes the older generation. Reading
concatenates the parts, fluid first, so a checkpoint restarts on any number of ranks, one included,
and a serial checkpoint restarts in parallel.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .files import atomic_write

CHECKPOINT = "checkpoint.npz"
PARTS = "checkpoint_parts"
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
    remove_parts(run_dir, keep=())  # a parallel run's parts, older than this checkpoint
    return path


def write_checkpoint_part(run_dir, arrays: dict, meta: dict, rank: int, ranks: int) -> str:
    """Write rank ``rank``'s part of a parallel checkpoint (its own particles, ``meta["n_fluid"]``
    of them fluid, first); returns its name, for :func:`write_checkpoint_manifest`."""
    name = f"step{int(meta['step']):010d}_rank{rank:05d}of{ranks:05d}.npz"
    folder = Path(run_dir) / PARTS
    folder.mkdir(exist_ok=True)
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    payload["__meta__"] = np.frombuffer(json.dumps({"format": FORMAT, **meta}).encode(),
                                        dtype=np.uint8)
    atomic_write(folder / name, lambda f: np.savez(f, **payload), binary=True, fsync=True)
    return name


def write_checkpoint_manifest(run_dir, meta: dict, parts) -> Path:
    """Rank 0, once every part is written: ``checkpoint.npz`` naming the parts (the step's
    generation), then the older generations removed."""
    path = Path(run_dir) / CHECKPOINT
    payload = {"__meta__": np.frombuffer(json.dumps(
        {"format": FORMAT, **meta, "parts": list(parts)}).encode(), dtype=np.uint8)}
    atomic_write(path, lambda f: np.savez(f, **payload), binary=True, fsync=True)
    remove_parts(run_dir, keep=parts)
    return path


def remove_parts(run_dir, keep) -> None:
    """Remove the checkpoint parts of ``run_dir`` not named in ``keep``."""
    folder = Path(run_dir) / PARTS
    if not folder.is_dir():
        return
    keep = set(keep)
    for f in folder.iterdir():
        if f.name not in keep and f.suffix == ".npz":
            try:
                f.unlink()
            except OSError:
                pass


def _load(path):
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


def _join_parts(run_dir, meta):
    """The arrays of a parallel checkpoint's parts, fluid of every part first."""
    parts = []
    for name in meta["parts"]:
        path = Path(run_dir) / PARTS / name
        if not path.is_file():
            raise CheckpointError(f"checkpoint part {path} is missing (the manifest "
                                  f"{Path(run_dir) / CHECKPOINT} names {len(meta['parts'])} parts)")
        arrays, part_meta = _load(path)
        if part_meta.get("step") != meta.get("step"):
            raise CheckpointError(f"checkpoint part {path} is of step {part_meta.get('step')}, "
                                  f"the manifest of step {meta.get('step')}")
        parts.append((arrays, int(part_meta["n_fluid"])))
    keys = parts[0][0].keys()
    joined = {k: np.concatenate([a[k][..., :nf] for a, nf in parts]
                                + [a[k][..., nf:] for a, nf in parts], axis=-1) for k in keys}
    meta = {k: v for k, v in meta.items() if k != "parts"}
    meta["n_fluid"] = sum(nf for _, nf in parts)
    meta["written_by_ranks"] = len(parts)
    return joined, meta


def read_checkpoint(run_dir):
    """Return ``(arrays, meta)`` of the checkpoint in ``run_dir``."""
    path = Path(run_dir) / CHECKPOINT
    if not path.is_file():
        raise CheckpointError(f"no checkpoint to restart from: {path} does not exist (a run writes "
                              "one every output.checkpoint_every frames, at its end and when a "
                              "signal stops it)")
    arrays, meta = _load(path)
    if "parts" in meta:
        return _join_parts(run_dir, meta)
    return arrays, meta


# Keys whose change does not invalidate a checkpoint: when to stop, what to write, and where the
# steps are computed (the state is the host's; a run on another backend goes on from it, and a
# checkpoint written before run.backend existed is one of the cpu). physics.precision is not free:
# a backend whose default precision differs needs it given as the checkpoint's.
RESTART_FREE_KEYS = {("case", "end_time"), ("output", "interval"), ("output", "directory"),
                     ("output", "checkpoint_every"), ("case", "name"),
                     ("guards", "max_particle_steps"), ("run", "backend"),
                     # how the neighbours are found: the same physics, sums in another order
                     ("run", "neighbour_search"), ("run", "verlet_list")}


def _physics_of(case_dict):
    return {(sec, k): v for sec, table in case_dict.items() if isinstance(table, dict)
            for k, v in table.items() if (sec, k) not in RESTART_FREE_KEYS}


def check_same_case(case_dict: dict, saved_case: dict, run_dir) -> None:
    """Raise :class:`CheckpointError` unless the case (as a dict of tables) is the one that wrote
    the checkpoint in ``run_dir``, but for :data:`RESTART_FREE_KEYS`; a checkpoint of an older
    version that lacks keys added since is named as such."""
    now = _physics_of(case_dict)
    then = _physics_of(saved_case)
    changed = sorted(f"{a}.{b}" for a, b in set(now) | set(then) if now.get((a, b)) != then.get((a, b)))
    newer = sorted(f"{a}.{b}" for a, b in set(now) - set(then))
    if newer and len(newer) == len(changed):
        raise CheckpointError(
            f"the checkpoint in {run_dir} was written by an older pysphysics, before "
            f"{', '.join(newer)} existed: this version would not continue the same run; rerun the "
            f"case, or continue it with the version that wrote it")
    if changed:
        raise CheckpointError(
            f"the case differs from the one that wrote the checkpoint in {run_dir} in "
            f"{', '.join(changed)}: only case.end_time, the output keys, run.backend and "
            "run.neighbour_search may change on a restart")
