"""The step loop on one slab of the domain: a backend that wraps the backend of the step loop
(the CPU's, or any other) from outside, so that the terms, the scheme and the integrators do not
know that their particles are a piece of the whole.

Each rank holds the particles of its slab (:mod:`.decomposition`), the **owned** ones, and after
them copies of its neighbours' particles within ``halo_width`` of the cuts, the **halos**. The
halos sit in the fluid and wall blocks like any other particle, so the cell list and the pair
loop see them as neighbours; they are told apart by the particle extra ``mpi_tag`` (the cell sort
permutes it with them): ``-(1 + slot)`` for a halo (its slot in the list received from the left
neighbour, then the right one), and for an owned particle its slots in the lists sent to the left
(bits 0-30, plus one) and right (bits 31-61, plus one) neighbours, 0 when it is sent nowhere.

What the wrapper adds to each operation of a step:

- ``sort``: when a particle may have moved more than half the halo's skin since the last
  **rebuild** (``REF`` holds where each was then), a rebuild: the halos are dropped; the slabs
  are re-cut when the fluid per rank is out of balance; particles outside their rank's slab
  **migrate** with their whole state (ids, extras: the integrators' and motions' state); the halos
  are sent afresh (their whole state). Otherwise the halos are only refreshed. Then the inner
  backend sorts by cell. Between rebuilds a particle may stray up to half the skin past its
  slab: its owner keeps it, and the skin keeps it within its neighbours' halos.
- ``apply_walls``, ``update_pressure``, ``filter_density``: before them the halos' positions,
  velocities and densities are **refreshed** from their owners (when anything has changed them
  since: an integrator update, the damping zone, the wall pass, the filter), one non-blocking
  exchange with each neighbour. Every pass reading neighbours then sees the owners' state: the
  mDBC wall densities the owners computed, the predicted half-step state, the filtered density.
- ``pair_rates``: the halos' rates are not evaluated (``sim.passive``: the pair loop skips their
  rows and writes 0), which saves their work and keeps the time step's maxima those of owned
  particles (a halo's velocity and sound speed are its owner's); the integrators move halos with
  zero rates, and the next refresh replaces them.
- ``step_maxima``: maxima and the non-finite count reduced over the ranks: every rank takes the
  same step.
- ``classify``: the guards count owned particles only, summed over the ranks; when a guard fails
  on one rank, every rank raises it (``GuardFailure`` with no offending particle of its own),
  so all stop at the same step, and the runner prints one message.

The halo is one kernel support wide (two with the SPS stress, whose per-particle pass the pair
loop reads from neighbours), plus the skin: an owned particle and a neighbour of it each moved
less than half the skin since the rebuild, so the neighbour was within the halo's width of the
cut then, and is a halo now. Each pass that reads a neighbour reads it at distance < support,
and refreshed halos carry the owners' values, so the owned particles' rates are those of a
serial run, up to the order of the sums.
"""

from __future__ import annotations

import time

import numpy as np

from ..backends import Backend, IntegrationKernels
from ..guards import EXIT_DIVERGED, EXIT_PARTICLES_LOST, GuardFailure
from .decomposition import (
    BALANCE_STEPS,
    REBALANCE_IMBALANCE,
    Slabs,
    histogram,
    imbalance,
)

TAG = "mpi_tag"
#: every particle's position at the last halo rebuild (the displacement since decides the next)
REF = "mpi_ref"
#: the particle extras of the wrapper's own, neither sent, checkpointed nor written
OWN_EXTRAS = ("extra_" + TAG, "extra_" + REF)
_SLOT_BITS = 31
_SLOT_MASK = (1 << _SLOT_BITS) - 1
#: halo skin, in kernel supports: the halo is rebuilt (and particles migrate) only once some
#: particle may have moved half of it since the last rebuild, counting the step to come; the
#: sorts between rebuilds only refresh the halos. 0.3 supports: a rebuild every ~10 steps of a
#: dam break's surge for 20 % more halo than the kernel needs (at 0.1, every step)
HALO_SKIN = 0.3


class DecompositionError(ValueError):
    """The run cannot be split this way (more ranks than slabs of one halo width)."""


