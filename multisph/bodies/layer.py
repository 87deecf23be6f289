"""The bodies of a scene: boundary entries that move, kinematic or dynamic, two-way coupled.

Every ``[[boundaries]]`` entry with ``motion = "kinematic"`` or ``"dynamic"`` is a body: its
boundary samples x_b0, with their normals n_b0, are kept in the body frame (about the centre
of mass c, orientation q), and after every step they are placed at x_b = R(q) x_b0 + c,
n_b = R n_b0, with the velocity v_b = v + omega x (x_b - c) and the acceleration
a_b = a + alpha x r + omega x (omega x r) (r = x_b - c) that the fluid's passes read from
:class:`multisph.boundary.WallParticles` (the density change uses v_i - v_b, no-slip
viscosity v_i - v_b, Adami's wall pressure g - a_b). The static walls' samples never move.

Two-way coupling (Akinci et al. 2012, ACM TOG 31(4), sec. 4.2): a dynamic body receives the
exact opposite of every force its samples exert on the fluid in the step
(:mod:`multisph.bodies.forces`), summed per sample in a fixed order, plus its weight and its
contacts (:mod:`multisph.bodies.contacts`); then it moves by the Newton-Euler step of
:class:`multisph.bodies.rigid.RigidBody` with the fluid's dt, before the fluid's positions
(weak coupling: the fluid of the step saw the body's pose and velocity at its start). Without
gravity and walls, fluid plus bodies keep their total linear momentum to round-off.

After the samples moved the boundary cells are rebuilt, and the Akinci volumes
(V_b = 1 / sum W, eq. 4) of every sample that has them are recomputed, so a body's samples
next to a wall or another body share their neighbourhood.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from multisph.bodies.contacts import coulomb_friction, penalty_forces, signed_distance
from multisph.bodies.forces import body_gradients, boundary_pair_forces, pair_slots
from multisph.bodies.motion import PrescribedMotion
from multisph.bodies.rigid import (
    RigidBody,
    box_inertia,
    mesh_mass_properties,
    quaternion_matrix,
    sphere_inertia,
)
from multisph.pressure.passes import BOUNDARY_PRESSURE_FACTOR
from multisph.scene.keys import BODY_DOFS


@nb.njit(cache=True)
def point_velocities(velocity, omega, arm, out):
    """out[k] = v + omega x arm[k] (the first out.shape[1] components)."""
    dim = out.shape[1]
    for k in range(arm.shape[0]):
        c0 = omega[1] * arm[k, 2] - omega[2] * arm[k, 1]
        c1 = omega[2] * arm[k, 0] - omega[0] * arm[k, 2]
        c2 = omega[0] * arm[k, 1] - omega[1] * arm[k, 0]
        out[k, 0] = velocity[0] + c0
        out[k, 1] = velocity[1] + c1
        if dim > 2:
            out[k, 2] = velocity[2] + c2


@nb.njit(cache=True)
def moment_sum(arm, force):
    """sum_k arm[k] x force[k] (3 components), serial in row order."""
    total = np.zeros(3)
    for k in range(arm.shape[0]):
        total[0] += arm[k, 1] * force[k, 2] - arm[k, 2] * force[k, 1]
        total[1] += arm[k, 2] * force[k, 0] - arm[k, 0] * force[k, 2]
        total[2] += arm[k, 0] * force[k, 1] - arm[k, 1] * force[k, 0]
    return total


def coupling_of(settings: dict) -> str:
    """``[boundary_handling] body_coupling`` resolved: auto is strong where the solver
    iterates by Jacobi (dfsph, iisph), weak otherwise (wcsph, conjugate gradients)."""
    from multisph.pressure.dfsph import linear_solver

    chosen = settings["boundary_handling"].get("body_coupling", "auto")
    p = settings["pressure"]
    jacobi = p["solver"] == "iisph" or (p["solver"] == "dfsph" and linear_solver(p) == "jacobi")
    if chosen == "auto":
        return "strong" if jacobi else "weak"
    return chosen


def _pad3(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        out = np.zeros(3)
        out[:a.size] = a
        return out
    out = np.zeros((a.shape[0], 3))
    out[:, :a.shape[1]] = a
    return out


def body_geometry(spec: dict, dim: int) -> tuple[str, np.ndarray, np.ndarray, float, object]:
    """(solid kind, centre, size, volume, mesh) of an entry: half extents for boxes, [radius]
    for spheres; the volume is an area in 2D (per metre of depth)."""
    kind = spec["type"]
    if kind in ("box", "box_obstacle"):
        lo, hi = np.asarray(spec["min"], float), np.asarray(spec["max"], float)
        return kind, _pad3(0.5 * (lo + hi)), _pad3(0.5 * (hi - lo)), float(np.prod(hi - lo)), None
    if kind == "sphere":
        r = float(spec["radius"])
        volume = np.pi * r * r if dim == 2 else 4.0 / 3.0 * np.pi * r**3
        return kind, _pad3(spec["center"]), np.array([r, 0.0, 0.0]), volume, None
    from multisph.boundary.shapes import load_mesh

    mesh = load_mesh(spec["file"], spec.get("scale") or (1.0, 1.0, 1.0),
                     spec.get("translation") or (0.0, 0.0, 0.0))
    volume = float(mesh.volume) if mesh.is_watertight else 0.0
    centre = np.asarray(mesh.center_mass if mesh.is_watertight else mesh.centroid, float)
    return kind, centre, np.zeros(3), volume, mesh


def mass_properties(spec: dict, dim: int,
                    geometry=None) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(mass, centre of mass, I_b, volume) of a dynamic body's entry (``geometry``: its
    :func:`body_geometry`, computed when not given)."""
    kind, centre, size, volume, mesh = geometry or body_geometry(spec, dim)
    if kind == "mesh":
        density = spec["density"] if spec["density"] is not None else spec["mass"] / volume
        mass, centre, inertia = mesh_mass_properties(mesh, density)
        return mass, centre, inertia, volume
    mass = spec["mass"] if spec["mass"] is not None else spec["density"] * volume
    if kind == "sphere":
        return mass, centre, sphere_inertia(mass, size[0], dim), volume
    return mass, centre, box_inertia(mass, 2.0 * size[:dim]), volume


