"""The CUDA backend's kernels: one GPU thread per particle, calling the same functions as the CPU.

Nothing of the physics is written here. Each kernel is a loop body of a CPU kernel, with the loop
replaced by the thread index, calling the functions the CPU kernel calls:

- the pair loop: :func:`pysphysics.scheme.fluid_pair` (the composition of every term of
  :mod:`pysphysics.terms` and the kernel gradient) and :func:`pysphysics.scheme.wall_pair`, over
  the rows of cells of :func:`pysphysics.neighbours.row_range`, as :func:`pysphysics.scheme.
  pair_rates` does;
- the equation of state: :func:`pysphysics.eos.pressure_terms`;
- the integrators: the one-particle updates of :mod:`pysphysics.integrators`;
- the passes beside the pair loop, per particle: the mDBC wall density
  (:func:`pysphysics.boundaries.mdbc._fitted_wall_density`), the SPS stress
  (:func:`pysphysics.sps.sps_particle`), the density filters
  (:func:`pysphysics.filters.shepard_particle`, :func:`~pysphysics.filters.mls_particle`) and the
  damping zone (:func:`pysphysics.boundaries.damping.relaxation`);
- the moving walls: each motion's law (``place`` of :mod:`pysphysics.boundaries.motion`)
  evaluated on the host at dim + 1 points into its affine map (rigid motions are affine in the
  rest position), which one kernel applies to every moving particle and mDBC ghost;
- the guards: :func:`pysphysics.guards.classify_particle`; the step's maxima:
  :func:`pysphysics.reductions.fluid_squares`.

numba-cuda compiles an ``@njit`` function called from a kernel as a device function of its own,
so each function above exists once, in its module, and is specialised for either target. The
compile-time choices of a scheme (kernel, viscosity, diffusion, dimension), which the CPU loop
takes as ``numba.literally`` arguments, are closure constants of the kernel made for them
(:func:`pair_kernel`): a term a case does not select is removed by the compiler, as on the CPU.

The reductions use atomics (max of non-negative floats and integer counts): their results do not
depend on the order of the threads, so a run is deterministic. The pair loop gathers (no
atomics), like the CPU loop. Kernels are compiled with ``fastmath`` like their CPU twins, except
the guards and the reductions (which must see NaN and Inf, as on the CPU).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
from numba import cuda
from numba.extending import overload

from ..bodies import body_particle_force
from ..boundaries.damping import relaxation
from ..boundaries.mdbc import _fitted_wall_density, ghost_cell_of
from ..eos import pressure_terms
from ..filters import mls_particle, shepard_particle
from ..gradients import density_gradient_particle
from ..guards import classify_particle
from ..integrators import (
    corrected_density,
    corrected_extrapolation,
    leapfrog_drift,
    leapfrog_kick,
    symplectic_density,
    symplectic_full_step,
    symplectic_half_step,
    verlet_density,
    verlet_step,
    wall_density,
)
from ..jit import real
from ..neighbours import cell_coords, fill_row_ranges, row_range
from ..reductions import fluid_squares
from ..scheme import block_constants, fluid_pair, wall_pair
from ..sps import sps_particle

def native(a):
    """``a`` as the array the shared ``@njit`` functions take: itself in a compiled kernel; the
    numpy array under the wrapper of numba's CUDA simulator (which runs kernels as Python and
    hands them wrapped arrays that compiled functions cannot take)."""
    return getattr(a, "_ary", a)


@overload(native, inline="always")
def _native_compiled(a):
    return lambda a: a


#: True in numba's CUDA simulator, which runs one Python thread per GPU thread (about a
#: millisecond each to start, against microseconds for a thread's work)
SIMULATED = bool(numba.config.ENABLE_CUDASIM)
#: threads per block of every kernel: a multiple of the warp (32) that keeps enough blocks per
#: multiprocessor in flight for the pair loop's registers; in the simulator a few
THREADS = 4 if SIMULATED else 128
#: at most this many blocks per launch (None: one thread per particle). Every kernel strides
#: over its particles (``for i in range(cuda.grid(1), n, cuda.gridsize(1))``), so a smaller grid
#: is correct: on a device each thread takes one particle, in the simulator 8 threads take all.
MAX_BLOCKS = 2 if SIMULATED else None


#: rows of cells a particle's gather walks at most: (2 reach + 1)^(dim - 1) with reach <= 2
MAX_ROWS = 25


def launch(n: int, threads: int = THREADS) -> tuple[int, int]:
    """``(blocks, threads)`` for a kernel over ``n`` entries, one per thread: at most
    :data:`MAX_BLOCKS` blocks (the kernels stride over the rest), at least one (an empty grid is
    a launch error)."""
    blocks = max(1, math.ceil(n / threads))
    return (blocks if MAX_BLOCKS is None else min(blocks, MAX_BLOCKS)), threads


@functools.cache
def pair_kernel(kernel_id: int, viscosity_id: int, diffusion_id: int, dim: int):
    """The pair loop for one scheme's compile-time choices (:func:`pysphysics.scheme.pair_rates`'
    gather, one thread per particle). Writes ``drho`` (every particle), ``acc`` (fluid, gravity
    included) and ``visc_max`` (fluid; 0 for walls), 0 for the particles flagged in
    ``passive`` (size 0: none)."""
    # In the simulator a compiled function returns Python floats (float64): a float32 loop's
    # constants would turn float64 there. The pure-Python body keeps numpy's float32 scalars.
    constants_of = block_constants.py_func if SIMULATED else block_constants

    @cuda.jit(fastmath=True)
    def kernel(pos, vel, rho, mass, volume, p_over_rho2, sound, sps, grad_rho, n_fluid, passive,
               cell, ncell, reach, fluid_start, boundary_start, h, kernel_alpha, eta2, support2,
               visc_alpha, visc_beta, wall_factor, nu0, delta_h_c0, hydrostatic_coef,
               wall_blocks, gravity, drho, acc, visc_max):
        pos, vel, rho, mass = native(pos), native(vel), native(rho), native(mass)
        volume, p_over_rho2 = native(volume), native(p_over_rho2)
        sound, sps, grad_rho = native(sound), native(sps), native(grad_rho)
        cell, ncell = native(cell), native(ncell)
        fluid_start, boundary_start = native(fluid_start), native(boundary_start)
        zero = real(h, 0.0)
        inv_h = real(h, 1.0) / h
        two_h = real(h, 2.0) * h
        half_alpha = real(h, 0.5) * visc_alpha
        half_beta = real(h, 0.5) * visc_beta
        minus_two_dhc0 = real(h, -2.0) * delta_h_c0
        nrows = (2 * reach + 1) ** (dim - 1)
        x = pos[0]
        y = pos[1]
        z = pos[dim - 1]
        vx = vel[0]
        vy = vel[1]
        vz = vel[dim - 1]
        fields = (x, y, z, vx, vy, vz, rho, mass, volume, p_over_rho2, sound, sps, grad_rho)
        masked = passive.size > 0
        for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
            flagged = masked and passive[i] != 0
            if i >= n_fluid:  # a wall particle: its continuity equation, from the fluid only
                ar = zero
                if wall_blocks != 0 and not flagged:
                    cc = cell_coords(cell[i], ncell, dim)
                    for row in range(nrows):
                        j0, j1 = row_range(cc, row, ncell, dim, fluid_start, reach)
                        for j in range(j0, j1):
                            # real(h, .): the sum in the loop's precision (a no-op when compiled;
                            # in the simulator a compiled call returns a Python float)
                            ar = real(h, ar + wall_pair(kernel_id, dim, i, j, x, y, z, vx, vy, vz,
                                                        mass, h, inv_h, kernel_alpha))
                drho[i] = ar
                visc_max[i] = zero
                continue
            if flagged:
                drho[i] = zero
                visc_max[i] = zero
                for d in range(dim):
                    acc[d, i] = zero
                continue
            # The rows of cells are walked here as in scheme.pair_rates (the search, not the
            # physics: that is fluid_pair's and block_constants'). A shared gather with these
            # loops inside would be inlined into the CPU's prange loop, which was measured to
            # cost 8 s more on a cold start for the walls' gather (scheme.wall_continuity_rates).
            own = (x[i], y[i], z[i], vx[i], vy[i], vz[i], rho[i], p_over_rho2[i], sound[i])
            cc = cell_coords(cell[i], ncell, dim)
            ar = zero
            ax = zero
            ay = zero
            az = zero
            vmax = zero
            for blk in range(2):
                start = fluid_start if blk == 0 else boundary_start
                consts = constants_of(blk, h, inv_h, kernel_alpha, eta2, support2, two_h,
                                      half_alpha, half_beta, wall_factor, minus_two_dhc0,
                                      hydrostatic_coef, nu0)
                for row in range(nrows):
                    j0, j1 = row_range(cc, row, ncell, dim, start, reach)
                    for j in range(j0, j1):
                        ar, ax, ay, az, vmax = fluid_pair(
                            kernel_id, viscosity_id, diffusion_id, dim, i, j, own, fields, consts,
                            (real(h, ar), real(h, ax), real(h, ay), real(h, az), real(h, vmax)))
            drho[i] = ar
            visc_max[i] = vmax
            acc[0, i] = ax + gravity[0]
            if dim == 3:
                acc[1, i] = ay + gravity[1]
            acc[dim - 1, i] = az + gravity[dim - 1]

    return kernel


@functools.cache
def mdbc_kernel(kernel_id: int, dim: int):
    """The mDBC wall pass (:func:`pysphysics.boundaries.mdbc.mdbc_wall_density`), one thread per
    wall particle: its density fitted to the fluid (``volume``: its m/rho) around its ghost
    point."""
    m = dim + 1  # the fit's unknowns: a compile-time size for the thread's work arrays

    @cuda.jit(fastmath=True)
    def kernel(pos, rho, volume, mass, pid, ghost, n_fluid, ncell, reach, origin, inv_cell,
               fluid_start, inv_h, kernel_alpha, rho0, min_kernel_sum, min_fit_ratio):
        a = cuda.local.array((m, m), np.float64)
        v = cuda.local.array(m, np.float64)
        ranges = cuda.local.array((MAX_ROWS, 2), np.int64)
        pos, rho, volume, mass = native(pos), native(rho), native(volume), native(mass)
        pid, ghost, ncell, origin = native(pid), native(ghost), native(ncell), native(origin)
        fluid_start = native(fluid_start)
        nrows = (2 * reach + 1) ** (dim - 1)
        for b in range(n_fluid + cuda.grid(1), rho.size, cuda.gridsize(1)):
            ghost_cell = ghost_cell_of(ghost, pid[b], origin, inv_cell, ncell, dim)
            if ghost_cell < 0:  # a NaN ghost: out of the fluid's reach
                rho[b] = rho0
                continue
            fill_row_ranges(ghost_cell, ncell, dim, fluid_start, reach, nrows, ranges)
            rho[b] = _fitted_wall_density(kernel_id, dim, b, pos, volume, mass, pid, ghost,
                                          ranges, nrows, inv_h, kernel_alpha, rho0,
                                          min_kernel_sum, min_fit_ratio, a, v)[0]

    return kernel


@functools.cache
def sps_kernel(kernel_id: int, dim: int):
    """The SPS stress pass (:func:`pysphysics.sps.sps_stress_pass`): tau/rho^2 into ``out``
    (6, n), one thread per particle (0 for walls)."""

    @cuda.jit(fastmath=True)
    def kernel(pos, vel, rho, mass, n_fluid, cell, ncell, reach, fluid_start, boundary_start, h,
               kernel_alpha, delta, cs, ci, out):
        pos, vel, rho, mass = native(pos), native(vel), native(rho), native(mass)
        cell, ncell = native(cell), native(ncell)
        fluid_start, boundary_start = native(fluid_start), native(boundary_start)
        inv_h = 1.0 / h
        for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
            if i < n_fluid:
                t = sps_particle(kernel_id, dim, i, pos, vel, rho, mass, cell, ncell, reach,
                                 fluid_start, boundary_start, h, inv_h, kernel_alpha, delta, cs, ci)
                for k in range(6):
                    out[k, i] = t[k]
            else:
                for k in range(6):
                    out[k, i] = 0.0

    return kernel


@functools.cache
def filter_kernel(name: str, kernel_id: int, dim: int):
    """The density filter ``name`` ("shepard" or "mls", :mod:`pysphysics.filters`): the fluid's
    filtered densities into ``out`` (n_fluid,), one thread per fluid particle."""
    m = dim + 1
    mls = name == "mls"

    @cuda.jit(fastmath=True)
    def kernel(pos, rho, mass, n_fluid, cell, ncell, reach, fluid_start, boundary_start, h,
               kernel_alpha, out):
        a = cuda.local.array((m, m), np.float64)
        beta = cuda.local.array(m, np.float64)
        vec = cuda.local.array(m, np.float64)
        pos, rho, mass = native(pos), native(rho), native(mass)
        cell, ncell = native(cell), native(ncell)
        fluid_start, boundary_start = native(fluid_start), native(boundary_start)
        inv_h = 1.0 / h
        for i in range(cuda.grid(1), n_fluid, cuda.gridsize(1)):
            if mls:
                out[i] = mls_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach,
                                      fluid_start, boundary_start, inv_h, kernel_alpha, a, beta,
                                      vec)
            else:
                out[i] = shepard_particle(kernel_id, dim, i, pos, rho, mass, cell, ncell, reach,
                                          fluid_start, boundary_start, inv_h, kernel_alpha)

    return kernel


@functools.cache
def gradient_kernel(kernel_id: int, dim: int):
    """The renormalised density gradients (:func:`pysphysics.gradients.
    renormalised_density_gradients`) into ``out`` (dim, n), one thread per particle, zero for
    walls; ``volume`` = m/rho in float64."""

    @cuda.jit(fastmath=True)
    def kernel(pos, rho, volume, n_fluid, cell, ncell, reach, fluid_start, h, kernel_alpha, out):
        ranges = cuda.local.array((MAX_ROWS, 2), np.int64)
        pos, rho, volume = native(pos), native(rho), native(volume)
        cell, ncell, fluid_start = native(cell), native(ncell), native(fluid_start)
        inv_h = 1.0 / h
        nrows = (2 * reach + 1) ** (dim - 1)
        for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
            gx = 0.0
            gy = 0.0
            gz = 0.0
            if i < n_fluid:
                fill_row_ranges(cell[i], ncell, dim, fluid_start, reach, nrows, ranges)
                gx, gy, gz = density_gradient_particle(kernel_id, dim, i, pos, rho, volume,
                                                       nrows, inv_h, h, kernel_alpha, ranges)
            out[0, i] = gx
            if dim == 3:
                out[1, i] = gy
            out[dim - 1, i] = gz

    return kernel


@cuda.jit
def damping_kernel(pos, vel, n_fluid, x0, inv_len, rate_max, dt, extra_vel):
    """The damping zone (:func:`pysphysics.boundaries.damping.relax_velocities`) per fluid
    particle; ``extra_vel`` (the n-1 velocity) with as many columns as ``pos``, else none."""
    has_extra = extra_vel.shape[1] == pos.shape[1]
    for i in range(cuda.grid(1), n_fluid, cuda.gridsize(1)):
        x = pos[0, i]
        if x >= x0:
            f = relaxation(x, x0, inv_len, rate_max, dt)
            for d in range(pos.shape[0]):
                vel[d, i] *= f
                if has_extra:
                    extra_vel[d, i] *= f


@cuda.jit(fastmath=True)
def motion_kernel(pos, vel, motion_id, ref, n_fluid, maps):
    """Every moving wall particle (``motion_id`` >= 0) where its motion has it: ``pos = A ref + b``
    and ``vel = C ref + d`` with ``maps[k] = ([A | b], [C | d])`` of motion k."""
    dim = pos.shape[0]
    for i in range(n_fluid + cuda.grid(1), pos.shape[1], cuda.gridsize(1)):
        k = motion_id[i]
        if k >= 0:
            for d in range(dim):
                x = maps[k, 0, d, dim]
                v = maps[k, 1, d, dim]
                for e in range(dim):
                    x += maps[k, 0, d, e] * ref[e, i]
                    v += maps[k, 1, d, e] * ref[e, i]
                pos[d, i] = x
                vel[d, i] = v


@cuda.jit(fastmath=True)
def ghost_motion_kernel(ghost, ghost_rest, pid, motion_id, moving, n_fluid, maps):
    """The mDBC ghosts of the moving walls carried with their motion: ``ghost = A ghost_rest + b``
    for the wall particles whose motion k has ``moving[k]`` 1 (the rigid motion the CPU fits to
    the particles, :meth:`pysphysics.boundaries.mdbc.ModifiedDynamicBoundary.follow_motions`)."""
    dim = ghost.shape[0]
    for i in range(n_fluid + cuda.grid(1), pid.size, cuda.gridsize(1)):
        k = motion_id[i]
        if k >= 0 and moving[k] != 0:
            c = pid[i]
            for d in range(dim):
                x = maps[k, 0, d, dim]
                for e in range(dim):
                    x += maps[k, 0, d, e] * ghost_rest[e, c]
                ghost[d, c] = x


@functools.cache
def body_force_kernel(kernel_id: int, viscosity_id: int, dim: int):
    """The fluid's force on every particle of a floating body (``motion_id`` one of
    ``body_motions``) into ``force`` (dim, n): :func:`pysphysics.bodies.body_fluid_forces`, one
    thread per wall particle."""

    @cuda.jit(fastmath=True)
    def kernel(pos, vel, rho, mass, p_over_rho2, sound, cell, ncell, reach, fluid_start, n_fluid,
               motion_id, body_motions, h, kernel_alpha, eta2, half_alpha, half_beta, nu0,
               force):
        pos, vel, rho, mass = native(pos), native(vel), native(rho), native(mass)
        p_over_rho2, sound = native(p_over_rho2), native(sound)
        cell, ncell = native(cell), native(ncell)
        fluid_start = native(fluid_start)
        for k in range(n_fluid + cuda.grid(1), rho.size, cuda.gridsize(1)):
            on_body = False
            for b in range(body_motions.size):
                on_body = on_body or motion_id[k] == body_motions[b]
            if on_body:
                fx, fy, fz = body_particle_force(kernel_id, viscosity_id, dim, k, pos, vel, rho,
                                                 mass, p_over_rho2, sound, cell, ncell, reach,
                                                 fluid_start, h, kernel_alpha, eta2, half_alpha,
                                                 half_beta, nu0)
                force[0, k] = fx
                force[dim - 1, k] = fz
                if dim == 3:
                    force[1, k] = fy

    return kernel


#: entries per thread of :func:`body_sum_kernel`'s sums: (dim force + 3 torque) at most
_LOAD_SUMS = 6


@cuda.jit
def body_sum_kernel(pos, force, motion_id, n_fluid, body_motions, centres, out):
    """Each body's total force and torque about its centre, one block per body:
    ``out[b, :dim]`` = sum_k F_k, ``out[b, dim:]`` = sum_k (x_k - c_b) x F_k (2D: the y
    component r_z F_x - r_x F_z only). Each thread sums every T-th particle in index order, then
    the block adds the threads' sums pairwise in shared memory: the same order every run, so a
    run is deterministic (float atomics would not be)."""
    dim = pos.shape[0]
    b = cuda.blockIdx.x
    t = cuda.threadIdx.x
    sums = cuda.shared.array((THREADS, _LOAD_SUMS), np.float64)
    for q in range(_LOAD_SUMS):
        sums[t, q] = 0.0
    m = body_motions[b]
    for k in range(n_fluid + t, pos.shape[1], cuda.blockDim.x):
        if motion_id[k] == m:
            fx = force[0, k]
            fz = force[dim - 1, k]
            rx = pos[0, k] - centres[b, 0]
            rz = pos[dim - 1, k] - centres[b, dim - 1]
            sums[t, 0] += fx
            sums[t, dim - 1] += fz
            if dim == 2:
                sums[t, 2] += rz * fx - rx * fz
            else:
                fy = force[1, k]
                ry = pos[1, k] - centres[b, 1]
                sums[t, 1] += fy
                sums[t, 3] += ry * fz - rz * fy
                sums[t, 4] += rz * fx - rx * fz
                sums[t, 5] += rx * fy - ry * fx
    cuda.syncthreads()
    stride = cuda.blockDim.x // 2
    while stride > 0:
        if t < stride:
            for q in range(_LOAD_SUMS):
                sums[t, q] += sums[t + stride, q]
        cuda.syncthreads()
        stride //= 2
    if t == 0:
        for q in range(out.shape[1]):
            out[b, q] = sums[0, q]


@cuda.jit(fastmath=True)
def pressure_kernel(rho, rho0, b, gamma, c0, p, p_over_rho2, sound):
    """:func:`pysphysics.eos.update_pressure_terms` per particle."""
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        p[i], p_over_rho2[i], sound[i] = pressure_terms(rho[i], rho0, b, gamma, c0)


@cuda.jit
def cast_kernel(src, dst):
    """``dst[...] = src`` in ``dst``'s type, per particle of (n,) arrays: the float32 copies of a
    float32 pair loop (what ``np.copyto(..., casting="same_kind")`` does on the CPU)."""
    for i in range(cuda.grid(1), dst.size, cuda.gridsize(1)):
        dst[i] = src[i]


@cuda.jit
def cast_rows_kernel(src, dst):
    """:func:`cast_kernel` for (dim, n) arrays, one thread per particle."""
    for i in range(cuda.grid(1), dst.shape[1], cuda.gridsize(1)):
        for d in range(dst.shape[0]):
            dst[d, i] = src[d, i]


@cuda.jit
def volume_kernel(mass, rho, out):
    """m/rho per particle, in ``out``'s type (read by density diffusion only)."""
    for i in range(cuda.grid(1), out.size, cuda.gridsize(1)):
        out[i] = mass[i] / rho[i]