def _check_widths(slabs: Slabs, halo_width: float) -> None:
    widths = slabs.widths()
    if widths.size > 2 and widths[1:-1].min() < halo_width:
        raise DecompositionError(
            f"{slabs.ranks} ranks cut the domain into slabs as narrow as {widths[1:-1].min():.4g} m "
            f"along {'xyz'[slabs.axis]}, less than the halo width {halo_width:.4g} m (the kernel's "
            f"reach): use fewer ranks, or a finer resolution")


def _state(p) -> dict:
    return {k: v for k, v in p.state_arrays().items() if k not in OWN_EXTRAS}


def _take(arrays: dict, idx) -> dict:
    return {k: np.ascontiguousarray(a[..., idx]) for k, a in arrays.items()}


def _assemble(p, parts) -> None:
    """Set the particle arrays of ``p`` to the fluid of every part, then the walls of every part
    (``parts``: ``(arrays, n_fluid)`` in order)."""
    keys = parts[0][0].keys()
    out = {}
    for k in keys:
        blocks = [a[k][..., :nf] for a, nf in parts] + [a[k][..., nf:] for a, nf in parts]
        out[k] = np.ascontiguousarray(np.concatenate(blocks, axis=-1))
    p.pos, p.vel, p.rho, p.mass = out["pos"], out["vel"], out["rho"], out["mass"]
    p.kind, p.pid = out["kind"], out["pid"]
    p.n_fluid = int(sum(nf for _, nf in parts))
    # the same dict, refilled: an integrator may hold it across a sort (the leapfrog does)
    p.extras.clear()
    p.extras.update({k[len("extra_"):]: v for k, v in out.items() if k.startswith("extra_")})