@dataclass
class Body:
    """One moving entry (module docstring)."""

    entry: int
    motion: str  # kinematic | dynamic
    index: np.ndarray  # its boundary samples
    local: np.ndarray  # x_b0 (n, 3), body frame
    local_normal: np.ndarray
    rigid: RigidBody
    kind: str  # the solid, for contacts (multisph.bodies.contacts)
    size: np.ndarray
    volume: float
    free: np.ndarray  # (6,) bool: x y z rx ry rz not locked
    restitution: float
    friction: float
    prescribed: PrescribedMotion | None = None
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the fluid's, last step
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contact_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    reach: float | None = None  # the largest |x_b0|, once computed
    # the step's state (prepare): non-pressure and fluid impulses so far, the velocities and
    # world inverse inertia of the step's start, the samples' arms from the origin, and under
    # strong coupling the nearby fluid particles with their coefficients
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    fluid_impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    fluid_angular_impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    world_inverse_inertia: np.ndarray = field(default_factory=lambda: np.eye(3))
    arm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    near: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    coefficient_gradient: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    coefficient_moment: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # body frame: the centre of mass and the solid's centre from the body's origin (the centre
    # of mass, or the pivot of a hinge)
    mass_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    shape_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # the body frame's origin in the scene's coordinates (a volume map's frame is the scene's)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # given by a volume map (multisph.boundary.maps): no boundary samples; ``local`` holds
    # surface points for the contacts only
    mapped: bool = False
    # the boundary particles the fluid sees of this body in the step: its samples, then its
    # virtual particles of the volume map
    fluid: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def local_points(self, points: np.ndarray) -> np.ndarray:
        """World points (n, 3) in the frame of this body's solid (about its centre)."""
        return (points - self.rigid.position) @ self.rigid.rotation - self.shape_offset


