"""The divergence-free mixture model on DFSPH, after Jiang, Li, Ruan, Hu & Bao 2020 ("A
divergence-free mixture model for multiphase fluids", Computer Graphics Forum 39(8), SCA).

It keeps Ren et al.'s (2014) mixture (:mod:`multisph.mixture.ren2014`: fractions, mixture
density and mass, drift velocities u_mk with the slip, pressure and Brownian terms, the diffusion
tensor in the momentum equation, miscibility groups, the same ``[mixture]`` keys) and changes
what is incompressible. Summing the phase continuity equations
d alpha_k / dt + div(alpha_k v_k) = 0 over k with sum_k alpha_k = 1 gives div j = 0 for the
volume-averaged velocity j = sum_k alpha_k v_k = v_m + w, w = sum_k alpha_k u_mk, while div v_m
does not vanish where the phases drift. So (docs/methods.md, "Divergence-free mixture model"):

* the particle state's velocity is v_m (its momentum equation is Ren et al.'s eq. 6, so the
  mixture's momentum sum_i m_i v_m,i changes only by pair-symmetric forces, walls and gravity);
* both DFSPH solves act on j: w is added to the velocities before each solve and taken off after
  it (hooks :meth:`begin_projection` and :meth:`end_projection`), so v_m receives the pressure
  impulse that makes j divergence-free (its divergence solve) and keeps the density at rest
  (its density solve), with the density-contrast formulation's volume sums;
* the particles move with j: x += dt w here, then x += dt v_m in the position update;
* the fractions move relative to j, D alpha_k / Dt = -div(alpha_k u_jk) with the corrected drift
  u_jk = u_mk - w (:func:`~multisph.mixture.divergence_free.volume_drift`), whose
  volume-weighted sum is zero: the pair fluxes then exchange each phase's volume between two
  particles and sum to zero over the phases, so sum_i V alpha_ik is conserved (to the clamping
  of negative fractions) and no renormalisation is needed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from multisph.fields import ParticleField
from multisph.mixture.divergence_free import volume_drift
from multisph.mixture.ren2014 import Ren2014

if TYPE_CHECKING:
    from multisph.simulation import Simulation


class Jiang2020(Ren2014):
    """Ren et al.'s mixture with the volume-averaged velocity j projected by DFSPH, the
    particles advected with j and the drift corrected to conserve every phase's volume."""

    name = "jiang2020"
    scene_keys = {
        **Ren2014.scene_keys,
    }
    # parts of the model that are switched off only to show what each does (tests, report)
    project_volume_velocity = True  # the DFSPH solves act on j = v_m + w (else on v_m)
    correct_drift = True  # fluxes with u_jk = u_mk - w (else with Ren et al.'s u_mk)

    @classmethod
    def check(cls, scene: dict) -> list[tuple[str, str, Any, str]]:
        if scene["pressure"]["solver"] != "dfsph":
            return [("pressure", "solver", scene["pressure"]["solver"],
                     f"[mixture] model = '{cls.name}' projects the volume-averaged velocity "
                     "with DFSPH's divergence and density solves: set [pressure] solver = "
                     "'dfsph' (or use model = 'ren2014' with solver = 'wcsph')")]
        return []

    @classmethod
    def scene_fields(cls, settings: dict) -> tuple[ParticleField, ...]:
        dim = settings["simulation"]["dimension"]
        # w = j - v_m of the last step: the divergence solve at the start of a step projects
        # v_m + w before this step's drift is known
        return (*super().scene_fields(settings),
                ParticleField("volume_drift", components=dim, frame=False))

    def accelerate(self, sim: Simulation) -> None:
        """Drift velocities (Ren et al. 2014, eq. 9), the volume drift w and the corrected drift
        u_jk, the diffusion tensor's acceleration and D alpha_k / Dt = -div(alpha_k u_jk)."""
        s = sim.state
        stress = self._drift_pass(sim)
        n, phases, dim = s.count, s.volume_fraction.shape[1], s.dim
        # u_mk = drift_k + J_k / alpha_k and sum_k J_k = 0 (within every group), so
        # w = sum_k alpha_k u_mk = sum_k alpha_k drift_k and u_jk = u_mk - w moves drift_k only
        self.phase_drift = sim.work_array("mixture_phase_drift", (n, phases, dim), s.dtype)
        volume_drift(s.volume_fraction, self.drift, s.dtype.type(self.epsilon),
                     self.correct_drift, s.volume_drift, self.phase_drift)
        # div j = 0: the fractions change by the drift fluxes alone (no -alpha_k div v term),
        # which the kernel's velocity argument of zeros leaves out
        still = sim.work_array("mixture_zero_velocity", (n, dim), s.dtype)
        still[:] = 0.0
        self._fraction_pass(sim, still, self.phase_drift, stress)

    def begin_projection(self, sim: Simulation) -> None:
        """v_m -> j = v_m + w for the DFSPH solve that follows."""
        if self.project_volume_velocity:
            sim.state.velocity += sim.state.volume_drift

    def end_projection(self, sim: Simulation) -> None:
        """j -> v_m = j - w after the solve: v_m keeps the solve's pressure impulse."""
        if self.project_volume_velocity:
            sim.state.velocity -= sim.state.volume_drift

    def time_step_limit(self, sim: Simulation) -> float:
        """Ren et al.'s limits (:meth:`Ren2014.time_step_limit`: dt <= 0.125 h^2 / D for the
        diffusion of the fractions, D = sigma plus tau p in a group of miscible phases, and the
        drift's CFL condition) with a reference pressure instead of max p, and the CFL
        condition of the particles' extra motion, dt <= 0.4 d / max |w|.

        DFSPH's pressure carries the impulses that remove the solve's residual density error
        e, about e / dt^2: with max p in D, a shorter step raised p, which shortened the step
        further (a miscible pair in a 0.2 m tank went from 2 ms to 6 us in five steps and blew
        up, measured). The reference is the hydrostatic and dynamic pressure
        p_ref = rho_max (|g| H + max |v|^2 / 2), H the fluid's extent along gravity.
        """
        s = sim.state
        limit = float("inf")
        if not s.count and sim.parallel is None:
            return limit
        density, _, _, miscible = self.phases(sim)
        spread = 0.0  # the fractions diffuse within groups of miscible phases only
        if miscible.any():
            # the extent and largest speed of the whole fluid (under MPI, over every process)
            n = sim.owned_count
            g = float(np.linalg.norm(sim.gravity))
            height = 0.0
            if g > 0.0:
                # column by column, not a BLAS product: its rounding depends on the row count,
                # which differs between MPI pieces and one process
                unit = sim.gravity.astype(np.float64) / g
                depth = np.zeros(n)
                for k in range(sim.dim):
                    depth += s.position[:n, k].astype(np.float64) * unit[k]
                height = (sim.global_max(float(depth.max()) if n else -np.inf)
                          - sim.global_min(float(depth.min()) if n else np.inf))
            v = s.velocity[:n].astype(np.float64)
            dynamic = 0.5 * sim.global_max(float(np.max(np.sum(v * v, axis=1))) if n else 0.0)
            spread = self.diffusion + self.slip * float(np.max(density)) * (g * height + dynamic)
        if spread > 0.0:
            limit = 0.125 * sim.smoothing_length**2 / spread
        for velocity in (self.drift, getattr(self, "phase_drift", None), s.volume_drift):
            if velocity is None or not velocity.size:
                continue
            squares = np.sum(velocity.astype(np.float64) ** 2, axis=-1)
            fastest = float(np.sqrt(np.max(squares)))
            if fastest > 0.0:
                limit = min(limit, sim.cfl_factor * 0.4 * sim.particle_diameter / fastest)
        return min(limit, self.solid_time_step_limit(sim))

    def correct_positions(self, sim: Simulation, dt: float) -> None:
        """The particles move with j: x += dt w here (x += dt v_m follows); the fractions
        advance with the step's dt (:meth:`Ren2014.correct_positions`)."""
        s = sim.state
        s.position += s.dtype.type(dt) * s.volume_drift
        super().correct_positions(sim, dt)
