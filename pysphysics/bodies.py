"""Floating rigid bodies (2D, and 3D in :class:`FloatingBody3D`): boundary particles moved by the
fluid's forces on them.

A body is a set of boundary particles (its surface layers, :mod:`pysphysics.cases.bodies`) that the
fluid sees as walls: their density follows the wall model (continuity for dynamic boundaries,
the ghost extrapolation for mDBC) and presses on the fluid through the pair loop. The force and
the torque of the fluid on the body are the exact reaction of the pair loop's fluid-body terms:
for a body particle k and a fluid particle i the pair loop gives i

    m_i dv_i/dt |_k = -m_i m_k [P_i/rho_i^2 + P_k/rho_k^2 + Pi_ik] grad_i W_ik  (+ laminar term),

so the body receives F_k = -m_i dv_i/dt |_k from each of its fluid neighbours (momentum is
conserved between fluid and body to round-off), and

    F = sum_k F_k + M g,   T = sum_k (r_k x F_k)_y,   r_k = x_k - x_c,

with M the body's mass (from its density and area, or given) and I its moment of inertia about
the centre of mass x_c (Monaghan et al. 2003; Crespo et al. 2015, DualSPHysics: the body's SPH
particles carry the fluid's particle mass in the interaction, the body's own mass in its motion).

Motion (2D, in the x-z plane): the centre's velocity V and position x_c, the rotation theta about
the +y axis (the top towards +x for theta > 0, as :class:`pysphysics.boundaries.motion.Flap`) and
its rate omega, with dV/dt = F / M and domega/dt = T / I on the degrees of freedom the body is
free in. The integrators place the body at each sub-step time t = t_n + tau, as they place a
paddle, from the state at the start of the step and the latest force:

    V = V_n + tau A,  x_c = x_c,n + tau (V_n + V) / 2   (and likewise omega, theta),

which with the symplectic scheme's rates (A at n for tau = dt/2, at n + 1/2 for tau = dt) is its
own position-Verlet update (the velocity from the mid-step force, the position by the trapezoid),
and with one evaluation per step a second-order Taylor step. A particle at rest offset a (at
theta = 0) from the centre is at x_c + R(theta) a, moving at V + omega (a_z', -a_x') for the
rotated offset a'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import literally, njit, prange

from .jit import INLINE, PARALLEL, Specialised
from .kernels import kernel_gradient
from .neighbours import cell_coords, row_range
from .particles import MOTION_ID
from .terms import (ARTIFICIAL_VISCOSITY, LAMINAR_VISCOSITY, artificial_viscosity,
                    laminar_viscosity, pair_reciprocals, pressure_term)

#: the degrees of freedom of a 2D body: x, z (translations) and r (rotation about y)
DEGREES = "xzr"


@njit(**INLINE)
def body_particle_force(kernel_id, viscosity_id, dim, k, pos, vel, rho, mass, p_over_rho2, sound,
                        cell, ncell, reach, fluid_start, h, kernel_alpha, eta2, half_alpha,
                        half_beta, nu0):
    """The fluid's force ``(fx, fy, fz)`` on body particle ``k`` (:func:`body_fluid_forces`), for
    every backend (the CUDA backend's kernel calls it per body particle)."""
    nrows = (2 * reach + 1) ** (dim - 1)
    inv_h = 1.0 / h
    two_h = 2.0 * h
    cc = cell_coords(cell[k], ncell, dim)
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for row in range(nrows):
        i0, i1 = row_range(cc, row, ncell, dim, fluid_start, reach)
        for i in range(i0, i1):
            # r_ik = x_i - x_k, v_ik = v_i - v_k: the pair as fluid particle i sees it
            rx = pos[0, i] - pos[0, k]
            rz = pos[dim - 1, i] - pos[dim - 1, k]
            dvx = vel[0, i] - vel[0, k]
            dvz = vel[dim - 1, i] - vel[dim - 1, k]
            r2 = rx * rx + rz * rz
            vdotr = dvx * rx + dvz * rz
            ry = 0.0
            dvy = 0.0
            if dim == 3:
                ry = pos[1, i] - pos[1, k]
                dvy = vel[1, i] - vel[1, k]
                r2 += ry * ry
                vdotr += dvy * ry
            f = kernel_gradient(kernel_id, math.sqrt(r2) * inv_h, kernel_alpha, h)
            inv_r2e, inv_rho_sum, inv_both = pair_reciprocals(r2 + eta2, rho[i] + rho[k])
            coef = pressure_term(p_over_rho2[i], p_over_rho2[k])
            if viscosity_id == ARTIFICIAL_VISCOSITY:
                coef += artificial_viscosity(vdotr * inv_r2e, inv_rho_sum, two_h, sound[i],
                                             sound[k], half_alpha, half_beta)
            # m_i dv_i/dt = -m_i m_k f coef r_ik; the body gets its opposite
            s = mass[i] * mass[k] * f * coef
            fx += s * rx
            fz += s * rz
            if dim == 3:
                fy += s * ry
            if viscosity_id == LAMINAR_VISCOSITY:
                lam = mass[k] * laminar_viscosity(mass[i] * f, r2, inv_both, nu0)
                fx -= lam * dvx
                fz -= lam * dvz
                if dim == 3:
                    fy -= lam * dvy
    return fx, fy, fz


@njit(**PARALLEL)
def body_fluid_forces(kernel_id, viscosity_id, dim, body, pos, vel, rho, mass, p_over_rho2, sound,
                      cell, ncell, reach, fluid_start, h, kernel_alpha, eta2, half_alpha,
                      half_beta, nu0, force):
    """``force[:, k]`` = the fluid's force on body particle ``body[k]``: minus the pair loop's
    fluid-wall momentum terms of each fluid neighbour i times m_i (the module docstring).
    ``half_alpha``, ``half_beta``: the artificial viscosity's alpha/2, beta/2 as the pair loop
    uses them for fluid-wall pairs (times ``physics.artificial.wall_factor``)."""
    kernel_id = literally(kernel_id)
    viscosity_id = literally(viscosity_id)
    dim = literally(dim)
    for b in prange(body.size):
        fx, fy, fz = body_particle_force(kernel_id, viscosity_id, dim, body[b], pos, vel, rho,
                                         mass, p_over_rho2, sound, cell, ncell, reach,
                                         fluid_start, h, kernel_alpha, eta2, half_alpha,
                                         half_beta, nu0)
        force[0, b] = fx
        force[dim - 1, b] = fz
        if dim == 3:
            force[1, b] = fy


@dataclass
class FloatingBody:
    """One rigid body: its geometry and mass, its state and the latest force on it.

    ``motion_id``: the motion index its particles carry (``particles.extras[MOTION_ID]``);
    ``free``: the degrees of freedom it moves in (letters of ``DEGREES``); ``centre``: the centre
    of mass at rest (m); ``mass`` (kg, per m of width in 2D) and ``inertia`` (kg m^2, per m) about
    the centre.

    Constraints: a ``spring`` (stiffness k in N/m per m of width, anchor point a, rest length
    L0, slack) pulls the centre of mass with F = -k (L - L0) (x_c - a) / L, L = |x_c - a| (a
    mooring line as a linear spring; a slack one only pulls, F = 0 while L <= L0); a ``hinge`` point p makes the body turn about p only, a pendulum:
    (I + M |x_c - p|^2) d omega/dt = T_p, the torque of the fluid, gravity and the spring about p,
    and x_c = p + R(theta) (x_c,0 - p)."""

    name: str
    motion_id: int
    centre: np.ndarray
    mass: float
    inertia: float
    free: str = DEGREES
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, -9.81]))
    # state at the last placement, and at the start of the step in progress
    position: np.ndarray = None  # x_c (m)
    velocity: np.ndarray = None  # V (m/s)
    angle: float = 0.0  # theta (rad)
    omega: float = 0.0  # d theta/dt (rad/s)
    # the latest evaluation: fluid force (N/m), torque (N m/m), accelerations
    fluid_force: np.ndarray = None
    torque: float = 0.0
    acceleration: np.ndarray = None
    angular_acceleration: float = 0.0
    loads_known: bool = False  # False until the first evaluation (the force is then unknown)
    spring: tuple | None = None  # (k N/m, anchor (2,) m, rest length m, slack), or None
    hinge: np.ndarray | None = None  # (2,) m, or None

    def __post_init__(self):
        self.centre = np.asarray(self.centre, dtype=float)
        dim = self.centre.size
        self.gravity = np.asarray(self.gravity, dtype=float)
        if self.gravity.size != dim:  # the x-z default in 3D
            self.gravity = np.array([self.gravity[0], 0.0, self.gravity[-1]])
        if self.position is None:
            self.position = self.centre.copy()
        if self.velocity is None:
            self.velocity = np.zeros_like(self.centre)
        if self.fluid_force is None:
            self.fluid_force = np.zeros_like(self.centre)
        if self.acceleration is None:
            self.acceleration = np.zeros_like(self.centre)
        self._mask = np.array([c in self.free for c in ("xz" if dim == 2 else "xyz")], dtype=float)
        self._turns = "r" in self.free
        if self.hinge is not None:  # a hinge leaves the rotation about it, nothing else
            self.hinge = np.asarray(self.hinge, dtype=float)
            self._mask[:] = 0.0
            self._turns = True
        self._start = None

    def spring_force(self) -> np.ndarray:
        """The spring's force on the centre of mass at the present position (N, per m in 2D):
        -k (L - L0) along the line from the anchor, or none while a slack line is shorter than
        its length."""
        if self.spring is None:
            return np.zeros_like(self.position)
        k, anchor, rest, slack = self.spring
        d = self.position - np.asarray(anchor, dtype=float)
        length = float(np.sqrt(d @ d))
        if length == 0.0 or (slack and length <= rest):
            return np.zeros_like(d)
        return -k * (length - rest) * d / length

    # --- the integrators' protocol: place(ref, t) of a motion --------------------------------
    def begin_step(self, t: float) -> None:
        """Keep the state at the start of a step, from which the sub-steps are placed (the state
        is replaced, never changed in place, by :meth:`advance`: no copies needed)."""
        self._start = (t, self.position, self.velocity, self.orientation_state(), self.omega)

    def orientation_state(self):
        """The body's orientation as its state holds it: theta (rad) in 2D."""
        return self.angle

    def orientation(self):
        """The orientation written to the record: theta (rad) in 2D."""
        return self.angle

    def set_loads(self, force: np.ndarray, torque: float) -> None:
        """The fluid's force and torque of the latest evaluation: the accelerations from them."""
        self.fluid_force = np.asarray(force, dtype=float)
        self.torque = torque if np.ndim(torque) else float(torque)
        self.loads_known = True
        total = self.fluid_force + (self.spring_force() + self.mass * self.gravity)
        self.acceleration = (total / self.mass) * self._mask
        self.angular_acceleration = self._angular_acceleration(total)

    def _angular_acceleration(self, total):
        """d omega/dt from the torque about the centre, or, hinged, about the hinge (the
        torque of the ``total`` force at the centre added, the inertia moved)."""
        if self.hinge is None:
            return self.torque / self.inertia if self._turns else 0.0
        arm = self.position - self.hinge
        torque = self.torque + arm[-1] * total[0] - arm[0] * total[-1]
        return torque / (self.inertia + self.mass * float(arm @ arm))

    def advance(self, t: float) -> None:
        """The state at time t within the step in progress (module docstring)."""
        if self._start is None:
            self.begin_step(t)
        t0, x0, v0, turned0, om0 = self._start
        tau = t - t0
        self.velocity = v0 + tau * self.acceleration
        self.position = x0 + 0.5 * tau * (v0 + self.velocity)
        self.omega = om0 + tau * self.angular_acceleration
        self._turn(turned0, 0.5 * tau * (om0 + self.omega))

    def _turn(self, theta0, turn) -> None:
        """The orientation ``turn`` (rad) on from ``theta0``; a hinged body's centre with it."""
        self.angle = theta0 + turn
        if self.hinge is not None:  # the centre on its circle about the hinge
            c, s = math.cos(self.angle), math.sin(self.angle)
            ax, az = self.centre - self.hinge
            arm = np.array([ax * c + az * s, -ax * s + az * c])
            self.position = self.hinge + arm
            self.velocity = self.omega * np.array([arm[1], -arm[0]])

    def place(self, ref, t):
        """Positions and velocities of the particles with rest positions ``ref`` (dim, m) at t."""
        self.advance(t)
        c, s = math.cos(self.angle), math.sin(self.angle)
        ax = ref[0] - self.centre[0]
        az = ref[-1] - self.centre[-1]
        rx = ax * c + az * s
        rz = -ax * s + az * c
        pos = np.empty_like(ref)
        pos[0] = self.position[0] + rx
        pos[-1] = self.position[-1] + rz
        vel = np.empty_like(ref)
        vel[0] = self.velocity[0] + self.omega * rz
        vel[-1] = self.velocity[-1] - self.omega * rx
        return pos, vel

    # --- checkpoints ---------------------------------------------------------------------------
    def state(self) -> dict:
        return {"position": self.position.tolist(), "velocity": self.velocity.tolist(),
                "orientation": np.asarray(self.orientation_state()).tolist(),
                "omega": np.asarray(self.omega).tolist()}

    def restore(self, state: dict) -> None:
        self.position = np.asarray(state["position"], dtype=float)
        self.velocity = np.asarray(state["velocity"], dtype=float)
        self._set_orientation(state["orientation"], state["omega"])
        self._start = None

    def _set_orientation(self, orientation, omega) -> None:
        self.angle = float(orientation)
        self.omega = float(omega)