class Bodies:
    """The moving entries of a simulation (module docstring); empty for static scenes."""

    def __init__(self, sim) -> None:
        self.bodies: list[Body] = []
        self.dim = sim.dim
        self.coupling = coupling_of(sim.scene.settings)
        self._factor_done = True
        self._extra_diagonal = np.zeros(0)
        b = sim.boundary_samples
        specs = sim.scene.settings["boundaries"]
        for number, spec in enumerate(specs):
            motion = spec.get("motion", "static")
            if motion == "static":
                continue
            index = np.flatnonzero(b.entry == number)
            geometry = body_geometry(spec, sim.dim)
            kind, centre, size, volume, mesh = geometry
            shape_centre = centre
            if motion == "dynamic":
                mass, centre, inertia, volume = mass_properties(spec, sim.dim, geometry)
                centre = _pad3(centre)
            else:
                mass, inertia = 1.0, np.eye(3)
            offset = np.zeros(3)  # the centre of mass from the body's origin (body frame)
            if spec.get("pivot") is not None:  # a hinge: the body turns about the pivot
                pivot = _pad3(spec["pivot"])
                offset = centre - pivot
                inertia = inertia + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
                centre = pivot
            rigid = RigidBody(mass, inertia, centre, velocity=spec.get("velocity") or np.zeros(3),
                              angular_velocity=spec.get("angular_velocity") or np.zeros(3))
            free = np.ones(6, dtype=bool)
            if spec.get("pivot") is not None:
                free[:3] = False
            for name in spec.get("locked") or ():
                free[BODY_DOFS.index(name)] = False
            if sim.dim == 2:
                free[[2, 3, 4]] = False
            mapped = spec.get("representation") == "volume_map"
            if mapped:  # surface points for the contacts (the fluid sees the map)
                from multisph.boundary.shapes import sample_boundary

                points, normals, _ = sample_boundary(spec, sim.particle_diameter,
                                                     sim.periodic)
            else:
                points, normals = b.position[index], b.normal[index]
            local = _pad3(points) - centre
            if kind == "mesh":  # its surface in the body frame, for contacts
                size = (np.ascontiguousarray(mesh.vertices, dtype=np.float64) - centre,
                        np.ascontiguousarray(mesh.faces, dtype=np.int64))
            body = Body(number, motion, index, local, _pad3(normals), rigid, kind,
                        size, volume, free, float(spec.get("restitution", 0.2)),
                        float(spec.get("friction", 0.4)))
            body.origin, body.mapped, body.fluid = centre.copy(), mapped, index
            body.mass_offset = offset
            body.shape_offset = shape_centre - centre if kind != "mesh" else np.zeros(3)
            if motion == "kinematic":
                body.prescribed = PrescribedMotion.from_spec(spec, centre)
                self._follow(body, 0.0)
            self._hold_locked(body)
            self.bodies.append(body)
        # the static solids that dynamic bodies touch (contacts)
        self.walls = [(number, body_geometry(spec, sim.dim))
                      for number, spec in enumerate(specs)
                      if spec.get("motion", "static") == "static"
                      and spec["type"] in ("box", "box_obstacle", "sphere")]
        # the dynamic body (its index in ``dynamic``) of every boundary sample, -1 for others
        # (and of every virtual particle of the volume maps, from :meth:`prepare` on)
        self._sample_body = np.full(b.count, -1, dtype=np.int32)
        for e, body in enumerate(self.dynamic):
            self._sample_body[body.index] = e
        self._body_of = self._sample_body
        self.samples = (np.concatenate([body.index for body in self.bodies]) if self.bodies
                        else np.zeros(0, dtype=np.int64))  # every moving boundary sample
        if self.bodies:
            self.place(sim)

    @property
    def moving(self) -> bool:
        return bool(self.bodies)

    def body_of_entry(self, entry: int) -> Body | None:
        """The body of a ``[[boundaries]]`` entry (None: a static wall)."""
        for body in self.bodies:
            if body.entry == entry:
                return body
        return None

    @property
    def dynamic(self) -> list[Body]:
        return [body for body in self.bodies if body.motion == "dynamic"]

    # ------------------------------------------------------------------ motion
    @staticmethod
    def _follow(body: Body, t: float) -> None:
        c, q, v, omega, a = body.prescribed.state(t)
        r = body.rigid
        r.position, r.orientation, r.velocity, r.angular_velocity = c, q, v, omega
        body.acceleration = a

    @staticmethod
    def _hold_locked(body: Body) -> None:
        r = body.rigid
        r.velocity = np.where(body.free[:3], r.velocity, 0.0)
        r.angular_velocity = np.where(body.free[3:], r.angular_velocity, 0.0)

    def place(self, sim) -> None:
        """The samples of every body at its pose, with their velocities and accelerations;
        then the boundary cells and the Akinci volumes of the new positions."""
        b, dim = sim.boundary_samples, sim.dim
        for body in self.bodies:
            if body.mapped:  # its map moves with its pose (multisph.boundary.maps)
                continue
            r = body.rigid
            rotation = r.rotation
            arm = body.local @ rotation.T
            b.position[body.index] = (arm + r.position)[:, :dim]
            b.normal[body.index] = (body.local_normal @ rotation.T)[:, :dim]
            omega = r.angular_velocity
            b.velocity[body.index] = (r.velocity + np.cross(omega, arm))[:, :dim]
            b.acceleration[body.index] = (body.acceleration
                                          + np.cross(body.angular_acceleration, arm)
                                          + np.cross(omega, np.cross(omega, arm)))[:, :dim]
        sim.boundary_moved(self.samples)

    # ------------------------------------------------------------ the step
    def prepare(self, sim) -> None:
        """After the neighbour search and densities: the step's impulses start at zero, and
        under strong coupling the sums of :func:`multisph.bodies.forces.body_gradients` and
        the bodies' response coefficients for the iterations."""
        self._factor_done = False
        self._attach_virtual(sim)
        for body in self.dynamic:
            body.impulse = np.zeros(3)
            body.angular_impulse = np.zeros(3)
            body.fluid_impulse = np.zeros(3)
            body.fluid_angular_impulse = np.zeros(3)
            body.start_velocity = body.rigid.velocity.copy()
            body.start_angular_velocity = body.rigid.angular_velocity.copy()
            rotation = body.rigid.rotation
            body.world_inverse_inertia = rotation @ body.rigid.inverse_inertia @ rotation.T
            body.arm = _pad3(sim.boundary.position[body.fluid]) - body.rigid.position
        if not self.strong or not self.dynamic:
            return
        s, f, b, bl = sim.state, sim.fields, sim.boundary, sim.boundary_neighbors
        dynamic = self.dynamic
        gradient = sim.work_array("body_gradient", (s.count, len(dynamic), 3), np.float64)
        moment = sim.work_array("body_moment", (s.count, len(dynamic), 3), np.float64)
        near = sim.work_array("body_near", (s.count, len(dynamic)), np.bool_)
        centre = np.array([body.rigid.position for body in dynamic])
        body_gradients(s.position.astype(np.float64), b.position.astype(np.float64),
                       b.volume.astype(np.float64), bl.start, bl.end, bl.index,
                       bl.gradient.astype(np.float64), self._body_of, centre,
                       sim.period.astype(np.float64), gradient, moment, near)
        coefficient = (BOUNDARY_PRESSURE_FACTOR * s.mass.astype(np.float64)
                       * f.scale.astype(np.float64) * f.rest.astype(np.float64))
        rest = f.rest.astype(np.float64)
        extra = np.zeros(s.count)
        for e, body in enumerate(dynamic):
            body.near = np.flatnonzero(near[:, e])
            g, m = gradient[body.near, e], moment[body.near, e]
            body.coefficient_gradient = coefficient[body.near, None] * g
            body.coefficient_moment = coefficient[body.near, None] * m
            # the body's response to k_i in i's own density change (module docstring), along
            # its free degrees of freedom only
            moves, turns = body.free[:3], body.free[3:]
            extra[body.near] += rest[body.near] * (
                np.sum((body.coefficient_gradient * moves) * g, axis=1) / body.rigid.mass
                + np.sum(((body.coefficient_moment * turns) @ body.world_inverse_inertia.T)
                         * (m * turns), axis=1))
        self._extra_diagonal = extra

    @property
    def strong(self) -> bool:
        return self.coupling == "strong"

    def extend_factor(self, sim) -> None:
        """Strong coupling: the bodies' response in DFSPH's factor (IISPH's diagonal), once
        per step, after the solver computed it: alpha_i = 1 / (1 / alpha_i + D_i), D_i =
        rest_i sum_e (c_i |G_ie|^2 / M_e + c_i tau_ie . I_e^-1 tau_ie)."""
        if not self.strong or self._factor_done or not self.dynamic:
            return
        from multisph.boundary.adami2012 import add_to_diagonal

        add_to_diagonal(self._extra_diagonal.astype(sim.state.dfsph_factor.dtype),
                        sim.state.dfsph_factor)
        self._factor_done = True

    def react(self, sim, stiffness: np.ndarray, dt: float) -> None:
        """Strong coupling: the bodies take the boundary pressure impulse of a stiffness the
        solver just applied to the fluid (an iteration's increment, a warm start), and their
        samples the new velocities, before the next iteration reads them."""
        if not self.strong or not self.dynamic:
            return
        k = np.asarray(stiffness, dtype=np.float64)
        # dt k_i c_i G_i and dt k_i c_i tau_i of every particle near each body, summed exactly
        # (the same bits in any order, on any number of MPI processes)
        rows = sum(body.near.size for body in self.dynamic)
        columns = np.zeros((rows, 6 * len(self.dynamic)))
        first = 0
        for e, body in enumerate(self.dynamic):
            scaled = (dt * k[body.near])[:, None]
            last = first + body.near.size
            columns[first:last, 6 * e:6 * e + 3] = scaled * body.coefficient_gradient
            columns[first:last, 6 * e + 3:6 * e + 6] = scaled * body.coefficient_moment
            first = last
        totals = sim.exact_sums(columns)
        for e, body in enumerate(self.dynamic):
            body.fluid_impulse += totals[6 * e:6 * e + 3]
            body.fluid_angular_impulse += totals[6 * e + 3:6 * e + 6]
            self._update_velocity(sim, body)

    def predict(self, sim, dt: float) -> None:
        """The non-pressure impulses of the step dt (gravity, contacts, the fluid's viscosity
        at no-slip samples), before the pressure solve, as the fluid's v* = v + dt a."""
        dynamic = self.dynamic
        if not dynamic:
            return
        contacts = self.contact_forces(sim, dt)
        gravity = _pad3(sim.gravity)
        viscous = None
        if sim.body_viscous_pairs is not None and sim.body_viscous_forces is not None:
            viscous = self.pair_totals(sim, sim.body_viscous_pairs)
        for body in dynamic:
            force = body.rigid.mass * gravity + contacts[body.entry][0]
            # gravity acts at the centre of mass: a torque about a hinge's pivot
            torque = contacts[body.entry][1] + np.cross(body.rigid.rotation @ body.mass_offset,
                                                        body.rigid.mass * gravity)
            if viscous is not None:
                force = force + viscous[0][body.entry]
                torque = torque + viscous[1][body.entry]
            body.contact_force = contacts[body.entry][0]
            body.impulse = dt * force
            body.angular_impulse = dt * torque
            self._update_velocity(sim, body)

    def _update_velocity(self, sim, body: Body) -> None:
        """The body's velocity within the step, from its start velocity and the impulses so
        far (the world inertia of the step's start pose), onto its samples."""
        r = body.rigid
        free_v, free_w = body.free[:3], body.free[3:]
        r.velocity = np.where(free_v, body.start_velocity
                              + (body.impulse + body.fluid_impulse) / r.mass, 0.0)
        r.angular_velocity = np.where(free_w, body.start_angular_velocity
                                      + body.world_inverse_inertia
                                      @ (body.angular_impulse + body.fluid_angular_impulse), 0.0)
        out = np.empty((body.fluid.size, sim.dim))
        point_velocities(r.velocity, r.angular_velocity, body.arm, out)
        sim.boundary.velocity[body.fluid] = out

    def advance(self, sim, dt: float) -> None:
        """Move every body over the step dt: kinematic ones to their pose at t + dt, dynamic
        ones by the Newton-Euler step under the step's impulses (weak coupling: the fluid's
        pressure impulse of the whole step is taken here); then :meth:`place` their samples."""
        if not self.bodies:
            return
        dynamic = self.dynamic
        if dynamic:
            forces, torques = self.fluid_forces(sim, pressure=not self.strong)
        for body in self.bodies:
            r = body.rigid
            if body.motion == "kinematic":
                self._follow(body, sim.time + dt)
                continue
            body.fluid_impulse = body.fluid_impulse + dt * forces[body.entry]
            body.fluid_angular_impulse = body.fluid_angular_impulse + dt * torques[body.entry]
            body.force = body.fluid_impulse / dt
            body.torque = body.fluid_angular_impulse / dt
            force = (body.impulse + body.fluid_impulse) / dt
            torque = (body.angular_impulse + body.fluid_angular_impulse) / dt
            r.velocity, r.angular_velocity = body.start_velocity, body.start_angular_velocity
            force = np.where(body.free[:3], force, 0.0)
            torque = np.where(body.free[3:], torque, 0.0)
            r.step(dt, force, torque)
            self._hold_locked(body)
            body.acceleration = (r.velocity - body.start_velocity) / dt
            body.angular_acceleration = (r.angular_velocity - body.start_angular_velocity) / dt
        self.place(sim)

    def fluid_forces(self, sim, pressure: bool = True) -> tuple[dict, dict]:
        """{entry: force}, {entry: torque about its centre of mass} of the fluid on each
        dynamic body over the step (:func:`multisph.bodies.forces.boundary_forces` with the
        stiffness the solver applied; without ``pressure``, the wall-pressure model's part
        alone, which strong coupling takes after the solve)."""
        if not pressure and sim.wall_pressure.effective_pressure(sim) is None:
            return ({body.entry: np.zeros(3) for body in self.dynamic},
                    {body.entry: np.zeros(3) for body in self.dynamic})
        stiffness = (sim.solver.boundary_stiffness(sim) if pressure
                     else np.zeros(sim.state.count))
        return self.pair_totals(sim, boundary_pair_forces(sim, stiffness))

    def pair_totals(self, sim, pair: np.ndarray) -> tuple[dict, dict]:
        """{entry: force}, {entry: torque about its centre of mass} on each dynamic body of
        per-pair forces ``pair`` (the slots of the boundary neighbour list), summed exactly
        over the pairs: the same bits in any order and on any number of MPI processes
        (multisph.parallel.reduction), where a sum per sample and then over samples would
        change with the split of the fluid."""
        bl = sim.boundary_neighbors
        slots = pair_slots(bl.start, bl.end)
        samples = bl.index[slots]
        owner = self._body_of[samples]
        keep = owner >= 0
        slots, samples, owner = slots[keep], samples[keep], owner[keep]
        f = _pad3(pair[slots].astype(np.float64))
        position = _pad3(sim.boundary.position[samples].astype(np.float64))
        columns = np.zeros((f.shape[0], 6 * len(self.dynamic)))
        for e, body in enumerate(self.dynamic):
            mine = owner == e
            columns[mine, 6 * e:6 * e + 3] = f[mine]
            columns[mine, 6 * e + 3:6 * e + 6] = np.cross(position[mine] - body.rigid.position,
                                                          f[mine])
        totals = sim.exact_sums(columns)
        forces = {body.entry: totals[6 * e:6 * e + 3] for e, body in enumerate(self.dynamic)}
        torques = {body.entry: totals[6 * e + 3:6 * e + 6]
                   for e, body in enumerate(self.dynamic)}
        return forces, torques

    def contact_forces(self, sim, dt: float) -> dict:
        """{entry: (force, torque)} of the contacts of each dynamic body with the static
        solids and the other bodies (:mod:`multisph.bodies.contacts`); equal and opposite
        between two bodies."""
        out = {body.entry: [np.zeros(3), np.zeros(3)] for body in self.bodies}
        spacing = sim.particle_diameter
        position = _pad3(sim.boundary_samples.position)
        velocity = _pad3(sim.boundary_samples.velocity)
        gravity = _pad3(sim.gravity)
        for body in self.dynamic:
            points, point_velocity = self._surface(body, position, velocity)
            centre = body.rigid.position
            reach = self._reach(body)
            mass = body.rigid.mass
            for _, (kind, wall_centre, size, _, _) in self.walls:
                if _far_from_wall(kind, wall_centre, size, centre, reach + spacing):
                    continue
                phi, normal = signed_distance(kind, size, points - wall_centre, self.dim)
                relative = point_velocity
                self._contact(out[body.entry], None, points, [self._inertial(body)], phi,
                              normal, relative, mass, dt, spacing, body.restitution,
                              body.friction, mass * gravity)
            for other in self.bodies:
                if other is body or other.kind not in ("box_obstacle", "sphere", "mesh") or (
                        other.motion == "dynamic" and other.entry < body.entry):
                    continue  # each pair of dynamic bodies once (forces applied to both)
                gap = np.linalg.norm(other.rigid.position - centre)
                if gap > reach + self._reach(other) + spacing:
                    continue
                phi, normal = signed_distance(other.kind, other.size,
                                              other.local_points(points), self.dim)
                normal = normal @ other.rigid.rotation.T
                relative = point_velocity - other.rigid.point_velocity(points)
                pair_mass = mass
                reaction = None
                inertial = [self._inertial(body)]
                if other.motion == "dynamic":
                    pair_mass = mass * other.rigid.mass / (mass + other.rigid.mass)
                    reaction = out[other.entry]
                    inertial.append(self._inertial(other))
                self._contact(out[body.entry], reaction, points, inertial, phi, normal,
                              relative, pair_mass, dt, spacing,
                              0.5 * (body.restitution + other.restitution),
                              0.5 * (body.friction + other.friction), np.zeros(3))
        return out

    @staticmethod
    def _surface(body: Body, position: np.ndarray,
                 velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points, velocities) of a body's surface for its contacts: its samples, or for a
        volume map body its surface points at its pose."""
        if not body.mapped:
            return position[body.index], velocity[body.index]
        r = body.rigid
        points = body.local @ r.rotation.T + r.position
        return points, r.point_velocity(points)

    def _attach_virtual(self, sim) -> None:
        """Each body's boundary particles of the step: its samples and the virtual particles
        of its volume map (made by the neighbour search), and the dynamic body of each."""
        maps = sim.volume_maps
        if not maps or not self.bodies:
            return
        real = sim.boundary_samples.count
        entry = maps.virtual_entry
        self._body_of = np.concatenate([self._sample_body,
                                        np.full(entry.size, -1, dtype=np.int32)])
        dynamic = {body.entry: e for e, body in enumerate(self.dynamic)}
        for body in self.bodies:
            if not body.mapped:
                continue
            body.fluid = real + np.flatnonzero(entry == body.entry)
            if body.entry in dynamic:
                self._body_of[body.fluid] = dynamic[body.entry]

    @staticmethod
    def _inertial(body: Body) -> tuple[float, np.ndarray, np.ndarray]:
        """(mass, world inverse inertia, centre) of a body, for the friction."""
        r = body.rigid
        rotation = r.rotation
        return r.mass, rotation @ r.inverse_inertia @ rotation.T, r.position

    @staticmethod
    def _contact(mine, theirs, points, inertial, phi, normal, relative, mass, dt, spacing,
                 restitution, friction, external) -> None:
        """Add one contact's normal and friction forces and torques to ``mine`` (and the
        opposite to ``theirs``, another dynamic body); ``inertial``: (mass, world inverse
        inertia, centre) of the body and, for two bodies, the other."""
        normal_force = penalty_forces(phi, normal, relative, mass, dt, spacing, restitution)
        touching = np.any(normal_force != 0.0, axis=1)
        if not touching.any():
            return
        friction_force, at = coulomb_friction(normal_force[touching], points[touching],
                                              relative[touching], inertial[0][0], dt, friction,
                                              external, inertial)
        centre = inertial[0][2]
        total = _ordered_sum(normal_force) + friction_force
        torque = moment_sum(points - centre, normal_force) + np.cross(at - centre,
                                                                      friction_force)
        mine[0] += total
        mine[1] += torque
        if theirs is not None:
            other_centre = inertial[1][2]
            theirs[0] -= total
            theirs[1] -= (moment_sum(points - other_centre, normal_force)
                          + np.cross(at - other_centre, friction_force))

    def problem(self, sim) -> str | None:
        """A message when a body's centre left the domain (on an axis that is not periodic) or
        became non-finite; None while every body is inside."""
        for body in self.bodies:
            c = body.rigid.position[:sim.dim]
            outside = ((c < sim.domain_lower) | (c > sim.domain_upper)) & ~sim._periodic_axes
            if not np.all(np.isfinite(c)) or outside.any():
                return (f"[[boundaries]] #{body.entry + 1} ({body.kind}, {body.motion}) left "
                        f"the domain: its centre is at {_fmt(c)}, the domain is "
                        f"{_fmt(sim.domain_lower)} - {_fmt(sim.domain_upper)}")
        return None

    def largest_speed(self) -> float:
        """The largest |v| + |omega| r_max of the bodies (0 without bodies)."""
        return max([0.0] + [self._reach_speed(body) for body in self.bodies])

    @staticmethod
    def _reach(body: Body) -> float:
        """The largest distance of a sample from the centre of mass."""
        if body.reach is None:
            body.reach = (float(np.max(np.linalg.norm(body.local, axis=1))) if body.local.size
                          else 0.0)
        return body.reach

    def _reach_speed(self, body: Body) -> float:
        r = body.rigid
        return float(np.linalg.norm(r.velocity)
                     + np.linalg.norm(r.angular_velocity) * self._reach(body))

    def time_step_limit(self, sim) -> float:
        """dt <= 0.4 d / (|v| + |omega| r_max) over the bodies (the CFL condition of their
        samples)."""
        limit = float("inf")
        for body in self.bodies:
            speed = self._reach_speed(body)
            if speed > 0.0:
                limit = min(limit, sim.cfl_factor * 0.4 * sim.particle_diameter / speed)
        return limit

    # --------------------------------------------------------------- records
    def summary(self) -> list[str]:
        """One line per body: its motion, mass properties and start pose (start-up message)."""
        lines = []
        for body in self.bodies:
            r = body.rigid
            where = f"[[boundaries]] #{body.entry + 1} ({body.kind}, {body.motion})"
            if body.motion == "kinematic":
                lines.append(f"{where}: {self._seen(body)}, centre {_fmt(r.position)}")
                continue
            unit = "kg/m" if self.dim == 2 else "kg"
            volume_unit = "m^2" if self.dim == 2 else "m^3"
            inertia = np.diag(r.inertia) if self.dim == 3 else r.inertia[2, 2]
            lines.append(
                f"{where}: mass {r.mass:.6g} {unit}, volume {body.volume:.6g} {volume_unit}, "
                f"density {r.mass / body.volume if body.volume else float('nan'):.6g} kg/m^3, "
                f"inertia {_fmt(inertia)}, centre of mass "
                f"{_fmt((r.position + r.rotation @ body.mass_offset)[:self.dim])}, "
                f"{self._seen(body)}"
                + (f", hinged at {_fmt(r.position[:self.dim])}" if body.mass_offset.any()
                   else ""))
        return lines

    @staticmethod
    def _seen(body: Body) -> str:
        return "a volume map" if body.mapped else f"{body.index.size} samples"

    def state(self) -> list[dict]:
        """The bodies' state for a checkpoint (JSON-encodable)."""
        return [{"entry": b.entry, "position": b.rigid.position.tolist(),
                 "orientation": b.rigid.orientation.tolist(),
                 "velocity": b.rigid.velocity.tolist(),
                 "angular_velocity": b.rigid.angular_velocity.tolist(),
                 "acceleration": b.acceleration.tolist(),
                 "angular_acceleration": b.angular_acceleration.tolist()}
                for b in self.bodies]

    def restore(self, sim, states: list[dict]) -> None:
        by_entry = {s["entry"]: s for s in states}
        for body in self.bodies:
            s = by_entry.get(body.entry)
            if s is None:
                raise ValueError(f"the checkpoint has no state of [[boundaries]] "
                                 f"#{body.entry + 1}, a {body.motion} body of the scene")
            r = body.rigid
            r.position = np.asarray(s["position"], float)
            r.orientation = np.asarray(s["orientation"], float)
            r.velocity = np.asarray(s["velocity"], float)
            r.angular_velocity = np.asarray(s["angular_velocity"], float)
            body.acceleration = np.asarray(s["acceleration"], float)
            body.angular_acceleration = np.asarray(s["angular_acceleration"], float)
        if self.bodies:
            self.place(sim)

    def rows(self, time: float) -> list[list]:
        """bodies.csv rows: time, entry, centre, quaternion, v, omega, fluid force and torque,
        contact force."""
        out = []
        for b in self.bodies:
            r = b.rigid
            out.append([repr(float(time)), b.entry + 1, *r.position, *r.orientation,
                        *r.velocity, *r.angular_velocity, *b.force, *b.torque,
                        *b.contact_force])
        return out