@cuda.jit
def maxima_kernel(acc, vel, rho, sound, visc_max, n_fluid, out, nonfinite):
    """:func:`pysphysics.reductions.step_maxima`: ``out`` = (max |a|^2, max |v|^2, max c, max
    visc_max) by atomic maxima (non-negative values: independent of the threads' order),
    ``nonfinite[0]`` the count of non-finite particles. No fastmath: it must see NaN."""
    acc, vel, rho = native(acc), native(vel), native(rho)
    for i in range(cuda.grid(1), visc_max.size, cuda.gridsize(1)):
        if i < n_fluid:
            a2, v2, finite = fluid_squares(acc, vel, rho, i)
            if finite:
                cuda.atomic.max(out, 0, a2)
                cuda.atomic.max(out, 1, v2)
                cuda.atomic.max(out, 2, sound[i])
            else:
                cuda.atomic.add(nonfinite, 0, 1)
        m = visc_max[i]
        if math.isfinite(m):
            cuda.atomic.max(out, 3, m)
        else:
            cuda.atomic.add(nonfinite, 0, 1)


@cuda.jit
def classify_kernel(pos, rho, n_fluid, dom_lo, dom_hi, wall_lo, wall_hi, wall_top, tol, rho_lo,
                    rho_hi, floor, x0, inv_step, floor_x, floor_z, face, solids, flags, counts):
    """:func:`pysphysics.guards.classify_particles` per fluid particle: ``flags[i]`` and the
    counts (density, escaped, penetrated) in ``counts[0..2]``. No fastmath, like the guards."""
    pos, rho, dom_lo, dom_hi = native(pos), native(rho), native(dom_lo), native(dom_hi)
    wall_lo, wall_hi = native(wall_lo), native(wall_hi)
    floor_x, floor_z = native(floor_x), native(floor_z)
    face, solids = native(face), native(solids)
    for i in range(cuda.grid(1), n_fluid, cuda.gridsize(1)):
        f = classify_particle(pos, rho, i, dom_lo, dom_hi, wall_lo, wall_hi, wall_top, tol,
                              rho_lo, rho_hi, floor, x0, inv_step, floor_x, floor_z, face, solids)
        flags[i] = f
        if f != 0:
            cuda.atomic.add(counts, f - 1, 1)