def rotation_matrix(vector) -> np.ndarray:
    """The rotation by the angle |w| about the axis w / |w| (Rodrigues' formula), (3, 3)."""
    w = np.asarray(vector, dtype=float)
    angle = float(np.sqrt(w @ w))
    if angle == 0.0:
        return np.eye(3)
    k = w / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * cross @ cross


def rotation_vector(rot) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of a rotation matrix: the inverse of
    :func:`rotation_matrix` for angles below pi."""
    angle = math.acos(min(1.0, max(-1.0, 0.5 * (np.trace(rot) - 1.0))))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    return angle * axis / (2.0 * math.sin(angle))


@dataclass
class FloatingBody3D(FloatingBody):
    """A rigid body in 3D: ``inertia`` its principal moments (3,) about the body's x, y, z axes
    at rest, or its inertia tensor (3, 3) in those axes (kg m^2); ``rotation`` R (3, 3) the
    body's orientation (the 2D ``angle`` is unused), ``omega`` (3,) its angular velocity in the
    inertial frame (rad/s); ``torque`` (3,) about the centre. Euler's equations
    in the inertial frame,

        d omega/dt = I_w^-1 (T - omega x I_w omega),  I_w = R diag(I) R^T,

    and the same placement from the start of the step as in 2D, the rotation by
    R = exp(tau (omega_n + omega) / 2) R_n (Rodrigues). ``free``: letters x, y, z (translations)
    and r (all rotations). No hinge in 3D."""

    rotation: np.ndarray = None

    def __post_init__(self):
        if self.hinge is not None:
            raise ValueError("hinges are 2D only")
        super().__post_init__()
        inertia = np.asarray(self.inertia, dtype=float)
        # principal moments about the axes at rest, or a full tensor (a mesh body)
        self.inertia = np.diag(inertia.reshape(3)) if inertia.size == 3 else inertia.reshape(3, 3)
        if self.rotation is None:
            self.rotation = np.eye(3)
        self.omega = np.zeros(3) if np.ndim(self.omega) == 0 else np.asarray(self.omega, float)
        self.torque = np.zeros(3)
        self.angular_acceleration = np.zeros(3)

    def orientation_state(self):
        """The orientation as the state holds it: the rotation matrix R."""
        return self.rotation

    def orientation(self):
        """The orientation written to the record: the rotation vector (rad), axis times angle."""
        return rotation_vector(self.rotation)

    def _turn(self, rotation0, turn) -> None:
        self.rotation = rotation_matrix(turn) @ rotation0

    def _set_orientation(self, orientation, omega) -> None:
        self.rotation = np.asarray(orientation, dtype=float)
        self.omega = np.asarray(omega, dtype=float)

    def _angular_acceleration(self, total):
        if not self._turns:
            return np.zeros(3)
        inertia_world = self.rotation @ self.inertia @ self.rotation.T
        gyro = np.cross(self.omega, inertia_world @ self.omega)
        return np.linalg.solve(inertia_world, np.asarray(self.torque, dtype=float) - gyro)

    def place(self, ref, t):
        self.advance(t)
        arm = self.rotation @ (ref - self.centre[:, None])
        return self.position[:, None] + arm, self.velocity[:, None] + np.cross(
            self.omega, arm.T).T


class FloatingBodies:
    """The floating bodies of a run: the force pass after each rate evaluation, the step hooks,
    the checkpoint state and the guard that a body stays in its tank."""

    def __init__(self, bodies, scheme, tank_lower, tank_upper, tolerance: float):
        self.bodies = list(bodies)
        self.scheme = scheme
        self.tank_lower = np.asarray(tank_lower, dtype=float)
        self.tank_upper = np.asarray(tank_upper, dtype=float)
        self.tolerance = float(tolerance)
        v = scheme.viscosity
        if v == "laminar_sps":
            raise ValueError("floating bodies take viscosity \"artificial\", \"laminar\" or "
                             "\"none\" (the SPS stress on a body is not summed)")
        factor = scheme.wall_viscosity_factor
        self._half_alpha = 0.5 * scheme.alpha * factor
        self._half_beta = 0.5 * scheme.beta * factor
        # compiled for the case's kernel, viscosity and dimension at the first call
        self._pass = Specialised(body_fluid_forces, scheme.kernel_id, scheme.viscosity_id,
                                 scheme.dim)

    def begin_step(self, t: float) -> None:
        for b in self.bodies:
            b.begin_step(t)

    @property
    def force_constants(self) -> tuple:
        """``(h, kernel_alpha, eta^2, alpha/2, beta/2, nu0)`` of :func:`body_particle_force`
        (the artificial viscosity's as the pair loop has it for fluid-wall pairs)."""
        sc = self.scheme
        return (float(sc.h), float(sc.kernel_alpha), 0.01 * sc.h * sc.h, self._half_alpha,
                self._half_beta, float(sc.nu))

    def update_loads(self, sim) -> None:
        """Sum the fluid's force and torque on each body from the present state (on the host:
        the CPU backend's ``body_loads``)."""
        p, cells = sim.particles, sim.cells
        ids = p.extras[MOTION_ID]
        grid = cells.grid()
        for b in self.bodies:
            idx = np.flatnonzero(ids == b.motion_id)
            force = np.zeros((p.dim, idx.size))
            self._pass(idx, p.pos, p.vel, p.rho, p.mass, sim.p_over_rho2, sim.sound, grid.cell,
                       grid.ncell, grid.reach, grid.fluid_start, *self.force_constants, force)
            arm = p.pos[:, idx] - b.position[:, None]
            if p.dim == 2:  # about y: r_z F_x - r_x F_z
                torque = float(np.sum(arm[-1] * force[0] - arm[0] * force[-1]))
            else:
                torque = np.cross(arm.T, force.T).sum(axis=0)
            b.set_loads(force.sum(axis=1), torque)

    def check(self, sim):
        """The body particles inside the tank (``tolerance`` beyond its faces, below the top of
        its walls): else a :class:`~pysphysics.guards.GuardFailure` naming the body."""
        from .guards import EXIT_PARTICLES_LOST, GuardFailure

        sim.to_host(("pos", f"extra_{MOTION_ID}"))  # a device backend's (CPU: nothing to do)
        p = sim.particles
        ids = p.extras[MOTION_ID]
        lo, hi, tol = self.tank_lower, self.tank_upper, self.tolerance
        for b in self.bodies:
            idx = np.flatnonzero(ids == b.motion_id)
            x = p.pos[:, idx]
            below_top = x[-1] < hi[-1]
            sides = np.any((x[:-1] < lo[:-1, None] - tol) | (x[:-1] > hi[:-1, None] + tol), axis=0)
            out = sides & below_top | (x[-1] < lo[-1] - tol)
            if out.any() or not np.all(np.isfinite(x)):
                where = f"at t = {sim.time:.6g} s, step {sim.step_count}"
                raise GuardFailure(
                    "body", f"floating body {b.name!r} reached the tank's walls {where}: "
                    f"{int(out.sum())} of its particles are behind a wall (its centre at "
                    f"x = {b.position[0]:.4g}, z = {b.position[-1]:.4g} m, turned "
                    f"{math.degrees(float(np.linalg.norm(b.orientation()))):.3g} deg)",
                    EXIT_PARTICLES_LOST, idx[out],
                    ["a body meeting a wall is not modelled (boundary particles do not "
                     "interact): a body placed too near a wall, or one the flow drives onto it, "
                     "stops the run"])

    def state(self) -> list:
        return [b.state() for b in self.bodies]

    def restore(self, state: list) -> None:
        for b, s in zip(self.bodies, state):
            b.restore(s)