BODY_COLUMNS = ["time", "entry", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz",
                "wx", "wy", "wz", "fx", "fy", "fz", "tx", "ty", "tz", "contact_fx",
                "contact_fy", "contact_fz"]


def _far_from_wall(kind: str, centre: np.ndarray, size: np.ndarray, point: np.ndarray,
                   reach: float) -> bool:
    """Whether a ball of radius ``reach`` about ``point`` stays clear of a static solid."""
    local = np.abs(point - centre)
    if kind == "box":  # the solid is outside the box: clear while the ball is inside
        return bool(np.all(local + reach < np.where(size == 0.0, np.inf, size)))
    if kind == "sphere":
        return bool(np.linalg.norm(point - centre) > size[0] + reach)
    outside = np.maximum(local - size, 0.0)
    return bool(np.linalg.norm(outside) > reach)


def _ordered_sum(values: np.ndarray) -> np.ndarray:
    """The column sums of ``values`` in row order (serial: the same bits whatever the thread
    count or NumPy's pairwise blocking)."""
    if values.shape[0] == 0:
        return np.zeros(values.shape[1])
    return np.cumsum(values, axis=0)[-1]  # sequential, unlike np.sum's pairwise blocks


def _fmt(values) -> str:
    values = np.atleast_1d(np.asarray(values, dtype=np.float64))
    if values.size == 1:
        return f"{values[0]:.6g}"
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


__all__ = ["BODY_COLUMNS", "Bodies", "Body", "body_geometry", "mass_properties",
           "quaternion_matrix"]
