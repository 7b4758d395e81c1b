"""The one place that composes the physics a case asks for into the fused pair loop.

:class:`Scheme` turns the case's readable choices (kernel, viscosity, ...) into compile-time
constants of :func:`pair_rates`. numba specialises the loop on them (``numba.literally``), so a term
a case does not select is removed by the compiler: it costs nothing at run time. Each specialisation
is cached on disk.

Equations (WCSPH, Monaghan 1992/1994; dynamic boundaries of Crespo et al. 2007):

    d rho_i/dt = sum_j m_j v_ij . grad_i W_ij
    d v_i/dt   = - sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad_i W_ij + g

Fluid particles gather from fluid and boundary particles; boundary particles gather only from fluid
particles (their density evolves, they do not move, boundary-boundary pairs are never visited).

The passes a scheme runs beside the pair loop live in their own modules: the density filters in
:mod:`pysphysics.filters`, the SPS stress pass in :mod:`pysphysics.sps`; the step's maxima are
:mod:`pysphysics.reductions`' and the neighbour count :mod:`pysphysics.neighbours`'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import get_num_threads, literally, njit, prange

from .filters import DENSITY_FILTERS
from .gradients import renormalised_density_gradients
from .jit import CHUNK, INLINE, PARALLEL, SERIAL, Specialised, fmax, real
from .kernels import KERNELS, kernel_gradient, kernel_normalisation, support_radius
from .neighbours import block_row_range, cell_coords, fill_row_ranges
from .registry import Method, Registry
from .sps import sps_stress_pass
from .terms import (ANTUONO, ARTIFICIAL_VISCOSITY, DENSITY_DIFFUSIONS, FOURTAKAS, LAMINAR_SPS,
                    LAMINAR_VISCOSITY, NO_DIFFUSION, NO_VISCOSITY, VISCOSITIES,
                    artificial_viscosity, continuity_term, density_diffusion, laminar_viscosity,
                    pair_reciprocals, pressure_term)


class PairState(NamedTuple):
    """What :func:`pair_rates` reads per particle: the state and the fields derived from it for
    this evaluation, in the loop's precision."""

    #: (dim, n) positions (m); in float32 relative to the cell grid's centre (``CellList.centre``)
    pos: np.ndarray
    vel: np.ndarray  # (dim, n) velocities (m/s)
    rho: np.ndarray  # (n,) densities (kg/m^3)
    mass: np.ndarray  # (n,) masses (kg)
    volume: np.ndarray  # (n,) m/rho, read by density diffusion only (else a placeholder)
    p_over_rho2: np.ndarray  # (n,) P/rho^2 from the equation of state
    sound: np.ndarray  # (n,) speed of sound c (m/s)
    sps: np.ndarray  # (6, n) SPS stress tau/rho^2 (laminar_sps only, else a placeholder)
    #: (dim, n) renormalised density gradients (Antuono diffusion only, else a placeholder)
    grad_rho: np.ndarray
    n_fluid: int  # particles 0..n_fluid-1 are fluid, the rest walls
    #: (n,) uint8, 1 for a particle whose rates are not evaluated (0 written): a parallel run's
    #: halo copies, whose owners evaluate them; size 0: every particle's
    passive: np.ndarray


class PairConstants(NamedTuple):
    """The scalars of :func:`pair_rates`, in its precision: fixed for a run
    (``Scheme.loop_constants``) but gravity, which the caller passes with each evaluation."""

    h: float  # smoothing length (m)
    support: float  # kernel support radius (m)
    kernel_alpha: float  # kernel normalisation
    eta2: float  # eta^2 = 0.01 h^2, keeps 1/(r^2 + eta^2) finite
    visc_alpha: float  # artificial viscosity alpha
    visc_beta: float  # artificial viscosity beta
    visc_wall_factor: float  # factor on the artificial viscosity of fluid-wall pairs
    nu0: float  # laminar kinematic viscosity (m^2/s)
    delta_h_c0: float  # density diffusion delta h c0
    hydrostatic_coef: tuple  # (a, b) of the Fourtakas term (Scheme.hydrostatic_coefficients)
    wall_blocks: int  # 1: walls gather their continuity equation; 0: the wall model sets rho
    gravity: np.ndarray  # (dim,) body force per unit mass (m/s^2)


class PairRates(NamedTuple):
    """What :func:`pair_rates` writes."""

    drho: np.ndarray  # (n,) d rho/dt, every particle
    acc: np.ndarray  # (dim, n) d v/dt, gravity included, fluid particles
    visc_max: np.ndarray  # (n,) max_j |v_ij . r_ij| / (r_ij^2 + eta^2) for the time step


# The defaults of the methods' parameters, declared once in their registries.
_ARTIFICIAL = VISCOSITIES["artificial"].defaults()
_SPS = VISCOSITIES["laminar_sps"].defaults()
_FILTER_EVERY = DENSITY_FILTERS["shepard"].defaults()["every"]