class DistributedBackend(Backend):
    """A backend over one slab (module docstring); ``inner`` does the work on the particles."""

    name = "mpi"

    def __init__(self, inner, world, slabs: Slabs, halo_width: float, skin: float):
        self.inner, self.world, self.slabs = inner, world, slabs
        self.halo_width, self.skin = float(halo_width), float(skin)
        self._need_rebuild = True
        self.first_step = 0  # the step count when the run was split (the log's count)
        #: compute seconds (the inner backend's passes over the particles) and sorts since the
        #: slabs were last cut or balance last checked: what the re-cut balances
        self._work_s, self._work_steps = 0.0, 0
        self._stale = True
        self._send = (np.zeros(0, np.int64), np.zeros(0, np.int64))  # to the left, right
        self._halo = (np.zeros(0, np.int64), np.zeros(0, np.int64))  # from the left, right
        self._halo_all = np.zeros(0, np.int64)
        self._owned = np.zeros(0, np.int64)
        #: the whole run's particles (owned, summed over the ranks)
        self.global_count = 0
        #: counters for the log and the benchmark: particles migrated from this rank, re-cuts,
        #: halo particles held now, and seconds spent exchanging (migration + halos, refreshes)
        self.stats = {"migrated": 0, "recuts": 0, "halo": 0, "exchange_s": 0.0,
                      "refresh_s": 0.0, "rebuilds": 0}
        inner_kernels = inner.integrate
        self._integrate = IntegrationKernels(*(self._marking(f) for f in inner_kernels))

    def __repr__(self) -> str:
        return f"DistributedBackend({self.inner!r}, rank {self.world.rank} of {self.world.size})"

    def _marking(self, kernel):
        def update(*args):
            kernel(*args)
            self._stale = True
        update.__doc__ = kernel.__doc__
        return update

    @property
    def integrate(self) -> IntegrationKernels:
        return self._integrate

    # --- the particles this rank owns -------------------------------------------------------------
    def owned(self) -> np.ndarray:
        """Indices of the owned particles (fluid first), in the present order."""
        return self._owned

    # --- where the state lives ------------------------------------------------------------------
    def to_device(self, sim) -> None:
        self.inner.to_device(sim)
        self._need_rebuild = True  # a new host state (restore, dropped particles): new halos

    def to_host(self, sim, names=None) -> None:
        self.inner.to_host(sim, names)

    def copy(self, dst, src) -> None:
        self.inner.copy(dst, src)

    def snapshot(self, sim) -> None:
        self.inner.snapshot(sim)

    # --- the sort: migration and halos ------------------------------------------------------------
    def sort(self, sim, boundary: bool) -> None:
        t0 = time.perf_counter()
        if self._rebuild_due(sim):
            self.inner.to_host(sim)
            self._redistribute(sim)
            sim.particles.extras[REF] = sim.particles.pos.copy()
            sim.resized()
            self.inner.to_device(sim)
            self._need_rebuild = False
            self.stats["rebuilds"] += 1
            boundary = True  # the particle count changed: both blocks
            self.stats["exchange_s"] += time.perf_counter() - t0
        else:
            self.fresh_halos(sim)  # where their owners have them, then into their cells
        self.inner.sort(sim, boundary=boundary)
        self._index(sim.particles)
        sim.passive = (sim.particles.extras[TAG] < 0).view(np.uint8)  # the halos' rows
        self._stale = False
        self._work_steps += 1

    def _rebuild_due(self, sim) -> bool:
        """Whether some particle may have moved more than half the skin since the last rebuild
        by the end of the step to come (its displacement so far, plus twice the last step's
        fastest fluid particle's, for the acceleration in the step); collective."""
        if self._need_rebuild or REF not in sim.particles.extras:
            return True
        p = sim.particles
        moved = np.sum((p.pos - p.extras[REF]) ** 2, axis=0).max(initial=0.0)
        ahead = 2.0 * sim.max_speed * min(sim._last_dt, 1e30)
        far = (np.sqrt(self.world.max([moved])[0]) + ahead) > 0.5 * self.skin
        return bool(far)

    def _redistribute(self, sim) -> None:
        p, world, rank = sim.particles, self.world, self.world.rank
        if TAG in p.extras:  # drop the halos
            keep = np.flatnonzero(p.extras[TAG] >= 0)
            nf = int(np.searchsorted(keep, p.n_fluid))
            _assemble(p, [(_take(_state(p), keep), nf)])
        work = np.array(world.allgather((p.n_fluid, p.n, self._work_s)))
        self.global_count = int(work[:, 1].sum())
        axis = self.slabs.axis
        lo, hi = self.slabs.lower, self.slabs.upper
        measured = self._work_steps >= BALANCE_STEPS and np.all(work[:, 2] > 0)
        if measured:  # by the compute time each rank spent since the last cut
            uneven = imbalance(work[:, 2]) > REBALANCE_IMBALANCE
        else:  # by the fluid, the first time
            uneven = imbalance(work[:, 0]) > REBALANCE_IMBALANCE
        if uneven:
            if measured:  # each particle weighted by its rank's time per particle
                cost = work[rank, 2] / max(p.n, 1)
                hist = world.sum(histogram(p.pos[axis], lo, hi, weights=cost))
            else:
                hist = world.sum(histogram(p.pos[axis, :p.n_fluid], lo, hi))
            slabs = Slabs.balanced(hist, axis, lo, hi, world.size)
            try:
                _check_widths(slabs, self.halo_width)
                self.slabs = slabs
                self.stats["recuts"] += 1
            except DecompositionError:
                pass  # keep the cuts: balanced ones would be narrower than the halo
        if uneven or measured:
            self._work_s, self._work_steps = 0.0, 0
        # migration: every particle to the rank of its slab, with its whole state
        dest = self.slabs.owner(p.pos[axis])
        leaving = dest != rank
        if world.sum(np.array([np.count_nonzero(leaving)]))[0]:
            state = _state(p)
            packs = []
            for r in range(world.size):
                idx = np.flatnonzero(dest == r) if r != rank else np.zeros(0, np.int64)
                packs.append((_take(state, idx), int(np.searchsorted(idx, p.n_fluid)))
                             if idx.size else None)
            received = [x for x in world.alltoall(packs) if x is not None]
            stay = np.flatnonzero(~leaving)
            self.stats["migrated"] += int(np.count_nonzero(leaving))
            _assemble(p, [(_take(state, stay), int(np.searchsorted(stay, p.n_fluid)))]
                      + received)
        # halos: the whole state of the particles within the halo width of each cut
        lo, hi = self.slabs.bounds(rank)
        x = p.pos[axis]
        w = self.halo_width
        send_left = np.flatnonzero(x < lo + w) if rank > 0 else np.zeros(0, np.int64)
        send_right = (np.flatnonzero(x >= hi - w) if rank < world.size - 1
                      else np.zeros(0, np.int64))
        state = _state(p)
        nf = p.n_fluid

        def pack(idx):
            return _take(state, idx), int(np.searchsorted(idx, nf))

        comm = world.comm
        from_left = from_right = None
        if rank % 2 == 0:  # pairwise, even ranks first: no cycle of blocking sends
            if rank < world.size - 1:
                from_right = comm.sendrecv(pack(send_right), dest=rank + 1, source=rank + 1)
            if rank > 0:
                from_left = comm.sendrecv(pack(send_left), dest=rank - 1, source=rank - 1)
        else:
            from_left = comm.sendrecv(pack(send_left), dest=rank - 1, source=rank - 1)
            if rank < world.size - 1:
                from_right = comm.sendrecv(pack(send_right), dest=rank + 1, source=rank + 1)
        tag = np.zeros(p.n, dtype=np.int64)
        tag[send_left] += np.arange(1, send_left.size + 1, dtype=np.int64)
        tag[send_right] += np.arange(1, send_right.size + 1, dtype=np.int64) << _SLOT_BITS
        state["extra_" + TAG] = tag
        # halo slots: those from the left first, then those from the right
        n_left = 0 if from_left is None else from_left[0]["rho"].size
        parts = [(state, nf)]
        for received, first in ((from_left, 0), (from_right, n_left)):
            if received is not None:
                arrays, nfr = received
                arrays["extra_" + TAG] = -(1 + first + np.arange(arrays["rho"].size))
                parts.append((arrays, nfr))
        self._n_left = n_left
        _assemble(p, parts)

    def _index(self, p) -> None:
        """The send and halo index lists, from the tags as the cell sort left them."""
        tag = p.extras[TAG]
        halo = np.flatnonzero(tag < 0)
        slot = -tag[halo] - 1
        left = slot < self._n_left
        from_left = np.empty(np.count_nonzero(left), np.int64)
        from_left[slot[left]] = halo[left]
        from_right = np.empty(halo.size - from_left.size, np.int64)
        from_right[slot[~left] - self._n_left] = halo[~left]
        owned = np.flatnonzero(tag >= 0)
        sends = []
        for shift in (0, _SLOT_BITS):
            s = (tag[owned] >> shift) & _SLOT_MASK
            sel = s > 0
            idx = np.empty(np.count_nonzero(sel), np.int64)
            idx[s[sel] - 1] = owned[sel]
            sends.append(idx)
        self._send = tuple(sends)
        self._halo = (from_left, from_right)
        self._halo_all = halo
        self._owned = owned
        self._halo_fluid = halo[halo < p.n_fluid]
        self.stats["halo"] = int(halo.size)

    # --- the halo refresh -------------------------------------------------------------------------
    def refresh(self, sim) -> None:
        """Copy the owners' positions, velocities and densities into the halos (collective)."""
        t0 = time.perf_counter()
        self.inner.to_host(sim)
        p, world = sim.particles, self.world
        MPI, comm, rank = world.MPI, world.comm, world.rank
        requests, inbox = [], []
        for side, neighbour in ((0, rank - 1), (1, rank + 1)):
            if not 0 <= neighbour < world.size:
                continue
            send = self._send[side]
            out = np.ascontiguousarray(np.vstack([p.pos[:, send], p.vel[:, send], p.rho[None, send]]))
            into = np.empty((out.shape[0], self._halo[side].size))
            requests.append(comm.Irecv(into, source=neighbour, tag=7))
            requests.append(comm.Isend(out, dest=neighbour, tag=7))
            inbox.append((side, into, out))
        MPI.Request.Waitall(requests)
        dim = p.dim
        for side, into, _ in inbox:
            idx = self._halo[side]
            p.pos[:, idx] = into[:dim]
            p.vel[:, idx] = into[dim:2 * dim]
            p.rho[idx] = into[2 * dim]
        self.inner.to_device(sim)
        self._stale = False
        self.stats["refresh_s"] += time.perf_counter() - t0

    def fresh_halos(self, sim) -> None:
        """:meth:`refresh` if anything changed the state since the last one (collective)."""
        if self._stale:
            self.refresh(sim)

    # --- the operations of a step -----------------------------------------------------------------
    def apply_walls(self, sim) -> None:
        self.fresh_halos(sim)
        t0 = time.perf_counter()
        self.inner.apply_walls(sim)
        self._work_s += time.perf_counter() - t0
        self._stale = True  # the walls' densities: the halo walls take their owners'

    def update_pressure(self, sim) -> None:
        self.fresh_halos(sim)
        self.inner.update_pressure(sim)

    def pair_rates(self, sim) -> None:
        self.fresh_halos(sim)
        t0 = time.perf_counter()
        self.inner.pair_rates(sim)  # the halos' rows not evaluated: sim.passive
        self._work_s += time.perf_counter() - t0

    def body_loads(self, sim) -> None:
        self.inner.body_loads(sim)  # not reached: a parallel run refuses floating bodies

    def step_maxima(self, sim) -> tuple:
        amax, vmax, cmax, mu, nonfinite = self.inner.step_maxima(sim)
        m = self.world.max([amax, vmax, cmax, mu, float(nonfinite)])
        return float(m[0]), float(m[1]), float(m[2]), float(m[3]), int(m[4])

    def apply_motions(self, sim, t: float) -> None:
        self.inner.apply_motions(sim, t)  # every rank places its own (and halo) walls alike

    def apply_damping(self, sim, dt: float) -> None:
        self.inner.apply_damping(sim, dt)
        self._stale = True

    def filter_density(self, sim, step: int) -> bool:
        scheme = sim.scheme
        if scheme.density_filter == "none" or step % scheme.filter_every:
            return False
        self.fresh_halos(sim)
        ran = self.inner.filter_density(sim, step)
        self._stale = True
        return ran

    def classify(self, sim, guards) -> tuple:
        self.inner.classify(sim, guards)
        self.inner.to_host(sim)
        flags = guards._flags
        flags[self._halo_fluid] = 0
        nf = sim.particles.n_fluid
        local = np.bincount(flags[:nf], minlength=4)[1:4].astype(np.int64)
        total = self.world.sum(local)
        n_rho, n_out, n_pen = (int(v) for v in total)
        l_rho, l_out, l_pen = (int(v) for v in local)
        where = f"at t = {sim.time:.6g} s, step {sim.step_count}"
        if n_rho:
            if not l_rho:
                raise GuardFailure("density", f"density left its band in {n_rho} fluid "
                                   f"particle(s) on other ranks {where}.", EXIT_DIVERGED)
            return l_rho, 0, 0
        if (n_out or n_pen) and guards.on_escape == "drop":
            # every rank drops its own (maybe none): the drop re-sorts, which is collective
            return 0, max(l_out, 1), l_pen
        if n_out:
            if not l_out:
                raise GuardFailure("escaped", f"{n_out} fluid particle(s) left the computational "
                                   f"domain on other ranks {where}.", EXIT_PARTICLES_LOST)
            return 0, l_out, 0
        if n_pen:
            if not l_pen:
                raise GuardFailure("penetrated", f"{n_pen} fluid particle(s) crossed a wall on "
                                   f"other ranks {where}.", EXIT_PARTICLES_LOST)
            return 0, 0, l_pen
        return 0, 0, 0


