"""The simulation: one particle state, one pressure solver, plug-in effects, one clock.

The order of a step is :meth:`multisph.pressure.base.PressureSolver.step`; this class provides
the pieces it calls: neighbour search, density, the effects' hooks (:mod:`multisph.effects`),
the adaptive time step and the position update (symplectic Euler, tutorial eq. 15-16).
"""

from __future__ import annotations

import time as _time
from contextlib import contextmanager

import numba
import numpy as np

from multisph.bodies.layer import Bodies
from multisph.boundary import BOUNDARY_METHODS, build_boundary, sample_boundaries
from multisph.boundary.adami2012 import WALL_PRESSURES
from multisph.boundary.maps import VolumeMaps, map_region
from multisph.effects import Effect, check_owners, ordered
from multisph.emitters import build_emitters
from multisph.integrator import (
    add_to_velocity,
    integrate_positions,
    mark_outside,
    max_predicted_speed,
    max_speed,
)
from multisph.kernels import KERNELS, kernel_value
from multisph.mixture import MIXTURE_MODELS
from multisph.multiphase import FORMULATIONS, SolverFields
from multisph.neighbors import PairBuffers, build_cells, find_neighbors, make_grid
from multisph.phase_change import build_phase_change
from multisph.pressure import PRESSURE_SOLVERS
from multisph.pressure.hydrostatic import (
    add_reference_pressure,
    reduced_gravity,
    reference_density,
    split_applies,
)
from multisph.scalars import build_scalar_transport
from multisph.scene import Scene
from multisph.shifting import SHIFTING_MODELS
from multisph.solids import ElasticSolids, elastic_materials
from multisph.state import ParticleState
from multisph.tension import build_tension_models
from multisph.viscosity import VISCOSITY_MODELS

SERIAL_BELOW = 400
"""Fluid particle count below which a step runs on one thread. Measured on 2 cores (2D WCSPH
tank, 2026-12-12): with 100 fluid particles one and two threads take 181 and 183 us per step,
with 400 279 and 260 us; on a loaded machine two threads took 1.5-22 ms per step of a
360-particle tank where one took 0.55-0.85 ms (OpenMP threads wait on each other at every
parallel loop)."""


@contextmanager
def _numba_threads(count: int | None):
    """Run the block with ``count`` Numba threads (None: as configured), then restore."""
    if count is None:
        yield
        return
    before = numba.get_num_threads()
    if before == count:
        yield
        return
    numba.set_num_threads(count)
    try:
        yield
    finally:
        numba.set_num_threads(before)

class BlowUpError(RuntimeError):
    """The state became non-finite or faster than the scene's speed bound."""