# --- the integrators' updates (pysphysics.integrators' kernels, one thread per particle) ----------
@cuda.jit(fastmath=True)
def symplectic_predictor(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    half = 0.5 * dt
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        rho_0[i] = rho[i]
        if i < n_fluid:
            for d in range(pos.shape[0]):
                pos0[d, i] = pos[d, i]
                vel0[d, i] = vel[d, i]
                pos[d, i], vel[d, i] = symplectic_half_step(pos[d, i], vel[d, i], acc[d, i], half)
            rho[i] += half * drho[i]
        else:
            rho[i] = wall_density(rho_0[i] + half * drho[i], rho0)


@cuda.jit(fastmath=True)
def symplectic_corrector(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        if i < n_fluid:
            for d in range(pos.shape[0]):
                pos[d, i], vel[d, i] = symplectic_full_step(pos0[d, i], vel0[d, i], acc[d, i], dt)
        r = symplectic_density(rho_0[i], drho[i], rho[i], dt)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)


@cuda.jit(fastmath=True)
def predictor_corrector_final(pos, vel, rho, acc, drho, n_fluid, dt, rho0, pos0, vel0, rho_0):
    half = 0.5 * dt
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        if i < n_fluid:
            for d in range(pos.shape[0]):
                pos[d, i], vel[d, i] = corrected_extrapolation(pos0[d, i], vel0[d, i], acc[d, i],
                                                               half)
        r = corrected_density(rho_0[i], drho[i], half)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)