@dataclass(frozen=True)
class Scheme:
    """The physics of one run, fixed before the first step."""

    dim: int
    kernel: str
    viscosity: str
    h: float
    alpha: float = _ARTIFICIAL["alpha"]  # artificial viscosity alpha
    beta: float = _ARTIFICIAL["beta"]  # artificial viscosity beta
    wall_viscosity_factor: float = _ARTIFICIAL["wall_factor"]  # on fluid-wall pairs' alpha, beta
    nu: float = 0.0  # kinematic viscosity (m^2/s) of the laminar model
    sps_delta: float = 0.0  # SPS filter width Delta (m), the particle spacing
    smagorinsky: float = _SPS["smagorinsky"]  # Smagorinsky constant Cs
    blin: float = _SPS["blin"]  # C_I of the isotropic SPS part
    diffusion: str = "none"
    delta: float = 0.0  # density diffusion coefficient
    c0: float = 0.0  # reference speed of sound (m/s), used by density diffusion
    rho0: float = 1000.0
    g: float = 9.81  # gravity magnitude (m/s^2), for the hydrostatic part of Fourtakas diffusion
    gamma: float = 7.0  # Tait exponent, likewise
    precision: str = "float64"  # of the pair loop: "float64" or "float32" (state stays float64)
    density_filter: str = "none"  # "none", "shepard" or "mls"
    filter_every: int = _FILTER_EVERY  # steps between density filter passes
    # Wall particles integrate their own continuity equation (dynamic boundaries); False when the
    # wall model sets their density otherwise (mDBC), and the pair loop skips their gather.
    wall_continuity: bool = True

    def __post_init__(self):
        if self.kernel not in KERNELS:
            raise ValueError(f"unknown kernel {self.kernel!r}")
        if self.viscosity not in VISCOSITIES:
            raise ValueError(f"unknown viscosity {self.viscosity!r}")
        if self.diffusion not in DENSITY_DIFFUSIONS:
            raise ValueError(f"unknown density diffusion {self.diffusion!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"unknown precision {self.precision!r}")
        if self.density_filter not in DENSITY_FILTERS:
            raise ValueError(f"unknown density filter {self.density_filter!r}")
        if self.diffusion != "none" and not self.c0 > 0:
            raise ValueError("density diffusion needs the speed of sound c0")

    @property
    def kernel_id(self) -> int:
        return KERNELS.code(self.kernel)

    @property
    def viscosity_id(self) -> int:
        return VISCOSITIES.code(self.viscosity)

    @property
    def hydrostatic_coefficients(self):
        """(a, b) with rho^H_ji = z_ij (a + b z_ij) for the Fourtakas term (see terms.py).

        rho^H_ji = rho0 [(1 + x)^(1/gamma) - 1] to second order in x = rho0 g z_ij / B is
        (rho0/gamma) x (1 + (1/gamma - 1) x/2): a = rho0^2 g / (gamma B),
        b = a (1/gamma - 1) rho0 g / (2 B).
        """
        if not self.c0:
            return (0.0, 0.0)
        x_per_z = self.rho0 * self.g / (self.c0**2 * self.rho0 / self.gamma)
        a = self.rho0 / self.gamma * x_per_z
        return (a, a * 0.5 * (1.0 / self.gamma - 1.0) * x_per_z)

    @property
    def diffusion_id(self) -> int:
        return DENSITY_DIFFUSIONS.code(self.diffusion)

    @property
    def kernel_alpha(self) -> float:
        return kernel_normalisation(self.kernel, self.h, self.dim)

    @property
    def support(self) -> float:
        return support_radius(self.kernel) * self.h

    def terms(self) -> list[str]:
        """Human-readable list of the terms compiled into the pair loop."""
        out = [f"kernel: {self.kernel} (support {support_radius(self.kernel):g} h)",
               "continuity (density rate)", "pressure gradient (symmetric P/rho^2)"]
        if self.viscosity == "artificial":
            out.append(f"artificial viscosity (Monaghan; alpha={self.alpha:g}, beta={self.beta:g}"
                       + (f"; x {self.wall_viscosity_factor:g} with walls"
                          if self.wall_viscosity_factor != 1.0 else "") + ")")
        if self.viscosity in ("laminar", "laminar_sps"):
            out.append(f"laminar viscosity (Lo & Shao 2002; nu={self.nu:g} m^2/s)")
        if self.viscosity == "laminar_sps":
            out.insert(0, "before the loop: velocity gradient -> SPS stress (separate pass)")
            out.append(f"SPS turbulence stress (Dalrymple & Rogers 2006; Cs={self.smagorinsky:g}, "
                       f"C_I={self.blin:g})")
        if self.diffusion != "none":
            out.append(f"density diffusion ({self.diffusion}; delta={self.delta:g}, fluid-fluid pairs)")
        out.append("gravity")
        if not self.wall_continuity:
            out.append("wall particles: no gather (their density comes from the wall model)")
        if self.precision == "float32":
            out.append("pair loop in float32 (positions relative to the domain's centre)")
        if self.density_filter != "none":
            out.append(f"then every {self.filter_every} steps: {self.density_filter} density filter "
                       "(separate pass)")
        return out

    # Compiled functions and per-run constants, made once per scheme (cached_property writes to
    # the instance dict, which a frozen dataclass allows).
    @cached_property
    def _loop(self):
        return Specialised(pair_rates, self.kernel_id, self.viscosity_id, self.diffusion_id,
                           self.dim)

    @cached_property
    def _listed_loop(self):
        return Specialised(pair_rates_listed, self.kernel_id, self.viscosity_id,
                           self.diffusion_id, self.dim)

    @cached_property
    def _filter(self):
        fn = DENSITY_FILTERS[self.density_filter].data["pass"]
        return Specialised(fn, self.kernel_id, self.dim)

    @cached_property
    def _gradient_pass(self):
        return Specialised(renormalised_density_gradients, self.kernel_id, self.dim)

    @cached_property
    def _sps_pass(self):
        return Specialised(sps_stress_pass, self.kernel_id, self.dim)

    @cached_property
    def loop_constants(self):
        """The pair loop's fixed scalars, in its precision: :class:`PairConstants` less gravity."""
        real = PRECISIONS[self.precision].data["dtype"]
        scalars = tuple(real(v) for v in (
            self.h, self.support, self.kernel_alpha, 0.01 * self.h * self.h, self.alpha, self.beta,
            self.wall_viscosity_factor, self.nu, self.delta * self.h * self.c0))
        return (*scalars, tuple(real(v) for v in self.hydrostatic_coefficients),
                1 if self.wall_continuity else 0)

    @cached_property
    def _work(self) -> dict:
        """Work arrays, (re)made when the particle count changes."""
        return {}

    def _array(self, name, shape, dtype=np.float64):
        a = self._work.get(name)
        if a is None or a.shape != shape or a.dtype != dtype:
            a = self._work[name] = np.zeros(shape, dtype)
        return a

    def work_bytes(self, n: int, n_fluid: int, dim: int) -> int:
        """Bytes of the work arrays the rates and the filter hold for ``n`` particles (what
        ``_work`` holds once they have run): the SPS stress, m/rho for density diffusion, the
        Antuono diffusion's density gradients, the filtered density and, for a float32 loop, the
        float32 copies of the inputs and rates."""
        sps = 6 * n if self.viscosity == "laminar_sps" else 0  # in the loop's precision
        volume = n if self.diffusion != "none" else 0  # m/rho, in the loop's precision
        # float64 gradients, and a float32 copy of them and float64 m/rho for a float32 loop
        gradient = dim * n if self.diffusion == "antuono" else 0
        total = 8 * n_fluid if self.density_filter != "none" else 0
        total += 8 * gradient
        if self.precision == "float32":
            # positions, vel, rho, mass, p/rho^2, c, m/rho, the SPS stress, the gradients,
            # gravity in; d rho/dt, acceleration, viscous maximum out
            total += 4 * ((3 * dim + 6) * n + volume + sps + gradient + dim)
            total += 8 * (n if gradient else 0)
        else:
            total += 8 * (volume + sps)
        return total

    def filter_density(self, particles, cells, step: int) -> bool:
        """Apply the density filter if this step is one of its steps; True if it ran."""
        if self.density_filter == "none" or step % self.filter_every:
            return False
        out = self._array("filtered", (particles.n_fluid,))
        self._filter(particles.pos, particles.rho, particles.mass, particles.n_fluid, cells.cell,
                     cells.ncell, cells.reach, cells.fluid_start, cells.boundary_start, self.h,
                     self.kernel_alpha, out)
        particles.rho[: particles.n_fluid] = out
        return True

    def sps_stress(self, particles, cells):
        """tau/rho^2 per particle, shape (6, n) (zero for walls), for the SPS model, in the pair
        loop's precision."""
        out = self._array("sps", (6, particles.n), PRECISIONS[self.precision].data["dtype"])
        self._sps_pass(particles.pos, particles.vel, particles.rho, particles.mass,
                       particles.n_fluid, cells.cell, cells.ncell, cells.reach, cells.fluid_start,
                       cells.boundary_start, self.h, self.kernel_alpha, self.sps_delta,
                       self.smagorinsky, self.blin, out)
        return out

    def density_gradients(self, particles, cells, volume=None):
        """The fluid's renormalised density gradients (:mod:`pysphysics.gradients`), (dim, n)
        float64, zero for walls: what the Antuono diffusion reads. ``volume``: m/rho in float64
        when the caller has it (the float64 loop's), else made here."""
        out = self._array("grad_rho", (particles.dim, particles.n))
        if volume is None:
            volume = np.divide(particles.mass, particles.rho,
                               out=self._array("volume64", (particles.n,)))
        self._gradient_pass(particles.pos, particles.rho, volume, particles.n_fluid, cells.cell,
                            cells.ncell, cells.reach, cells.fluid_start, self.h,
                            self.kernel_alpha, out, get_num_threads())
        return out

    def rates(self, particles, cells, p_over_rho2, sound, drho, acc, visc_max, gravity,
              passive=None):
        """Evaluate d rho/dt (all particles) and d v/dt (fluid) into ``drho`` and ``acc``;
        ``passive`` (uint8 per particle, 1: not evaluated, its rates 0), None for all."""
        sps = (self.sps_stress(particles, cells) if self.viscosity == "laminar_sps"
               else _NO_SPS[self.precision])
        grid, nthreads, fixed = cells.grid(), get_num_threads(), self.loop_constants
        volume = _NO_VOLUME[self.precision]
        if self.diffusion != "none":  # m/rho in the loop's precision, read by diffusion only
            volume = np.divide(particles.mass, particles.rho, casting="same_kind",
                               out=self._array("volume", (particles.n,), volume.dtype))
        grad_rho = _NO_GRADIENT[self.precision]
        if self.diffusion == "antuono":  # the float64 loop's m/rho serves the gradient pass too
            grad_rho = self.density_gradients(
                particles, cells, volume if volume.dtype == np.float64 else None)
        passive = _NO_PASSIVE if passive is None else passive
        lists = cells.lists()  # None: the rows of cells

        def loop(state, consts, rates):
            if lists is None:
                self._loop(state, grid, consts, rates, nthreads)
            else:
                self._listed_loop(state, grid, lists, consts, rates, nthreads)

        if self.precision == "float64":
            loop(PairState(particles.pos, particles.vel, particles.rho, particles.mass, volume,
                           p_over_rho2, sound, sps, grad_rho, particles.n_fluid, passive),
                 PairConstants(*fixed, gravity), PairRates(drho, acc, visc_max))
            return
        # float32 pair loop: float32 copies in, float64 rates out. Positions are rounded to
        # float32 relative to the cell grid's centre, so that the loop is float32 throughout:
        # float64 positions held it to 4 lanes of 128 bits with a conversion per coordinate, no
        # faster than float64 (benchmarks/NOTES.md).
        n, dim, f = particles.n, particles.dim, np.float32
        pos32 = np.subtract(particles.pos, cells.centre[:, None], casting="same_kind",
                            out=self._array("pos32", particles.pos.shape, f))
        ins = [self._array(name, np.shape(src), f) for name, src in (
            ("vel32", particles.vel), ("rho32", particles.rho), ("mass32", particles.mass),
            ("pr2_32", p_over_rho2), ("sound32", sound), ("g32", gravity))]
        for dst, src in zip(ins, (particles.vel, particles.rho, particles.mass, p_over_rho2, sound,
                                  gravity)):
            np.copyto(dst, src, casting="same_kind")
        outs = [self._array("drho32", (n,), f), self._array("acc32", (dim, n), f),
                self._array("vmax32", (n,), f)]
        vel, rho, mass, pr2, c, g32 = ins
        if self.diffusion == "antuono":
            grad32 = self._array("grad32", grad_rho.shape, f)
            np.copyto(grad32, grad_rho, casting="same_kind")
            grad_rho = grad32
        state = PairState(pos32, vel, rho, mass, volume, pr2, c, sps, grad_rho,
                          particles.n_fluid, passive)
        loop(state, PairConstants(*fixed, g32), PairRates(*outs))
        for dst, src in zip((drho, acc, visc_max), outs):
            np.copyto(dst, src)


_NO_PASSIVE = np.zeros(0, dtype=np.uint8)  # every particle's rates evaluated


@njit(**INLINE)
def _separation(xi, yi, zi, x, y, z, j, dim, h):
    """r_ij = r_i - r_j and r_ij^2 in the pair loop's precision (``dy`` = 0 in 2D). Positions
    in float64 (the CUDA backend's in either precision) are differenced before rounding; the CPU's
    float32 loop reads float32 positions relative to the domain's centre."""
    dx = real(h, xi - x[j])
    dy = real(h, 0.0)
    dz = real(h, zi - z[j])
    r2 = dx * dx + dz * dz
    if dim == 3:
        dy = real(h, yi - y[j])
        r2 += dy * dy
    return dx, dy, dz, r2


@njit(**INLINE)
def fluid_pair(kernel_id, viscosity_id, diffusion_id, dim, i, j, own, fields, consts, sums):
    """The pair (i, j) of a fluid particle's gather added to its ``sums`` = (``ar`` d rho_i/dt,
    ``ax, ay, az`` d v_i/dt less gravity, ``vmax`` max |v_ij . r_ij| / (r_ij^2 + eta^2));
    returns the five sums. The one composition of the terms of :mod:`pysphysics.terms` (the
    module docstring's equations), for every backend: the CPU pair loop (:func:`pair_rates`) and
    the CUDA kernel call it per pair.

    ``own`` = i's fields, hoisted: (x, y, z, vx, vy, vz, rho, P/rho^2, c); ``fields`` = the
    arrays j is read from: (x, y, z, vx, vy, vz, rho, mass, m/rho, P/rho^2, c, SPS tau/rho^2,
    renormalised density gradients (dim, n), read by the Antuono diffusion only);
    ``consts`` = (h, 1/h, kernel alpha, eta^2, support^2, 2h, ha, hb, dd, Fourtakas (a, b),
    nu0) with ``ha, hb`` = alpha/2, beta/2 (times the wall factor for wall neighbours) and
    ``dd`` = -2 delta h c0 (0 for wall neighbours: diffusion acts between fluid particles only).
    Grouped in tuples because a call of over 30 arguments is compiled as a ``*args`` call, which
    numba does not inline."""
    xi, yi, zi, vxi, vyi, vzi, rhoi, pri, ci = own
    x, y, z, vx, vy, vz, rho, mass, volume, p_over_rho2, sound, sps, grad_rho = fields
    h, inv_h, kernel_alpha, eta2, support2, two_h, ha, hb, dd, hydrostatic_coef, nu0 = consts
    ar, ax, ay, az, vmax = sums
    dx, dy, dz, r2 = _separation(xi, yi, zi, x, y, z, j, dim, h)
    zero = real(h, 0.0)
    # Branch-free: the clamped kernel gradient is zero outside the support and zeroes every term
    # (25 % faster than a masked body in float64).
    q = math.sqrt(r2) * inv_h  # math.sqrt: np.sqrt has no CUDA lowering
    f = kernel_gradient(kernel_id, q, kernel_alpha, h)
    dvx = vxi - vx[j]
    dvy = zero
    dvz = vzi - vz[j]
    vdotr = dvx * dx + dvz * dz
    if dim == 3:
        dvy = vyi - vy[j]
        vdotr += dvy * dy
    mj = mass[j]
    rhoj = rho[j]
    r2e = r2 + eta2
    inv_rho_sum = zero
    inv_both = zero
    if viscosity_id == NO_VISCOSITY:
        inv_r2e = real(h, 1.0) / r2e
    else:
        inv_r2e, inv_rho_sum, inv_both = pair_reciprocals(r2e, rhoi + rhoj)
    w = vdotr * inv_r2e
    mf = mj * f
    ar += continuity_term(mf, vdotr)
    if diffusion_id != NO_DIFFUSION:
        linear_part = zero
        if diffusion_id == ANTUONO:  # (<grad rho>_i + <grad rho>_j) . r_ij / 2
            linear_part = (grad_rho[0, i] + grad_rho[0, j]) * dx
            linear_part += (grad_rho[dim - 1, i] + grad_rho[dim - 1, j]) * dz
            if dim == 3:
                linear_part += (grad_rho[1, i] + grad_rho[1, j]) * dy
            linear_part *= real(h, 0.5)
        ar += density_diffusion(rhoi, rhoj, volume[j], f, r2, inv_r2e, dz, dd, hydrostatic_coef,
                                diffusion_id == FOURTAKAS, diffusion_id == ANTUONO, linear_part)
    coef = pressure_term(pri, p_over_rho2[j])
    if viscosity_id == ARTIFICIAL_VISCOSITY:
        coef += artificial_viscosity(w, inv_rho_sum, two_h, ci, sound[j], ha, hb)
    vmax = fmax(vmax, abs(w) if r2 < support2 else zero)
    s = -mf * coef
    ax += s * dx
    az += s * dz
    if dim == 3:
        ay += s * dy
    if viscosity_id == LAMINAR_VISCOSITY or viscosity_id == LAMINAR_SPS:
        lam = laminar_viscosity(mf, r2, inv_both, nu0)
        ax += lam * dvx
        az += lam * dvz
        if dim == 3:
            ay += lam * dvy
    if viscosity_id == LAMINAR_SPS:
        # sum_j m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad_i W_ij
        txx = sps[0, i] + sps[0, j]
        txz = sps[1, i] + sps[1, j]
        tzz = sps[2, i] + sps[2, j]
        ax += mf * (txx * dx + txz * dz)
        az += mf * (txz * dx + tzz * dz)
        if dim == 3:
            txy = sps[3, i] + sps[3, j]
            tyy = sps[4, i] + sps[4, j]
            tyz = sps[5, i] + sps[5, j]
            ax += mf * txy * dy
            ay += mf * (txy * dx + tyy * dy + tyz * dz)
            az += mf * tyz * dy
    return ar, ax, ay, az, vmax


@njit(**INLINE)
def block_constants(blk, h, inv_h, kernel_alpha, eta2, support2, two_h, half_alpha, half_beta,
                    wall_factor, minus_two_dhc0, hydrostatic_coef, nu0):
    """:func:`fluid_pair`'s ``consts`` for a fluid particle's neighbours in block ``blk`` (0 the
    fluid, 1 the walls), for every backend: density diffusion acts between fluid particles only
    (not on or from walls), and the walls' artificial viscosity is scaled by ``wall_factor`` (a
    friction the wall need not have)."""
    if blk == 0:
        return (h, inv_h, kernel_alpha, eta2, support2, two_h, half_alpha, half_beta,
                minus_two_dhc0, hydrostatic_coef, nu0)
    return (h, inv_h, kernel_alpha, eta2, support2, two_h, half_alpha * wall_factor,
            half_beta * wall_factor, real(h, 0.0), hydrostatic_coef, nu0)


@njit(**INLINE)
def wall_pair(kernel_id, dim, i, j, x, y, z, vx, vy, vz, mass, h, inv_h, kernel_alpha):
    """m_j v_ij . grad_i W_ij: the fluid particle j's part of wall particle i's d rho_i/dt (the
    continuity equation of dynamic boundaries), for every backend."""
    dx, dy, dz, r2 = _separation(x[i], y[i], z[i], x, y, z, j, dim, h)
    vdotr = (vx[i] - vx[j]) * dx + (vz[i] - vz[j]) * dz
    if dim == 3:
        vdotr += (vy[i] - vy[j]) * dy
    f = kernel_gradient(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha, h)
    return continuity_term(mass[j] * f, vdotr)


@njit(**SERIAL)
def wall_continuity_rates(kernel_id, dim, lo, hi, wall_blocks, x, y, z, vx, vy, vz, mass, cell,
                          ncell, reach, fluid_start, h, kernel_alpha, drho, visc_max, passive,
                          masked, ranges):
    """d rho_i/dt = sum_j m_j v_ij . grad_i W_ij over the fluid for wall particles lo..hi-1
    (``wall_blocks`` 1), or 0 (0: the wall model sets their density, or ``masked`` and
    ``passive[i]``: see :class:`PairState`); ``visc_max`` of walls is 0.

    Of a wall particle's rates only d rho/dt is used (dynamic boundaries): its acceleration is
    not, the density diffusion skips walls, and |v_ij . r_ij| / (r_ij^2 + eta^2) of a wall-fluid
    pair is symmetric, so it is already in the fluid particle's maximum. So no pressure,
    viscosity or division per pair. The walls of a cell are consecutive: once one finds no fluid
    in its rows of cells, the others of that cell skip the search; the others of a wet cell reuse
    its rows' index ranges (``ranges``, (nrows, 2) or larger, overwritten). A function of its
    own, called once per chunk by :func:`pair_rates`: inlined there, numba's typing of the
    parallel loop took 7 s longer on a cold start; called once per particle, the calls cost 13 %
    of a 3D evaluation.
    """
    kernel_id = literally(kernel_id)
    dim = literally(dim)
    inv_h = real(h, 1.0) / h
    nrows = (2 * reach + 1) ** (dim - 1)
    dry_cell = -1
    ranged_cell = -1
    for i in range(lo, hi):
        ar = real(h, 0.0)
        visc_max[i] = ar
        if wall_blocks and cell[i] != dry_cell and not (masked and passive[i]):
            if cell[i] != ranged_cell:
                ranged_cell = cell[i]
                fill_row_ranges(ranged_cell, ncell, dim, fluid_start, reach, nrows, ranges)
            wet = False
            for row in range(nrows):
                j0 = ranges[row, 0]
                j1 = ranges[row, 1]
                for j in range(np.uint64(j0), np.uint64(j1)):  # i's loads hoisted by the compiler
                    ar += wall_pair(kernel_id, dim, i, j, x, y, z, vx, vy, vz, mass, h, inv_h,
                                    kernel_alpha)
                wet = wet or j1 > j0
            if not wet:
                dry_cell = cell[i]
        drho[i] = ar


@njit(**INLINE)
def store_fluid_rates(i, dim, ar, ax, ay, az, vmax, gravity, drho, visc_max, acc):
    """Fluid particle i's sums into :class:`PairRates`' arrays: d rho/dt, the viscous maximum
    and the acceleration plus ``gravity``."""
    drho[i] = ar
    visc_max[i] = vmax
    acc[0, i] = ax + gravity[0]
    if dim == 3:
        acc[1, i] = ay + gravity[1]
    acc[dim - 1, i] = az + gravity[dim - 1]


@njit(**INLINE)
def store_passive_rates(i, dim, drho, visc_max, acc):
    """Zero rates for fluid particle i (a passive particle's, :class:`PairState`)."""
    drho[i] = 0.0
    visc_max[i] = 0.0
    for d in range(dim):
        acc[d, i] = 0.0


@njit(**PARALLEL)
def pair_rates(kernel_id, viscosity_id, diffusion_id, dim, state, grid, consts, out, nthreads):
    """Fused gather loop: one pass over the neighbours of every particle, no atomics.

    Reads ``state`` (:class:`PairState`), ``grid`` (:class:`pysphysics.neighbours.CellGrid`) and
    ``consts`` (:class:`PairConstants`); writes into ``out`` (:class:`PairRates`) ``drho[i]`` for
    every particle, ``acc[:, i]`` (gravity included) for fluid particles and
    ``visc_max[i] = max_j |v_ij . r_ij| / (r_ij^2 + eta^2)`` for the viscous time-step condition,
    for fluid particles; the walls' ``drho`` (and ``visc_max`` = 0) come from
    :func:`wall_continuity_rates`, called once per chunk.
    ``consts.wall_blocks``: 1 when wall particles gather from the fluid (their continuity
    equation), 0 when the wall model sets their density (``drho`` and ``visc_max`` of walls are
    then 0). ``nthreads``: numba's thread count at the call (one prange item per thread).
    One division and one square root per pair (``pair_reciprocals``).
    """
    kernel_id = literally(kernel_id)
    viscosity_id = literally(viscosity_id)
    diffusion_id = literally(diffusion_id)
    dim = literally(dim)
    # The groups unpacked once, here: the loop below reads plain arrays and scalars, as it did
    # when they were 33 arguments (the same compiled body).
    pos, vel, rho, mass = state.pos, state.vel, state.rho, state.mass
    volume, p_over_rho2, sound, sps = state.volume, state.p_over_rho2, state.sound, state.sps
    n_fluid = state.n_fluid
    passive = state.passive
    masked = passive.size > 0
    cell, ncell, reach = grid.cell, grid.ncell, grid.reach
    fluid_start, boundary_start = grid.fluid_start, grid.boundary_start
    h, support, kernel_alpha, eta2 = consts.h, consts.support, consts.kernel_alpha, consts.eta2
    visc_alpha, visc_beta, nu0 = consts.visc_alpha, consts.visc_beta, consts.nu0
    wall_factor = consts.visc_wall_factor
    delta_h_c0, hydrostatic_coef = consts.delta_h_c0, consts.hydrostatic_coef
    wall_blocks, gravity = consts.wall_blocks, consts.gravity
    drho, acc, visc_max = out.drho, out.acc, out.visc_max
    n = rho.size
    support2 = support * support
    two_h = real(h, 2.0) * h
    half_alpha = real(h, 0.5) * visc_alpha
    half_beta = real(h, 0.5) * visc_beta
    minus_two_dhc0 = real(h, -2.0) * delta_h_c0
    inv_h = real(h, 1.0) / h
    nrows = (2 * reach + 1) ** (dim - 1)
    x = pos[0]
    y = pos[1]
    z = pos[dim - 1]
    vx = vel[0]
    vy = vel[1]
    vz = vel[dim - 1]
    # Chunks of consecutive particles (cache locality) dealt out round-robin, one prange item per
    # thread: each thread gets every T-th chunk of the fluid (heavy: two blocks) and of the walls
    # (light; dry walls almost free), whatever the fluid's share and wherever the work is. On 2
    # threads a 3D dam-break step (11 % fluid) took 0.68x the time of halves interleaved (one
    # thread had all the fluid), a 2D one 0.97x; 1 thread 1-2 % slower (benchmarks/NOTES.md).
    fields = (x, y, z, vx, vy, vz, rho, mass, volume, p_over_rho2, sound, sps, state.grad_rho)
    nchunks = (n + CHUNK - 1) // CHUNK
    for t in prange(nthreads):
        # The index ranges of the rows of cells around the last cell searched: the particles of a
        # cell are consecutive and share them (about 3 in 2D, 5 in 3D).
        ranges = np.empty((2 * nrows, 2), dtype=np.int64)
        for chunk in range(t, nchunks, nthreads):
            lo = chunk * CHUNK
            hi = min(lo + CHUNK, n)
            ranged_cell = -1
            if hi > n_fluid:  # the chunk's walls
                wall_continuity_rates(kernel_id, dim, max(lo, n_fluid), hi, wall_blocks, x, y, z,
                                      vx, vy, vz, mass, cell, ncell, reach, fluid_start, h,
                                      kernel_alpha, drho, visc_max, passive, masked, ranges)
            for i in range(lo, min(hi, n_fluid)):
                if masked and passive[i]:
                    drho[i] = 0.0
                    visc_max[i] = 0.0
                    for d in range(dim):
                        acc[d, i] = 0.0
                    continue
                own = (x[i], y[i], z[i], vx[i], vy[i], vz[i], rho[i], p_over_rho2[i], sound[i])
                if cell[i] != ranged_cell:
                    ranged_cell = cell[i]
                    cc = cell_coords(ranged_cell, ncell, dim)
                    for r in range(2 * nrows):
                        ranges[r, 0], ranges[r, 1] = block_row_range(
                            cc, r, nrows, ncell, dim, fluid_start, boundary_start, reach)
                zero = real(h, 0.0)  # accumulators in the loop's precision
                ar = zero
                ax = zero
                ay = zero
                az = zero
                vmax = zero
                # The blocks' rows of cells as two loops, not one over all the ranges: the fluid
                # block's rows carry the diffusion term.
                for blk in range(2):
                    pair_consts = block_constants(blk, h, inv_h, kernel_alpha, eta2, support2,
                                                  two_h, half_alpha, half_beta, wall_factor,
                                                  minus_two_dhc0, hydrostatic_coef, nu0)
                    for row in range(nrows):
                        j0 = ranges[blk * nrows + row, 0]
                        j1 = ranges[blk * nrows + row, 1]
                        for j in range(np.uint64(j0), np.uint64(j1)):
                            ar, ax, ay, az, vmax = fluid_pair(
                                kernel_id, viscosity_id, diffusion_id, dim, i, j, own, fields,
                                pair_consts, (ar, ax, ay, az, vmax))
                # Written out, not store_fluid_rates: with the helpers the 2D float64 loop
                # compiled 3.5 % slower and its sums rounded otherwise (benchmarks/NOTES.md).
                drho[i] = ar
                visc_max[i] = vmax
                acc[0, i] = ax + gravity[0]
                if dim == 3:
                    acc[1, i] = ay + gravity[1]
                acc[dim - 1, i] = az + gravity[dim - 1]


@njit(**SERIAL)
def listed_fluid_rates(kernel_id, viscosity_id, diffusion_id, dim, lo, hi, fields, fluid_consts,
                       wall_consts, lists, gravity, drho, visc_max, acc, passive, masked):
    """The rates of fluid particles lo..hi-1 over their neighbour lists (``lists``, see
    :func:`pair_rates_listed`): the fluid neighbours with ``fluid_consts``, then the walls with
    ``wall_consts`` (:func:`block_constants`). A function of its own, called once per chunk:
    compiled inside the parallel loop the same gathers ran 1.6 times slower than as a serial
    function (benchmarks/NOTES.md)."""
    kernel_id = literally(kernel_id)
    viscosity_id = literally(viscosity_id)
    diffusion_id = literally(diffusion_id)
    dim = literally(dim)
    first, split, last, index = lists
    x, y, z, vx, vy, vz, rho = fields[0], fields[1], fields[2], fields[3], fields[4], fields[5], \
        fields[6]
    p_over_rho2, sound = fields[9], fields[10]
    for i in range(lo, hi):
        if masked and passive[i]:
            store_passive_rates(i, dim, drho, visc_max, acc)
            continue
        own = (x[i], y[i], z[i], vx[i], vy[i], vz[i], rho[i], p_over_rho2[i], sound[i])
        zero = real(fluid_consts[0], 0.0)
        ar = zero
        ax = zero
        ay = zero
        az = zero
        vmax = zero
        for k in range(np.uint64(first[i]), np.uint64(split[i])):
            ar, ax, ay, az, vmax = fluid_pair(kernel_id, viscosity_id, diffusion_id, dim, i,
                                              index[k], own, fields, fluid_consts,
                                              (ar, ax, ay, az, vmax))
        for k in range(np.uint64(split[i]), np.uint64(last[i])):
            ar, ax, ay, az, vmax = fluid_pair(kernel_id, viscosity_id, diffusion_id, dim, i,
                                              index[k], own, fields, wall_consts,
                                              (ar, ax, ay, az, vmax))
        store_fluid_rates(i, dim, ar, ax, ay, az, vmax, gravity, drho, visc_max, acc)


@njit(**PARALLEL)
def pair_rates_listed(kernel_id, viscosity_id, diffusion_id, dim, state, grid, lists, consts, out,
                      nthreads):
    """:func:`pair_rates` with the fluid particles' gathers over neighbour lists
    (:class:`pysphysics.neighbour_lists.VerletCells`): ``lists = (first, split, last, index)``,
    fluid particle i's fluid neighbours ``index[first[i]:split[i]]``, its wall neighbours
    ``index[split[i]:last[i]]``, each in the rows' order. The same :func:`fluid_pair` per pair
    and the same block constants; the listed pairs outside the support add exact zeros (the
    clamped kernel gradient), so the rates are those of the rows over the same sort, to
    round-off. The walls' continuity equation still gathers over the (conservative) rows of
    cells: :func:`wall_continuity_rates`, once per chunk."""
    kernel_id = literally(kernel_id)
    viscosity_id = literally(viscosity_id)
    diffusion_id = literally(diffusion_id)
    dim = literally(dim)
    pos, vel, rho, mass = state.pos, state.vel, state.rho, state.mass
    volume, p_over_rho2, sound, sps = state.volume, state.p_over_rho2, state.sound, state.sps
    n_fluid = state.n_fluid
    passive = state.passive
    masked = passive.size > 0
    first, split, last, index = lists
    h, support, kernel_alpha, eta2 = consts.h, consts.support, consts.kernel_alpha, consts.eta2
    wall_factor, gravity = consts.visc_wall_factor, consts.gravity
    wall_blocks = consts.wall_blocks
    # the groups unpacked here: numba passes no tuple of tuples into the parallel body
    cell, ncell, reach, fluid_start = grid.cell, grid.ncell, grid.reach, grid.fluid_start
    drho, acc, visc_max = out.drho, out.acc, out.visc_max
    n = rho.size
    support2 = support * support
    inv_h = real(h, 1.0) / h
    two_h = real(h, 2.0) * h
    nrows = (2 * reach + 1) ** (dim - 1)
    x = pos[0]
    y = pos[1]
    z = pos[dim - 1]
    vx = vel[0]
    vy = vel[1]
    vz = vel[dim - 1]
    fields = (x, y, z, vx, vy, vz, rho, mass, volume, p_over_rho2, sound, sps, state.grad_rho)
    half_alpha = real(h, 0.5) * consts.visc_alpha
    half_beta = real(h, 0.5) * consts.visc_beta
    minus_two_dhc0 = real(h, -2.0) * consts.delta_h_c0
    hydrostatic_a, hydrostatic_b = consts.hydrostatic_coef  # as scalars into the parfor
    nu0 = consts.nu0
    nchunks = (n + CHUNK - 1) // CHUNK
    for t in prange(nthreads):  # chunks dealt round-robin, as in pair_rates
        ranges = np.empty((nrows, 2), dtype=np.int64)
        for chunk in range(t, nchunks, nthreads):
            lo = chunk * CHUNK
            hi = min(lo + CHUNK, n)
            if hi > n_fluid:
                wall_continuity_rates(kernel_id, dim, max(lo, n_fluid), hi, wall_blocks, x, y, z,
                                      vx, vy, vz, mass, cell, ncell, reach, fluid_start, h,
                                      kernel_alpha, drho, visc_max, passive, masked, ranges)
            if lo < n_fluid:
                fluid_consts = block_constants(0, h, inv_h, kernel_alpha, eta2, support2, two_h,
                                               half_alpha, half_beta, wall_factor,
                                               minus_two_dhc0, (hydrostatic_a, hydrostatic_b),
                                               nu0)
                wall_consts = block_constants(1, h, inv_h, kernel_alpha, eta2, support2, two_h,
                                              half_alpha, half_beta, wall_factor,
                                              minus_two_dhc0, (hydrostatic_a, hydrostatic_b),
                                              nu0)
                listed_fluid_rates(kernel_id, viscosity_id, diffusion_id, dim, lo,
                                   min(hi, n_fluid), fields, fluid_consts, wall_consts, lists,
                                   gravity, drho, visc_max, acc, passive, masked)


#: The pair loop's precision (``physics.precision``); the state and the integration stay float64.
PRECISIONS = Registry(
    "physics.precision", "floating-point precision of the pair loop (the state and the time "
    "integration stay float64)", "float64", [
        Method("float64", "double precision", data={"dtype": np.float64}),
        Method("float32", "single precision: faster; positions enter the pair loop relative to "
               "the domain's centre, so a tank far from the origin keeps its accuracy",
               data={"dtype": np.float32}),
    ])
#: placeholder argument when the SPS term is not in the loop
_NO_SPS = {m.name: np.zeros((6, 1), m.data["dtype"]) for m in PRECISIONS}
_NO_VOLUME = {m.name: np.zeros(1, m.data["dtype"]) for m in PRECISIONS}  # m/rho, no diffusion
#: placeholder when the Antuono diffusion is not in the loop (its gradients are not read)
_NO_GRADIENT = {m.name: np.zeros((3, 1), m.data["dtype"]) for m in PRECISIONS}