class Simulation:
    """Runs a :class:`~multisph.scene.Scene`.

    >>> sim = Simulation(Scene.from_toml("examples/dam_break_2d.toml"))
    >>> sim.run_until(0.1)
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        # the MPI domain (multisph.parallel.domain) when the run is spread over processes
        self.parallel = None
        s = scene.settings
        sim = s["simulation"]
        self.dim = scene.dim
        self.dtype = scene.dtype
        self.particle_radius = sim["particle_radius"]
        self.particle_diameter = 2.0 * self.particle_radius
        self.support_radius = sim["support_factor"] * self.particle_radius
        self.smoothing_length = 0.5 * self.support_radius
        self.kernel_kind = KERNELS[sim["kernel"]]
        self.gravity = np.asarray(sim["gravity"], dtype=self.dtype)
        self.sort_interval = sim["sort_interval"]
        t = s["time"]
        self.time_mode = t["mode"]
        self.cfl_factor = t["cfl_factor"]
        self.min_dt, self.max_dt, self.fixed_dt = t["min_dt"], t["max_dt"], t["dt"]
        self.max_growth = t["max_growth"]
        self.end_time = sim["end_time"]

        self.particle_volume = scene.particle_volume  # V of every fluid particle (m = rho0 V)
        fluid = scene.fluid_particles()
        self.state = ParticleState.create(
            fluid["position"], fluid["velocity"], fluid["mass"], fluid["rest_density"],
            fluid["kinematic_viscosity"], fluid["material"], dtype=self.dtype,
            fields=scene.particle_fields(), settings=s)
        for number, block in enumerate(s["fluid_blocks"]):
            taken = np.flatnonzero(fluid["source_block"] == number)
            if taken.size:
                self.state.apply_source(taken, block, s)
        periodic = tuple(sim["periodic"])
        self.emitters = build_emitters(s, self.particle_diameter, self.particle_volume,
                                       self.dim)
        # the walls around each emitter with ``walls = true`` (None for the others)
        self.emitter_walls = [e.wall_samples(self.support_radius) if e.walls else None
                              for e in self.emitters]
        samples = sample_boundaries(s["boundaries"], self.particle_diameter, periodic, self.dim,
                                    extra=[w for w in self.emitter_walls if w is not None],
                                    extra_wall=s["viscosity"]["boundary"])

        if sim["domain_min"] is not None:
            lower = np.array(sim["domain_min"], dtype=np.float64)
            upper = np.array(sim["domain_max"], dtype=np.float64)
        else:
            # the volume-map entries' solids (no samples) count like sampled walls
            solids = [np.array(map_region(spec, self.dim))[:, :self.dim]
                      for spec in s["boundaries"] if spec.get("representation") == "volume_map"]
            allpts = np.concatenate([self.state.position.astype(np.float64), samples.position,
                                     *solids])
            margin = 2.0 * self.support_radius
            lower, upper = allpts.min(axis=0) - margin, allpts.max(axis=0) + margin
        self.domain_lower, self.domain_upper = lower, upper
        self.periodic = periodic
        self._periodic_axes = np.array(periodic, dtype=np.bool_)  # for the escape check
        self.grid = make_grid(lower, upper, self.support_radius, periodic)
        self.period = self.grid.period.astype(self.dtype)
        self.wrap_lower = self.grid.lower.astype(self.dtype)
        # jittered starts: every particle into its period (the position update's wrap, dt = 0)
        integrate_positions(self.state.position, self.state.velocity, self.dtype(0.0),
                            self.wrap_lower, self.period)

        # the boundary samples (the walls' and bodies' particles), and the boundary the fluid's
        # passes read: the samples, followed after every neighbour search by the virtual
        # particles of the volume maps (multisph.boundary.maps) where there are maps
        self.boundary_samples = build_boundary(samples, s["boundary_handling"]["method"],
                                               self.grid, self.kernel_kind,
                                               self.particle_volume, self.dtype)
        self.boundary = self.boundary_samples
        self._b_lattice = samples.lattice.copy()
        self._boundary_method = s["boundary_handling"]["method"]
        # the samples with Akinci volumes, the moving ones (set by the bodies) and the walls'
        # volumes without the bodies (boundary_moved)
        self._b_akinci = np.flatnonzero(~self._b_lattice)
        self._b_moving = np.zeros(0, dtype=np.int64)
        self._b_static_volume = None
        # the exact opposite of the no-slip walls' viscous force on each boundary particle,
        # where a viscosity model computes it for dynamic bodies (morris1997); None otherwise
        self.body_viscous_forces: np.ndarray | None = None
        self.body_viscous_pairs: np.ndarray | None = None  # the same per pair
        self._b_touched = np.zeros(0, dtype=np.int64)  # samples whose volume moved bodies set
        # the pressure of the boundary particles in the fluid's pressure force
        self.wall_pressure = WALL_PRESSURES[s["boundary_handling"]["pressure"]]()
        _, self._b_cell_start, self._b_order = build_cells(self.boundary_samples.position,
                                                           self.grid)
        # the entries given by volume maps (precomputed or from the disk cache)
        self.volume_maps = VolumeMaps(self)
        # the entries that move (kinematic and dynamic bodies; multisph.bodies)
        self.bodies = Bodies(self)

        self.formulation = FORMULATIONS[s["multiphase"]["formulation"]](s["multiphase"])
        self.fields: SolverFields | None = None
        self.solver = PRESSURE_SOLVERS[s["pressure"]["solver"]](s["pressure"])
        # [pressure] hydrostatic_split: the solve works on p - p_ref, p_ref the hydrostatic
        # field of rho_ref (0: no split; multisph.pressure.hydrostatic)
        self.reference_density = reference_density(s) if split_applies(s) else 0.0
        heights = self.state.position.astype(np.float64) @ self.gravity.astype(np.float64)
        self.reference_top = (self.reference_density * float(heights.min())
                              if self.reference_density and heights.size else 0.0)
        self.viscosity = VISCOSITY_MODELS[s["viscosity"]["method"]](s["viscosity"])
        self.tension = build_tension_models(s)
        self.shifting = SHIFTING_MODELS[s["shifting"]["method"]](s["shifting"])
        # temperature and concentrations ([heat], [concentration]); None when both are off
        self.transport = build_scalar_transport(s)
        # the non-pressure effects; their order is the order of their sums into the
        # accelerations and velocities, so a new model is appended here
        # [phase_change]: takes over the heat's temperature update, then applies the material
        # laws of the temperature right after the transport (its order follows the transport's)
        self.phase_change = build_phase_change(s, self.transport)
        self.mixture = MIXTURE_MODELS[s["mixture"]["model"]](s["mixture"])
        # elastic materials (multisph.solids): their particles' block at the start, by id
        self.source_block = fluid["source_block"].copy()
        self.elastic = ElasticSolids(s) if elastic_materials(s) else None
        # the effects of the step, in the order their classes declare (multisph.effects), with
        # one owner per particle array
        self.effects: list[Effect] = ordered([
            self.viscosity, *self.tension, self.shifting, self.transport, self.phase_change,
            self.mixture if s["mixture"]["model"] != "none" else None, self.elastic])
        check_owners(self.effects)
        # [simulation] flow = false: the particles are held still, a step only transports
        # the scalars (see _still_step)
        self.flow = sim["flow"]
        self._block_count = self.state.count  # ids 0..n-1; emitted particles follow

        self.time = 0.0
        self.step_count = 0
        self.removed_count = 0
        self.timings = {"neighbors": 0.0, "pressure": 0.0, "divergence": 0.0, "other": 0.0,
                        "exchange": 0.0}
        self.last_step: dict = {}
        self.max_speed_bound = sim["max_speed"] or self._default_speed_bound()
        self.startup_speed, self.startup_duration = self._startup(t["startup_speed"])
        self.dt = self.fixed_dt if self.time_mode == "fixed" else self.max_dt
        self.dt = min(self.dt, self.viscosity.time_step_limit(self),
                      self.solver.time_step_limit(self))
        self._prepared = False
        self._scratch: dict[str, np.ndarray] = {}
        self._fluid_pairs = PairBuffers()
        self._boundary_pairs = PairBuffers(margin=0.5)  # wall contacts change in bursts
        self.kernel_at_zero = kernel_value(0.0, self.support_radius, self.kernel_kind, self.dim)
        # the plug-ins' per-particle properties of the start (a mixture's masses, a phase
        # change's enthalpies and rest densities), as before every neighbour search
        for effect in self.effects:
            effect.prepare_particles(self)

    # ------------------------------------------------------------------ helpers
    def distribute(self, domain) -> None:
        """Spread the run over the MPI processes of ``domain`` (a
        :class:`multisph.parallel.Domain`): keep this process's piece. Raises SceneError
        naming what of the scene does not run on several processes."""
        from multisph.parallel import unsupported
        from multisph.scene import SceneError

        missing = unsupported(self)
        if missing:
            raise SceneError(f"{self.scene.source}: this scene cannot run on several MPI "
                             f"processes yet: {', '.join(missing)} run on one process only "
                             "(docs/limitations.md); run it without mpiexec")
        self.parallel = domain
        domain.adopt(self)

    @property
    def owned_count(self) -> int:
        """The particles this process owns (all of them without MPI); rows after them are
        ghost copies of other processes' particles."""
        return self.state.count if self.parallel is None else self.parallel.owned

    @property
    def particle_count(self) -> int:
        """The fluid particles of the whole run (over every MPI process)."""
        return self.state.count if self.parallel is None else self.parallel.total_count()

    def halo_refresh(self, *arrays: np.ndarray) -> None:
        """Under MPI: the ghosts' rows of ``arrays`` from their owners (the pressure solvers'
        iterates after every iteration); nothing on one process."""
        if self.parallel is not None:
            self.parallel.refresh(*arrays)

    def global_min(self, value: float) -> float:
        """The smallest ``value`` over every MPI process (``value`` on one process)."""
        return value if self.parallel is None else self.parallel.min(value)

    def global_max(self, value: float) -> float:
        """The largest ``value`` over every MPI process (``value`` on one process)."""
        return value if self.parallel is None else self.parallel.max(value)

    def global_sum(self, value: float) -> float:
        """The sum of ``value`` over every MPI process (``value`` on one process)."""
        return value if self.parallel is None else self.parallel.sum(value)

    def exact_sum(self, values: np.ndarray) -> float:
        """The correctly rounded sum of ``values`` (this process's terms), over every MPI
        process: the same bits for any number of processes (multisph.parallel.reduction)."""
        if self.parallel is None:
            from multisph.parallel.reduction import exact_sum

            return exact_sum(values)
        return self.parallel.exact_sum(values)

    def exact_sums(self, columns: np.ndarray) -> np.ndarray:
        """:meth:`exact_sum` of every column of ``columns`` (n, c), in one reduction."""
        if self.parallel is None:
            from multisph.parallel.reduction import exact_sum

            return np.array([exact_sum(columns[:, c]) for c in range(columns.shape[1])])
        return self.parallel.exact_sums(columns)

    def _default_speed_bound(self) -> float:
        """20x the largest speed the scene can plausibly reach by free fall or its start."""
        extent = float(np.max(self.domain_upper - self.domain_lower))
        g = float(np.linalg.norm(self.gravity))
        v0 = float(np.max(np.linalg.norm(self.state.velocity, axis=1))) if self.state.count else 0
        v0 = max([v0] + [e.speed for e in self.emitters]
                 + [self.bodies.largest_speed()])
        return 20.0 * (np.sqrt(2.0 * g * extent) + v0) + 1.0

    def _startup(self, factor: float) -> tuple[float, float]:
        """The start-up speed of the CFL condition, ``factor`` 2 sqrt(g H), and how long it
        holds, sqrt(2 H / g): H is the initial fluid's extent along gravity plus one particle
        diameter (see :meth:`choose_time_step`). (0, 0) without gravity or initial fluid."""
        g = float(np.linalg.norm(self.gravity))
        if factor == 0.0 or g == 0.0 or self.state.count == 0:
            return 0.0, 0.0
        depth = self.state.position.astype(np.float64) @ (self.gravity.astype(np.float64) / g)
        height = float(depth.max() - depth.min()) + self.particle_diameter
        return factor * 2.0 * float(np.sqrt(g * height)), float(np.sqrt(2.0 * height / g))

    def scratch(self, name: str, like: np.ndarray) -> np.ndarray:
        """A work array shaped like ``like``, kept across steps (reallocated on size change)."""
        return self.work_array(name, like.shape, like.dtype)

    def work_array(self, name: str, shape: tuple, dtype) -> np.ndarray:
        """A work array of ``shape`` and ``dtype`` under ``name``, kept across steps
        (reallocated when the particle count changes its shape); its values are whatever the
        last user left."""
        buffer = self._scratch.get(name)
        if buffer is None or buffer.shape != tuple(shape) or buffer.dtype != dtype:
            buffer = self._scratch[name] = np.empty(shape, dtype=dtype)
        return buffer

    @contextmanager
    def timer(self, phase: str):
        start = _time.perf_counter()
        try:
            yield
        finally:
            self.timings[phase] += _time.perf_counter() - start

    # ------------------------------------------------------------ neighbourhood
    def update_neighbors(self) -> None:
        """Rebuild the grid and neighbour lists; reorder particles by cell now and then."""
        with self.timer("neighbors"):
            pos = self.state.position
            _, cell_start, order = build_cells(pos, self.grid)
            if self.parallel is not None:
                pass  # the domain keeps one process's order (its keys; prepare)
            elif self.step_count % self.sort_interval == 0:
                self.state.take(order)  # memory order follows the grid: cache-friendly passes
                self._fluid_pairs.reorder(order)  # last neighbour counts, for a one-pass list
                self._boundary_pairs.reorder(order)
                order = np.arange(self.state.count, dtype=np.int32)
                pos = self.state.position
            # the kernel sums of the summation density come with the lists; the lists' storage
            # is reused from step to step (the previous lists are overwritten, and let go
            # first, so that a growing storage does not coexist with the old one); both lists
            # visit the fluid particles in cell order
            self.fluid_neighbors = self.boundary_neighbors = None
            # under MPI the ghosts get empty rows: every value a pass reads from a ghost comes
            # from its owner (multisph.parallel.domain), so passes skip them
            query, query_order = pos, order
            if self.parallel is not None:
                query, query_order = pos[:self.owned_count], order[order < self.owned_count]
            self.fluid_neighbors = find_neighbors(query, pos, self.grid, cell_start, order,
                                                  self.kernel_kind, exclude_self=True,
                                                  weights=self.formulation.neighbor_weights(self),
                                                  buffers=self._fluid_pairs,
                                                  query_order=query_order)
            samples = self.boundary_samples
            self.boundary_neighbors = find_neighbors(query, samples.position, self.grid,
                                                     self._b_cell_start, self._b_order,
                                                     self.kernel_kind, exclude_self=False,
                                                     weights=samples.volume,
                                                     buffers=self._boundary_pairs,
                                                     query_order=query_order)
            if self.parallel is not None:
                self.fluid_neighbors = self.fluid_neighbors.padded(pos.shape[0])
                self.boundary_neighbors = self.boundary_neighbors.padded(pos.shape[0])
            if self.volume_maps:
                self.boundary, self.boundary_neighbors = self.volume_maps.extend(
                    self, samples, self.boundary_neighbors)

    def boundary_moved(self, moving: np.ndarray) -> None:
        """After bodies moved boundary samples: the boundary cells of the new positions and the
        Akinci volumes (V_b = 1 / sum W, Akinci et al. 2012 eq. 4) of every sample that has
        them within the support of a moving sample (the moving samples' own and the walls'
        next to them); the others keep their volumes of the static walls alone. ``moving``:
        the indices of the moving samples (the same set every call)."""
        b = self.boundary_samples
        _, self._b_cell_start, self._b_order = build_cells(b.position, self.grid)
        self._prepared = False
        self._b_moving = moving
        if self._b_akinci.size == 0 or moving.size == 0:
            return
        if self._b_static_volume is None:  # once: the walls' volumes without the bodies
            self._prepare_moving_volumes()
        moving = b.position[self._b_moving]
        # the static samples with Akinci volumes within a support of the moving samples'
        # bounding box (on periodic axes: all along them), then those within a support of a
        # moving sample
        reach = self.support_radius
        lower, upper = moving.min(axis=0) - reach, moving.max(axis=0) + reach
        fixed = self._b_fixed_position
        inside = np.all(((fixed >= lower) & (fixed <= upper)) | self._periodic_axes, axis=1)
        candidates = self._b_fixed_akinci[inside]
        touched = self._b_moving_akinci
        if candidates.size:
            _, m_start, m_order = build_cells(moving, self.grid)
            near = find_neighbors(b.position[candidates], moving, self.grid, m_start, m_order,
                                  self.kernel_kind)
            touched = np.concatenate([touched, candidates[near.end > near.start[:-1]]])
        last = self._b_touched
        b.volume[last] = self._b_static_volume[last]
        if touched.size:
            ones = np.ones(b.count, dtype=self.dtype)
            sums = find_neighbors(b.position[touched], b.position, self.grid,
                                  self._b_cell_start, self._b_order, self.kernel_kind,
                                  weights=ones).kernel_sum  # includes the sample itself
            b.volume[touched] = 1.0 / sums
        self._b_touched = touched

    def _prepare_moving_volumes(self) -> None:
        """The walls' Akinci volumes without the bodies, and the static and moving samples
        with Akinci volumes (:meth:`boundary_moved`)."""
        b = self.boundary_samples
        moving = np.zeros(b.count, dtype=bool)
        moving[self._b_moving] = True
        static = np.flatnonzero(~moving)
        alone = BOUNDARY_METHODS[self._boundary_method](b.position[static], self.grid,
                                                        self.kernel_kind, self.dtype)
        self._b_static_volume = b.volume.copy()
        self._b_static_volume[static] = alone
        self._b_static_volume[self._b_lattice] = self.particle_volume
        akinci = np.zeros(b.count, dtype=bool)
        akinci[self._b_akinci] = True
        self._b_fixed_akinci = np.flatnonzero(akinci & ~moving)
        self._b_moving_akinci = np.flatnonzero(akinci & moving)
        self._b_fixed_position = b.position[self._b_fixed_akinci].copy()
        b.volume[:] = self._b_static_volume

    def boundary_for_output(self):
        """The boundary as frames and pictures show it: the samples, and the surface points
        of the volume-map entries at their poses (volume 0)."""
        if not self.volume_maps:
            return self.boundary_samples
        return self.volume_maps.surfaces(self, self.boundary_samples)

    def pair_arrays(self) -> tuple:
        """The fluid and boundary neighbour lists as the passes over pairs take them:
        (f_start, f_end, f_index, f_grad, b_volume, b_start, b_end, b_index, b_grad)."""
        fl, bl = self.fluid_neighbors, self.boundary_neighbors
        return (fl.start, fl.end, fl.index, fl.gradient, self.boundary.volume, bl.start, bl.end,
                bl.index, bl.gradient)

    def compute_density(self) -> SolverFields:
        """Densities from the kernel sums of the current neighbour lists, as the multiphase
        formulation defines them (standard: rho_i = sum_j m_j W_ij + rho0_i sum_b V_b W_ib,
        tutorial eq. 6 and Akinci 2012 eq. 6; density contrast: rho~_i = m_i delta_i), and the
        solver fields that go with them."""
        self.fields = self.formulation.update(self)
        if self.parallel is not None:  # the ghosts' densities and weights from their owners
            self.parallel.refresh_fields(self)
        return self.fields

    def state_changed(self) -> None:
        """Call after editing ``state`` arrays by hand (positions, materials, masses...): the
        next step recomputes neighbours, densities and solver factors first."""
        self._prepared = False

    def prepare(self) -> None:
        """Neighbours and position-dependent quantities for the current positions."""
        if self.parallel is not None:
            with self.timer("exchange"):
                kept = self.parallel.distribute(self, self.step_count % self.sort_interval == 0)
            for pairs in (self._fluid_pairs, self._boundary_pairs):  # the rows' last sizes
                if kept is None:
                    pairs.counts = None
                elif kept is not True:
                    pairs.reorder(kept)
        for effect in self.effects:
            effect.prepare_particles(self)
        self.update_neighbors()
        with self.timer("other"):
            self.solver.prepare(self)
            self.wall_pressure.prepare(self)
            self.bodies.prepare(self)
        self._prepared = True

    # -------------------------------------------------------------- the step
    def non_pressure_acceleration(self) -> None:
        """a = g + the accelerations of the effects (viscosity, tension, adhesion...)."""
        if self.reference_density:  # the hydrostatic split: the reduced gravity
            reduced_gravity(self.gravity, self.dtype(self.reference_density),
                            self.state.density, self.state.acceleration)
        else:
            self.state.acceleration[:] = self.gravity
        for effect in self.effects:
            effect.accelerate(self)

    def body_force_magnitude(self) -> float:
        """|g|, or under the hydrostatic split the largest |g (1 - rho_ref / rho0_i)| of the
        reduced gravity (inf-safe: a tiny positive number without gravity)."""
        g = float(np.linalg.norm(self.gravity))
        if self.reference_density and self.state.count:
            rest = self.state.rest_density
            g *= float(max(abs(1.0 - self.reference_density / float(rest.min())),
                           abs(1.0 - self.reference_density / float(rest.max()))))
        return max(g, 1e-300)

    def add_reference_pressure(self) -> None:
        """The hydrostatic split's reference field into ``state.pressure`` (after a solve),
        so that it holds the pressure itself: p = p' + rho_ref g . (x - x_top)."""
        if self.reference_density:
            add_reference_pressure(self.state.position, self.gravity,
                                   self.dtype(self.reference_density),
                                   self.dtype(self.reference_top), self.state.pressure)

    def correct_velocities(self) -> dict:
        """The effects' velocity corrections after the pressure solve (XSPH, implicit
        viscosity); returns the figures they report (iterations)."""
        figures: dict = {}
        for effect in self.effects:
            figures.update(effect.correct_velocity(self) or {})
        self.halo_refresh(self.state.velocity)  # under MPI: the corrected ghosts' velocities
        return figures

    def predict_velocities(self, dt: float) -> dict:
        """The effects' velocity changes with the step's dt before the pressure solve
        (implicit elastic solids); returns their figures."""
        figures: dict = {}
        for effect in self.effects:
            figures.update(effect.predict_velocity(self, dt) or {})
        return figures

    def begin_projection(self) -> None:
        """The effects' hook before a pressure solver's projection of the velocities."""
        for effect in self.effects:
            effect.begin_projection(self)

    def end_projection(self) -> None:
        """The effects' hook after the projection (in the same order)."""
        for effect in self.effects:
            effect.end_projection(self)

    def choose_time_step(self) -> float:
        """CFL time step dt = lambda 0.4 d / max|v + a dt| (tutorial eq. 17), within limits.

        During the start-up, t < sqrt(2 H / g), the speed in the CFL condition is at least
        ``[time] startup_speed`` times 2 sqrt(g H), H the fluid's initial height: the front
        speed of the shallow-water dam-break solution (Ritter 1892, Z. VDI 36; Stoker 1957,
        "Water Waves"). A fluid released at rest would otherwise start at max_dt, where a
        projection solver (Bender & Koschier 2017; Ihmsen et al. 2014) meets its mean-error
        tolerance with the floor rows of a tall column still compressed, and the next step
        kicks the column; docs/methods.md (time stepping) gives the measurements and
        multisph.validation.tall_column checks it.
        """
        if self.time_mode == "fixed":
            dt = self.fixed_dt
        else:
            n = self.owned_count
            vmax = max_predicted_speed(self.state.velocity[:n], self.state.acceleration[:n],
                                       self.dtype(self.dt)) if n else 0.0
            if self.time < self.startup_duration:
                vmax = max(vmax, self.startup_speed)
            dt = self.max_dt
            if vmax > 0.0:
                dt = self.cfl_factor * 0.4 * self.particle_diameter / vmax
            if self.step_count > 0:
                dt = min(dt, self.max_growth * self.dt)
            dt = float(np.clip(dt, self.min_dt, self.max_dt))
        limit = min(self.solver.time_step_limit(self), self.bodies.time_step_limit(self),
                    *(effect.time_step_limit(self) for effect in self.effects))
        self.dt = min(dt, limit)
        if self.parallel is not None:  # dt decreases with vmax: the minimum is one process's
            self.dt = self.parallel.min(self.dt)
        return self.dt

    def add_acceleration(self, dt: float) -> None:
        """v += dt a; under MPI the ghosts' velocities then come from their owners (the
        pressure solve and the velocity corrections read them)."""
        add_to_velocity(self.state.velocity, self.state.acceleration, self.dtype(dt))
        self.halo_refresh(self.state.velocity)

    def advance_positions(self, dt: float) -> None:
        """x += dt v (after the effects' position corrections: particle shifting); remove
        particles that left the domain; new neighbours for the next step."""
        with self.timer("other"):
            for effect in self.effects:
                effect.transport(self, dt)
            for effect in self.effects:
                effect.correct_positions(self, dt)
            # the bodies, under the forces of this step's neighbour lists and pressures
            self.bodies.advance(self, dt)
            if self.parallel is not None:
                self.parallel.drop_ghosts(self)
            integrate_positions(self.state.position, self.state.velocity, self.dtype(dt),
                                self.wrap_lower, self.period)
            self._remove_escaped()
        self.time += dt
        self._emit()
        self.step_count += 1
        self.prepare()

    @property
    def emitted_count(self) -> int:
        """Particles added by the emitters so far."""
        return sum(e.emitted for e in self.emitters)

    def _emit(self) -> None:
        """Add the rows that the emitters owe by now (:mod:`multisph.emitters`)."""
        for emitter in self.emitters:
            first_id = self._block_count + self.emitted_count
            reusable = emitter.reusable(self.state.position, self.state.material)
            if self.parallel is not None:  # the lowest ids over every process are reused
                ids = self.parallel.gather_ids(self.state.particle_id[reusable])
            else:
                ids = np.sort(self.state.particle_id[reusable], kind="stable")
            position, velocity = emitter.due(self.time, ids.size)
            if position.shape[0] == 0:
                continue
            if ids.size:
                chosen = ids[:position.shape[0]]
                mine = reusable[np.isin(self.state.particle_id[reusable], chosen)]
                slot = np.searchsorted(chosen, self.state.particle_id[mine])
                order = np.argsort(slot, kind="stable")
                taken, slot = mine[order], slot[order]
                self._place_again(taken, position[slot], velocity[slot])
                self.state.apply_source(taken, emitter.spec, self.scene.settings)
                emitter.reused += chosen.size
                position, velocity = position[chosen.size:], velocity[chosen.size:]
                if position.shape[0] == 0:
                    continue
            new = ParticleState.create(position, velocity, emitter.mass, emitter.rest_density,
                                       emitter.viscosity, emitter.material, self.dtype,
                                       self.state.field_specs, self.scene.settings)
            new.particle_id += first_id
            new.apply_source(np.arange(new.count), emitter.spec, self.scene.settings)
            if self.parallel is not None:  # every process makes the rows, each keeps its own
                self.parallel.append_new(self, new)
            else:
                self.state.append(new)

    def _place_again(self, index: np.ndarray, position: np.ndarray,
                     velocity: np.ndarray) -> None:
        """Particles taken back by an emitter start over at ``position``: the row's velocity,
        no pressure and no warm start (their old neighbourhood is gone)."""
        s = self.state
        s.position[index] = position
        s.velocity[index] = velocity
        s.acceleration[index] = 0.0
        for name in ("pressure", "density_stiffness", "divergence_stiffness"):
            getattr(s, name)[index] = 0.0
        s.density[index] = s.rest_density[index]
        s.initialise(index, self.scene.settings)  # the plug-ins' fields, as for new particles

    def _remove_escaped(self) -> None:
        outside = self.work_array("escaped", (self.state.count,), np.bool_)
        removed = mark_outside(self.state.position, self.domain_lower, self.domain_upper,
                               self._periodic_axes, outside)
        if removed:
            self.state.take(np.flatnonzero(~outside))
            if self.parallel is not None:
                self.parallel.key = self.parallel.key[~outside]
                self.parallel.owned = self.state.count
        if self.parallel is not None:
            removed = self.parallel.sum(removed)
        self.removed_count += removed

    def step(self) -> dict:
        """One time step; returns its figures (dt, iterations...). Raises BlowUpError.

        Scenes with fewer than :data:`SERIAL_BELOW` fluid particles step on one thread: there
        the start of every parallel loop costs more than it shares out.
        """
        with _numba_threads(1 if self.state.count < SERIAL_BELOW else None):
            return self._step()

    def _still_step(self) -> dict:
        """A step of ``[simulation] flow = false``: the particles stay where they are (no
        pressure solve, no forces, no position update, no emitters) and only the effects'
        ``transport`` hook runs, with dt = ``[time] dt`` (mode fixed) or ``max_dt``; the
        scalar transport sub-steps within it by its own diffusion bound. The neighbour lists
        and densities are those of the start."""
        if not self._prepared:
            self.prepare()
        dt = self.fixed_dt if self.time_mode == "fixed" else self.max_dt
        self.dt = dt
        with self.timer("other"):
            for effect in self.effects:
                effect.transport(self, dt)
        self.time += dt
        self.step_count += 1
        info = {"dt": dt, "pressure_iterations": 0, "divergence_iterations": 0,
                "max_speed": 0.0}
        self._end_step(info)
        return info

    def _end_step(self, info: dict) -> None:
        """The effects' figures of the step into ``info``, then the physical-range check."""
        for effect in self.effects:
            info.update(effect.step_figures(self))
        self._check_physical_range()
        self.last_step = info

    def _check_physical_range(self) -> None:
        """Raise BlowUpError with the first effect's message about a quantity that left its
        physical range in the step (:meth:`multisph.effects.Effect.state_problem`), or the
        bodies' about a body that left the domain."""
        problems = [effect.state_problem(self) for effect in self.effects]
        for problem in [*problems, self.bodies.problem(self)]:
            if problem:
                raise BlowUpError(f"stopped at t = {self.time:.6g} s, step {self.step_count}: "
                                  f"{problem}")

    def _step(self) -> dict:
        if not self.flow:
            return self._still_step()
        if not self._prepared:
            self.prepare()
        info = self.solver.step(self)
        info["dt"] = self.dt
        n = self.owned_count
        vmax = max_speed(self.state.velocity[:n]) if n else 0.0
        if self.parallel is not None:
            vmax = self.parallel.max(vmax)
        info["max_speed"] = vmax
        if not np.isfinite(vmax) or vmax > self.max_speed_bound:
            what = "non-finite velocity (NaN)" if not np.isfinite(vmax) else (
                f"speed {vmax:.3g} m/s beyond the bound {self.max_speed_bound:.3g} m/s "
                "([simulation] max_speed)")
            raise BlowUpError(f"blow-up at t = {self.time:.6g} s, step {self.step_count}: {what}")
        if self.particle_count == 0:
            raise BlowUpError(f"all fluid particles left the domain by t = {self.time:.6g} s")
        self._end_step(info)
        return info

    def run_until(self, end_time: float, callback=None) -> None:
        """Step until ``end_time``; ``callback(sim)`` after every step."""
        while self.time < end_time - 1e-12:
            self.step()
            if callback is not None:
                callback(self)

    # --------------------------------------------------------------- outputs
    def point_fields(self) -> dict[str, np.ndarray]:
        for effect in self.effects:
            effect.update_output(self)
        s = self.state
        return {
            "velocity": s.velocity,
            "speed": np.linalg.norm(s.velocity, axis=1),
            "density": s.density,
            "pressure": s.pressure,
            "material": s.material,
            "particle_id": s.particle_id,
            **s.frame_fields(),
        }

    def field(self, name: str, phase: str | None = None) -> np.ndarray:
        """A copy of the particles' field ``name``, as the frames name it: ``position``,
        ``velocity``, ``speed``, ``density``, ``pressure``, ``material`` (ids into
        ``scene.material_names``), ``particle_id`` and the methods' fields (``temperature``,
        ``concentration_<name>``, a mixture's ``volume_fraction``, ...). ``phase``: the column
        of one material of a per-material field, by its name
        (``sim.field("volume_fraction", phase="oil")``)."""
        fields = {"position": self.state.position, **self.point_fields()}
        if name not in fields:
            raise KeyError(f"no particle field {name!r}; the fields are "
                           + ", ".join(sorted(fields)))
        values = fields[name]
        if phase is None:
            return np.array(values, copy=True)
        names = self.scene.material_names
        if values.ndim != 2 or values.shape[1] != len(names):
            raise KeyError(f"the field {name!r} has no column per material: give no phase")
        if phase not in names:
            raise KeyError(f"no material {phase!r}; the materials are " + ", ".join(names))
        return np.array(values[:, names.index(phase)], copy=True)

    def write_frame(self, path) -> None:
        """Write the particles and their fields to a VTK PolyData file (``.vtp``) at ``path``,
        as a run's frames are written."""
        from multisph.io.vtk import write_vtp

        write_vtp(path, self.state.position, self.point_fields())

    def checkpoint_meta(self) -> dict:
        return {"time": self.time, "step_count": self.step_count, "dt": self.dt,
                "solver": self.solver.checkpoint_meta(),
                "removed_count": self.removed_count,
                "emitters": [e.progress() for e in self.emitters],
                **({"bodies": self.bodies.state()} if self.bodies.moving else {})}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        self.state = ParticleState.from_arrays(arrays, self.state.field_specs,
                                               self.scene.settings)
        self.time = float(meta["time"])
        self.step_count = int(meta["step_count"])
        self.dt = float(meta["dt"])
        self.solver.restore_meta(meta.get("solver", {}))
        self.removed_count = int(meta["removed_count"])
        for emitter, progress in zip(self.emitters, meta.get("emitters", []), strict=False):
            emitter.set_progress(progress)
        if self.bodies.moving:
            self.bodies.restore(self, meta.get("bodies", []))
        self._prepared = False
        if self.parallel is not None:  # every process read the whole state: its piece
            self.parallel.adopt(self)

    def total_momentum(self) -> np.ndarray:
        return (self.state.mass[:, None].astype(np.float64) * self.state.velocity).sum(axis=0)