@cuda.jit(fastmath=True)
def leapfrog_predict(pos, vel, rho, acc, drho, n_fluid, dt, rho0):
    half = 0.5 * dt
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        if i < n_fluid:
            for d in range(pos.shape[0]):
                pos[d, i], vel[d, i] = leapfrog_drift(pos[d, i], vel[d, i], acc[d, i], dt, half)
            rho[i] += dt * drho[i]
        else:
            rho[i] = wall_density(rho[i] + dt * drho[i], rho0)


@cuda.jit(fastmath=True)
def leapfrog_correct(vel, rho, acc, drho, acc_n, drho_n, n_fluid, dt, rho0):
    half = 0.5 * dt
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        if i < n_fluid:
            for d in range(vel.shape[0]):
                vel[d, i] = leapfrog_kick(vel[d, i], acc[d, i], acc_n[d, i], half)
                acc_n[d, i] = acc[d, i]
        r = leapfrog_kick(rho[i], drho[i], drho_n[i], half)
        rho[i] = r if i < n_fluid else wall_density(r, rho0)
        drho_n[i] = drho[i]


@cuda.jit(fastmath=True)
def verlet_update(pos, vel, rho, acc, drho, n_fluid, dt, rho0, vel_prev, rho_prev, euler):
    dt2 = 0.5 * dt * dt
    for i in range(cuda.grid(1), rho.size, cuda.gridsize(1)):
        if i < n_fluid:
            for d in range(pos.shape[0]):
                v = vel[d, i]
                pos[d, i], vel[d, i] = verlet_step(pos[d, i], v, vel_prev[d, i], acc[d, i], dt,
                                                   dt2, euler)
                vel_prev[d, i] = v
        r = rho[i]
        rn = verlet_density(r, rho_prev[i], drho[i], dt, euler)
        rho[i] = rn if i < n_fluid else wall_density(rn, rho0)
        rho_prev[i] = r