def halo_width(sim) -> tuple[float, float]:
    """``(width, skin)`` of the halo: the kernel's reach, twice with a pass before the pair
    loop that reads the neighbours (the SPS stress, the Antuono diffusion's density gradients),
    plus the skin (module docstring), in metres."""
    from ..kernels import support_radius

    scheme = sim.scheme
    support = support_radius(scheme.kernel) * scheme.h
    passes = 2 if scheme.viscosity == "laminar_sps" or scheme.diffusion == "antuono" else 1
    return support * (passes + HALO_SKIN), support * HALO_SKIN


def distribute(sim, world, lower, upper) -> DistributedBackend:
    """Keep this rank's slab of the particles of ``sim`` (every rank built or restored the whole
    set alike) and put the step loop on it: its backend wrapped in a :class:`DistributedBackend`,
    the halos exchanged, the cell list sorted, the pressure evaluated."""
    from .decomposition import cut_axis

    p = sim.particles
    axis = cut_axis(lower, upper)
    lo, hi = float(lower[axis]), float(upper[axis])
    slabs = Slabs.balanced(histogram(p.pos[axis, :p.n_fluid], lo, hi), axis, lo, hi, world.size)
    width, skin = halo_width(sim)
    _check_widths(slabs, width)
    sim.to_host()
    mine = np.flatnonzero(slabs.owner(p.pos[axis]) == world.rank)
    for name in OWN_EXTRAS:
        p.extras.pop(name[len("extra_"):], None)
    _assemble(p, [(_take(_state(p), mine), int(np.searchsorted(mine, p.n_fluid)))])
    backend = DistributedBackend(sim.backend, world, slabs, width, skin)
    backend.first_step = sim.step_count
    sim.backend = backend
    backend.sort(sim, boundary=True)
    sim.update_pressure()
    return backend
