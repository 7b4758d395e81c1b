"""The mDBC wall pass of this tree against a baseline revision's, on one state, in ONE process.

    python benchmarks/mdbc_pass_ab.py [--baseline HEAD] [--case spheric_test2.toml]
                                      [--start 0.45] [--calls 15] [--threads 1 2]

The case (default SPHERIC Benchmark 2, mDBC walls, the rows of cells) is advanced by the tree to
``--start`` seconds (the impact on the box is at about 0.4 s, when most ghosts are wet); then the
tree's pass (``boundaries.mdbc.mdbc_wall_density``) and the baseline's
(``ab_in_process.export_baseline``: its own package name and numba cache) set the walls'
densities of that same state, alternating ``--calls`` times on each thread count. It prints the
CPU, whether the two give the same densities (to the bit, or the largest difference), the wet
ghosts, their candidates in the rows of cells and the share within the kernel's support, and
each side's best and median time with their ratios. On this VM a process's speed differs from
the next's by up to +-30 % (benchmarks/NOTES.md): compare the ratios, not the times, and run it
more than once.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import get_num_threads, njit, set_num_threads

from pysphysics.boundaries.mdbc import ghost_cell_of
from pysphysics.neighbours import fill_row_ranges

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ab_in_process as ab  # noqa: E402  (the baseline export)
from divider_floor import cpu_model  # noqa: E402


@njit
def _count(dim, pos, pid, ghost, n_fluid, ncell, reach, origin, inv_cell, fluid_start, h):
    nrows = (2 * reach + 1) ** (dim - 1)
    ranges = np.empty((nrows, 2), dtype=np.int64)
    cand = inside = wet = 0
    for b in range(n_fluid, pid.size):
        cell = ghost_cell_of(ghost, pid[b], origin, inv_cell, ncell, dim)
        if cell < 0:
            continue
        fill_row_ranges(cell, ncell, dim, fluid_start, reach, nrows, ranges)
        k, before = pid[b], cand
        for row in range(nrows):
            for j in range(ranges[row, 0], ranges[row, 1]):
                cand += 1
                q2 = 0.0
                for d in range(dim):
                    q2 += ((pos[d, j] - ghost[d, k]) / h) ** 2
                inside += q2 < 4.0
        wet += cand > before
    return wet, cand, inside


def candidates(pos, pid, ghost, n_fluid, cells, h):
    """(wet ghosts, their candidates in the rows of cells, those within 2h) of a sorted state:
    a wet ghost has a candidate; the kernel is taken to reach 2h."""
    return _count(pos.shape[0], pos, pid, ghost, n_fluid, cells.ncell, cells.reach, cells.origin,
                  cells.inv_cell, cells.fluid_start, h)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision to compare with")
    ap.add_argument("--case", default="spheric_test2.toml", help="a file of cases/ with mDBC")
    ap.add_argument("--start", type=float, default=0.45, help="simulated time of the state (s)")
    ap.add_argument("--calls", type=int, default=15, help="calls of each pass per thread count")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    from pysphysics.assemble import build
    from pysphysics.boundaries import mdbc
    from pysphysics.io.casefile import load_case
    from pysphysics.jit import Specialised

    with tempfile.TemporaryDirectory(prefix="mdbc_pass_ab_") as tmp:
        commit = ab.export_baseline(a.baseline, Path(tmp))
        sys.path.insert(0, tmp)
        base = importlib.import_module(f"{ab.BASELINE_NAME}.boundaries.mdbc")
        sim = build(load_case(ab.REPO / "cases" / a.case, a.set)).simulation
        walls, p, cells = sim.walls, sim.particles, sim.cells
        if not hasattr(walls, "ghost") or cells.lists() is not None:
            raise SystemExit(f"{a.case}: needs mDBC walls and the rows of cells")
        t0 = time.perf_counter()
        while sim.time < a.start:
            sim.advance(a.start)
        print(f"{a.case} {' '.join(a.set)}: {p.n} particles ({p.n_fluid} fluid), advanced to "
              f"t = {sim.time:.3f} s in {time.perf_counter() - t0:.0f} s; baseline {a.baseline} "
              f"({commit}); CPU: {cpu_model()}, {os.cpu_count()} CPUs; load average "
              f"{os.getloadavg()[0]:.2f}")
        nf = p.n_fluid
        volume = p.mass[:nf] / p.rho[:nf]
        passes = {"baseline": Specialised(base.mdbc_wall_density, walls.kernel_id, p.dim),
                  "tree": Specialised(mdbc.mdbc_wall_density, walls.kernel_id, p.dim)}
        rho = {side: p.rho.copy() for side in passes}

        def call(side):
            passes[side](p.pos, rho[side], volume, p.mass, p.pid, walls.ghost, nf,
                         get_num_threads(), cells.ncell, cells.reach, cells.origin,
                         cells.inv_cell, cells.fluid_start, walls.h, walls.kernel_alpha,
                         walls.rho0, mdbc.MIN_KERNEL_SUM, mdbc.MIN_FIT_RATIO, mdbc._NO_PASSIVE)

        for side in passes:
            call(side)
        diff = np.abs(rho["tree"][nf:] - rho["baseline"][nf:]).max()
        wet, cand, inside = candidates(p.pos, p.pid, walls.ghost, nf, cells, walls.h)
        share = inside / max(cand, 1)
        print(f"wall densities: {'bit-identical' if diff == 0 else f'differ by {diff:.1e}'}; "
              f"{wet} wet ghosts, {cand / max(wet, 1):.0f} candidates each, {share:.3f} of them "
              f"within the support", flush=True)
        for threads in a.threads:
            set_num_threads(threads)
            times = {side: [] for side in passes}
            for _ in range(a.calls):
                for side in passes:
                    t0 = time.perf_counter()
                    call(side)
                    times[side].append(time.perf_counter() - t0)
            best = {side: min(v) for side, v in times.items()}
            median = {side: float(np.median(v)) for side, v in times.items()}
            ratio = best["baseline"] / best["tree"]
            print(f"{threads} thread(s): baseline best {best['baseline'] * 1e3:.2f} ms, median "
                  f"{median['baseline'] * 1e3:.2f}; tree best {best['tree'] * 1e3:.2f}, median "
                  f"{median['tree'] * 1e3:.2f}; baseline / tree x{ratio:.2f} (medians "
                  f"x{median['baseline'] / median['tree']:.2f})", flush=True)


if __name__ == "__main__":
    main()