@cuda.jit(fastmath=True)
def update_boundary_density(rho, rho_base, drho, dt, n_fluid, rho0):
    for i in range(n_fluid + cuda.grid(1), rho.size, cuda.gridsize(1)):
        rho[i] = wall_density(rho_base[i] + dt * drho[i], rho0)


def ptx_signatures(dim: int, real_type, kernels=None) -> list:
    """``(python function, argument types)`` of every kernel of this module for ``dim`` and the
    pair loop's float type (``numba.float32`` or ``float64``), for compiling them to PTX without
    a device (tests/test_cuda_ptx.py); the pair loops of the smoothing kernels named in
    ``kernels`` only (None: all)."""
    from numba import types
    from ..kernels import KERNELS
    from ..terms import DENSITY_DIFFUSIONS, VISCOSITIES

    f8, i8, u1, r = types.float64, types.int64, types.uint8, real_type
    v1, v2 = f8[:], f8[:, :]
    r1, r2 = r[:], r[:, :]
    rr = types.UniTuple(r, 2)
    out = []
    for k in KERNELS.names if kernels is None else kernels:
        for visc in VISCOSITIES.names:
            if visc == "laminar_sps":
                continue  # the SPS stress pass is not on the device yet (CudaBackend.unsupported)
            for diff in DENSITY_DIFFUSIONS.names:
                fn = pair_kernel(KERNELS.code(k), VISCOSITIES.code(visc),
                                 DENSITY_DIFFUSIONS.code(diff), dim)
                out.append((fn.py_func, (v2, r2, r1, r1, r1, r1, r1, r2, r2, i8, u1[:], i8[:],
                                         i8[:], i8, i8[:], i8[:], r, r, r, r, r, r, r, r, r, rr,
                                         i8, r1, r1, r2, r1)))
    for k in KERNELS.names if kernels is None else kernels:
        fn = mdbc_kernel(KERNELS.code(k), dim)
        out.append((fn.py_func, (v2, v1, v1, v1, i8[:], v2, i8, i8[:], i8, v1, f8, i8[:], f8, f8,
                                 f8, f8, f8)))
        for visc in ("artificial", "laminar", "none"):
            fn = body_force_kernel(KERNELS.code(k), VISCOSITIES.code(visc), dim)
            out.append((fn.py_func, (v2, v2, v1, v1, v1, v1, i8[:], i8[:], i8, i8[:], i8, i8[:],
                                     i8[:], f8, f8, f8, f8, f8, f8, v2)))
        fn = gradient_kernel(KERNELS.code(k), dim)
        out.append((fn.py_func, (v2, v1, v1, i8, i8[:], i8[:], i8, i8[:], f8, f8, v2)))
        fn = sps_kernel(KERNELS.code(k), dim)
        out.append((fn.py_func, (v2, v2, v1, v1, i8, i8[:], i8[:], i8, i8[:], i8[:], f8, f8, f8,
                                 f8, f8, v2)))
        for name in ("shepard", "mls"):
            fn = filter_kernel(name, KERNELS.code(k), dim)
            out.append((fn.py_func, (v2, v1, v1, i8, i8[:], i8[:], i8, i8[:], i8[:], f8, f8, v1)))
    state = (v2, v2, v1, v2, v1, i8, f8, f8, v2, v2, v1)
    out += [
        (pressure_kernel.py_func, (v1, f8, f8, f8, f8, v1, v1, v1)),
        (cast_kernel.py_func, (v1, types.float32[:])),
        (cast_kernel.py_func, (types.float32[:], v1)),
        (cast_rows_kernel.py_func, (v2, types.float32[:, :])),
        (cast_rows_kernel.py_func, (types.float32[:, :], v2)),
        (volume_kernel.py_func, (v1, v1, r1)),
        (maxima_kernel.py_func, (v2, v2, v1, v1, v1, i8, v1, i8[:])),
        (classify_kernel.py_func, (v2, v1, i8, v1, v1, v1, v1, f8, f8, f8, f8, types.boolean, f8,
                                   f8, v1, v1, v1, f8[:, :, :], u1[:], i8[:])),
        (symplectic_predictor.py_func, state),
        (symplectic_corrector.py_func, state),
        (predictor_corrector_final.py_func, state),
        (leapfrog_predict.py_func, (v2, v2, v1, v2, v1, i8, f8, f8)),
        (leapfrog_correct.py_func, (v2, v1, v2, v1, v2, v1, i8, f8, f8)),
        (verlet_update.py_func, (v2, v2, v1, v2, v1, i8, f8, f8, v2, v1, types.boolean)),
        (update_boundary_density.py_func, (v1, v1, v1, f8, i8, f8)),
        (damping_kernel.py_func, (v2, v2, i8, f8, f8, f8, f8, v2)),
        (body_sum_kernel.py_func, (v2, v2, i8[:], i8, i8[:], v2, v2)),
        (motion_kernel.py_func, (v2, v2, i8[:], v2, i8, f8[:, :, :, :])),
        (ghost_motion_kernel.py_func, (v2, v2, i8[:], i8[:], u1[:], i8, f8[:, :, :, :])),
    ]
    return out
