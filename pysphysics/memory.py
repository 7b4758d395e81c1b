"""What a run holds in memory: the numpy arrays of its objects, counted once each."""

from __future__ import annotations

import numpy as np


def add_arrays(x, seen: dict, depth: int = 0) -> dict:
    """Record in ``seen`` (id of the owning array -> bytes) the numpy arrays in ``x``: an array, a
    dict/list/tuple of them or (at the top level) the attributes of an object. A view counts once,
    through the array that owns its memory."""
    if isinstance(x, np.ndarray):
        root = x
        while isinstance(root.base, np.ndarray):
            root = root.base
        seen[id(root)] = root.nbytes
    elif isinstance(x, dict):
        for v in x.values():
            add_arrays(v, seen, depth + 1)
    elif isinstance(x, (list, tuple)):
        for v in x:
            add_arrays(v, seen, depth + 1)
    elif depth == 0 and hasattr(x, "__dict__"):
        for v in vars(x).values():
            add_arrays(v, seen, depth + 1)
    return seen


def run_bytes(simulation) -> int:
    """Bytes of the arrays a run holds once it is stepping: those held now by the particles, the
    simulation, its cell list and integrator, plus what the first step allocates: the last-good
    snapshot (a copy of the particle state) and the scheme's work arrays
    (:meth:`pysphysics.scheme.Scheme.work_bytes`). Transient buffers of the cell sort and of output
    are not included."""
    sim, p = simulation, simulation.particles
    seen = {}
    for part in (p.state_arrays(), sim, sim.cells, sim.integrator, sim.walls,
                 getattr(sim.walls, "ghost_lists", None)):
        add_arrays(part, seen)
    total = sum(seen.values()) + sim.scheme.work_bytes(p.n, p.n_fluid, p.dim)
    if sim.last_good is None:
        total += sum(a.nbytes for a in p.state_arrays().values())
    return total
