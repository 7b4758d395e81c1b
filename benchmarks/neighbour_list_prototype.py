"""Verlet neighbour lists with a skin against the pair loop's rows of cells: a prototype.

    python benchmarks/neighbour_list_prototype.py [--case spheric_test2.toml] [--skins 0.1 0.2 0.3]
                                                  [--rounds 8] [--rebuilds-to 1.0] [--set K=V]

The pair loop (:func:`pysphysics.scheme.pair_rates`) visits every candidate of a particle's rows
of cells; in 3D about 27 % of them are in its support. A list of each particle's neighbours
within 2h + skin, built from the rows and reused while no pair can have come within 2h unseen,
visits fewer. This measures, for the fluid particles' two gathers (from the fluid block and from
the walls block), on one state of the case after 20 steps, 1 thread:

- the rows: a serial copy of the pair loop's fluid gather (same :func:`pysphysics.scheme.fluid_pair`
  body and block constants, same row ranges found once per cell);
- the list: the same body over a CSR list (int32 indices, in row order) of the candidates
  within 2h + skin, and the time to build it (one pass over the rows with r^2 tests);

best of ``--rounds`` alternating calls each, and whether the two give the same rates (the pairs
outside the support add exact zeros, so they agree to round-off). With ``--rebuilds-to T`` it
then runs the case to T s (2 threads) and counts how often each skin's list would have to be
rebuilt: exactly, from every fluid particle's displacement since the last build (by particle
id), rebuilt when twice the largest reaches the skin. benchmarks/NOTES.md has its figures and
what the package would need to use lists.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numba import literally, njit

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pysphysics.jit import SERIAL, Specialised  # noqa: E402
from pysphysics.neighbours import cell_coords, row_range  # noqa: E402
from pysphysics.scheme import block_constants, fluid_pair  # noqa: E402

#: placeholders of the SPS stress and the Antuono gradients (not read by the cases timed here)
_NO_SPS = np.zeros((6, 1))
_NO_GRADIENT = np.zeros((3, 1))


@njit(**SERIAL)
def gather_rows(kid, vid, did, pos, vel, rho, mass, volume, pr2, sound, n_fluid, cell, ncell,
                reach, start, consts, out):
    """The fluid particles' gather from one block (``start``: its first index per cell) over
    rows of cells, as the pair loop runs it: the sums (d rho/dt, acceleration, viscous maximum)
    into ``out`` (5, n_fluid); ``kid, vid, did``: the kernel, viscosity and diffusion codes
    (compile-time constants, as in the pair loop), dim 3."""
    kid, vid, did = literally(kid), literally(vid), literally(did)
    dim = 3
    x, y, z = pos[0], pos[1], pos[2]
    vx, vy, vz = vel[0], vel[1], vel[2]
    nrows = (2 * reach + 1) ** 2
    ranges = np.empty((nrows, 2), np.int64)
    fields = (x, y, z, vx, vy, vz, rho, mass, volume, pr2, sound, _NO_SPS, _NO_GRADIENT)
    ranged = -1
    for i in range(n_fluid):
        if cell[i] != ranged:
            ranged = cell[i]
            cc = cell_coords(ranged, ncell, dim)
            for r in range(nrows):
                ranges[r, 0], ranges[r, 1] = row_range(cc, r, ncell, dim, start, reach)
        own = (x[i], y[i], z[i], vx[i], vy[i], vz[i], rho[i], pr2[i], sound[i])
        s = (0.0, 0.0, 0.0, 0.0, 0.0)
        for r in range(nrows):
            for j in range(np.uint64(ranges[r, 0]), np.uint64(ranges[r, 1])):
                s = fluid_pair(kid, vid, did, dim, i, j, own, fields, consts, s)
        for k in range(5):
            out[k, i] = s[k]


@njit(**SERIAL)
def build_list(pos, n_fluid, cell, ncell, reach, start, radius2, offsets, neighbours):
    """CSR list of each fluid particle's candidates j of one block with |r_ij|^2 < ``radius2``,
    in row order: ``neighbours[offsets[i]:offsets[i + 1]]``. Returns the count, or -1 when
    ``neighbours`` is too small. 3D (the coordinates written out: a loop over them made the
    build 2.5x slower)."""
    dim = 3
    x, y, z = pos[0], pos[1], pos[2]
    nrows = (2 * reach + 1) ** 2
    ranges = np.empty((nrows, 2), np.int64)
    ranged = -1
    k = 0
    for i in range(n_fluid):
        offsets[i] = k
        if cell[i] != ranged:
            ranged = cell[i]
            cc = cell_coords(ranged, ncell, dim)
            for r in range(nrows):
                ranges[r, 0], ranges[r, 1] = row_range(cc, r, ncell, dim, start, reach)
        xi, yi, zi = x[i], y[i], z[i]
        for r in range(nrows):
            for j in range(ranges[r, 0], ranges[r, 1]):
                dx = xi - x[j]
                dy = yi - y[j]
                dz = zi - z[j]
                if dx * dx + dy * dy + dz * dz < radius2:
                    if k >= neighbours.size:
                        return -1
                    neighbours[k] = j
                    k += 1
    offsets[n_fluid] = k
    return k


@njit(**SERIAL)
def gather_list(kid, vid, did, pos, vel, rho, mass, volume, pr2, sound, n_fluid, offsets,
                neighbours, consts, out):
    """:func:`gather_rows` over the list of :func:`build_list`."""
    kid, vid, did = literally(kid), literally(vid), literally(did)
    dim = 3
    x, y, z = pos[0], pos[1], pos[2]
    vx, vy, vz = vel[0], vel[1], vel[2]
    fields = (x, y, z, vx, vy, vz, rho, mass, volume, pr2, sound, _NO_SPS, _NO_GRADIENT)
    for i in range(n_fluid):
        own = (x[i], y[i], z[i], vx[i], vy[i], vz[i], rho[i], pr2[i], sound[i])
        s = (0.0, 0.0, 0.0, 0.0, 0.0)
        for k in range(np.uint64(offsets[i]), np.uint64(offsets[i + 1])):
            s = fluid_pair(kid, vid, did, dim, i, neighbours[k], own, fields, consts, s)
        for q in range(5):
            out[q, i] = s[q]


def best_of(fn, args, rounds):
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return min(times)


def rebuild_counts(sim, t_end: float, skins, h: float) -> tuple[int, dict]:
    """Steps taken to ``t_end`` and, per skin (in units of h), the list builds a run would need
    (exact displacements since the last build, by particle id; a build when 2 max|dx| >= skin)."""
    p = sim.particles

    def fluid_by_id():
        out = np.full((p.dim, int(p.pid.max()) + 1), np.nan)
        out[:, p.pid[:p.n_fluid]] = p.pos[:, :p.n_fluid]
        return out

    ref = {s: None for s in skins}
    builds = {s: 0 for s in skins}
    steps = 0
    while sim.time < t_end:
        sim.advance(t_end)
        steps += 1
        now = fluid_by_id()
        for s in skins:
            if ref[s] is not None and ref[s].shape == now.shape:
                moved = np.sqrt(np.nansum((now - ref[s]) ** 2, axis=0)).max()
                if 2.0 * moved < s * h:
                    continue
            ref[s] = now.copy()
            builds[s] += 1
    return steps, builds


def main(argv=None):
    from pysphysics import assemble, jit
    from pysphysics.io import casefile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="spheric_test2.toml", help="a 3D file of cases/")
    ap.add_argument("--skins", type=float, nargs="+", default=[0.1, 0.2, 0.3], help="units of h")
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--rebuilds-to", type=float, help="also count the builds a run to T s needs")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    jit.set_threads(1)
    sim = assemble.build(casefile.load_case(REPO / "cases" / a.case, a.set)).simulation
    if sim.particles.dim != 3:
        raise SystemExit("the prototype's gathers are written for 3D cases")
    for _ in range(20):
        sim.advance(10.0)
    sim.sort()
    sim.evaluate_rates()
    p, cells, scheme = sim.particles, sim.cells, sim.scheme
    h, support, k_alpha, eta2, v_alpha, v_beta, w_factor, nu0, dhc0, hyd, _ = scheme.loop_constants
    ids = (scheme.kernel_id, scheme.viscosity_id, scheme.diffusion_id)
    rows_fn, list_fn = Specialised(gather_rows, *ids), Specialised(gather_list, *ids)
    nf = p.n_fluid
    state = (p.pos, p.vel, p.rho, p.mass, p.mass / p.rho, sim.p_over_rho2, sim.sound, nf)
    print(f"{a.case} {' '.join(a.set)}: {p.n} particles, {nf} fluid, t = {sim.time:.4f} s, "
          f"h = {h:.4f} m, 1 thread, best of {a.rounds}")
    print("block  skin  listed/particle  rows ms  list ms  build ms  x (builds excluded)  rates")
    for blk, start in ((0, cells.fluid_start), (1, cells.boundary_start)):
        consts = block_constants(blk, h, 1.0 / h, k_alpha, eta2, support * support, 2.0 * h,
                                 0.5 * v_alpha, 0.5 * v_beta, w_factor, -2.0 * dhc0, hyd, nu0)
        rows_out, list_out = np.zeros((5, nf)), np.zeros((5, nf))
        rows_args = (*state, cells.cell, cells.ncell, cells.reach, start, consts, rows_out)
        rows_fn(*rows_args)
        for skin in a.skins:
            offsets = np.zeros(nf + 1, np.int64)
            neighbours = np.empty(nf * 64, np.int32)
            build_args = (p.pos, nf, cells.cell, cells.ncell, cells.reach, start,
                          (support + skin * h) ** 2, offsets, neighbours)
            while build_list(*build_args) < 0:
                neighbours = np.empty(2 * neighbours.size, np.int32)
                build_args = build_args[:-1] + (neighbours,)
            list_args = (*state, offsets, neighbours, consts, list_out)
            list_fn(*list_args)
            worst = max(np.abs(rows_out[k] - list_out[k]).max()
                        / max(np.abs(rows_out[k]).max(), 1e-300) for k in range(5))
            t_build = best_of(build_list, build_args, 3)
            t_rows = t_list = np.inf
            for _ in range(a.rounds):
                t_rows = min(t_rows, best_of(rows_fn, rows_args, 1))
                t_list = min(t_list, best_of(list_fn, list_args, 1))
            print(f"{'fluid' if blk == 0 else 'walls':5s}  {skin:.2f}h {offsets[nf] / nf:10.0f}"
                  f"       {t_rows * 1e3:7.2f}  {t_list * 1e3:7.2f}  {t_build * 1e3:7.2f}"
                  f"     x{t_rows / t_list:.2f}               differ by {worst:.1e}", flush=True)
    if a.rebuilds_to:
        jit.set_threads(2)
        run = assemble.build(casefile.load_case(REPO / "cases" / a.case, a.set)).simulation
        steps, builds = rebuild_counts(run, a.rebuilds_to, a.skins, h)
        print(f"to t = {a.rebuilds_to:g} s, {steps} steps: " + ", ".join(
            f"skin {s:g}h a build every {steps / builds[s]:.1f} steps" for s in a.skins))


if __name__ == "__main__":
    main()
