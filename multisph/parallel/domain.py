"""One scene on P MPI processes whose particles equal those of one process.

Each process owns the particles of a run of whole grid cells in Morton order
(:mod:`multisph.parallel.decomposition`) and holds, after them, ghost copies of the particles
within one cell (one support radius) of its piece. The simulation runs unchanged on owned +
ghost particles, the ghosts with empty neighbour rows (a pass over pairs skips them); the
domain

- before every step (:meth:`Domain.distribute`, from ``Simulation.prepare``): drops the
  ghosts, moves the particles whose cell another process owns to it (migration), re-cuts the
  pieces when the largest holds more than :data:`REBALANCE` above the mean, and rebuilds the
  ghosts from their owners' current values (every state array);
- after every pass that writes what a later pass reads from neighbours, brings the ghosts'
  values from their owners (:meth:`Domain.refresh`, called through
  ``Simulation.halo_refresh``): the densities and weights after the density pass, the
  velocities after v += dt a and after every warm start and solver iteration, the stiffness of
  every iteration before it is applied, Akinci's normals before the force that reads them;
- reduces the global figures over the owned particles only: the time step (a minimum), the
  largest speed (a maximum), the solvers' mean errors (a sum), the removed particles, the
  phases' extreme rest densities and viscosities of the step limits;
- gathers the owned particles to process 0 in the order of one process for frames, logs and
  checkpoints (:meth:`Domain.gather`), so that every output is the one a single process
  writes and a run resumes on any number of processes.

Equal results need every particle to meet its neighbours in the order of one process: a
particle's sums run over the grid's cells in a fixed order and, within a cell, in memory order.
Every cell lies on one process, and each process keeps its particles in the memory order of
one process by a key: the rank of the particle in one process's arrays, renewed where one
process sorts its arrays by cell (``[simulation] sort_interval``) as cell * 2^20 + the rank
within the cell, and carried along when a particle migrates. Ghosts follow their owner's
order, so a cell's particles appear in the same order on every process that holds them.
The solvers' mean errors and the conjugate gradients' dot products are exact sums
(:mod:`multisph.parallel.reduction`), the same bits for any split over processes.
"""

from __future__ import annotations

import os
import sys
import time as _time
from typing import TYPE_CHECKING

import numpy as np

from multisph.neighbors import build_cells
from multisph.parallel.decomposition import (
    HALO_CELLS,
    cell_coordinates,
    equal_cuts,
    halo_targets,
    morton_keys,
    owners,
)
from multisph.parallel.reduction import accumulate, bins_value, new_bins
from multisph.state import ParticleState

if TYPE_CHECKING:
    from multisph.simulation import Simulation

REBALANCE = 0.10
"""Re-cut when the largest piece holds this fraction more particles than the mean."""
KEY_SHIFT = 20
"""The key of a particle after a sort: cell << KEY_SHIFT | its rank within the cell."""
_KEY = "__key"
EMITTED_KEY = np.int64(1) << np.int64(62)
"""Added to the ids of emitted particles for their keys: above every key of a sort
(cell << KEY_SHIFT | rank, below 2^60), in the order of their ids until the next sort."""

_LAUNCHER_SIZE = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS")


def launched_by_mpi() -> bool:
    """Whether this process was started by an MPI launcher (mpiexec, mpirun, srun)."""
    return any(name in os.environ for name in _LAUNCHER_SIZE) or "PMIX_RANK" in os.environ


def is_root() -> bool:
    """False on the MPI processes other than process 0 (which print nothing)."""
    for name in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK"):
        if name in os.environ:
            return os.environ[name] == "0"
    return True


def abort(code: int) -> None:
    """End every process of the run with ``code`` (an error on one process would leave the
    others waiting for it); nothing without MPI."""
    if code and launched_by_mpi():
        from mpi4py import MPI

        if MPI.COMM_WORLD.Get_size() > 1:
            sys.stdout.flush()
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(code)


def world():
    """MPI's world communicator when launched by mpiexec, else None. Raises ImportError with
    the install command where mpi4py is missing."""
    if not launched_by_mpi():
        return None
    try:
        from mpi4py import MPI
    except ImportError:
        raise ImportError("this run was started by an MPI launcher, but mpi4py is not "
                          "installed: pip install 'multisph[mpi]'") from None
    return MPI.COMM_WORLD


# ---------------------------------------------------------------------------- support
UNSUPPORTED = (
    # (what, test on the simulation, the scene key that selects it)
    ("Adami's wall pressure", lambda sim: sim.scene.settings["boundary_handling"]["pressure"]
     == "adami2012", "[boundary_handling] pressure"),
    ("elastic solids", lambda sim: sim.elastic is not None, "[[materials]] elastic"),
)


def unsupported(sim: Simulation) -> list[str]:
    """What of the scene does not run on several processes yet (empty: everything does)."""
    return [f"{what} ({key})" for what, test, key in UNSUPPORTED if test(sim)]


# ------------------------------------------------------------------------- the domain
class Domain:
    """The piece of one process and its exchanges (module docstring)."""

    def __init__(self, comm) -> None:
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.depth = HALO_CELLS  # the halo's depth in cells
        self.owned = 0  # rows 0..owned-1 are this process's particles, the ghosts follow
        self.key = np.zeros(0, dtype=np.int64)
        self.cuts: np.ndarray | None = None
        self._sends: list[np.ndarray] = []  # per process: owned rows it holds as ghosts
        self._ghost_rows: list[tuple[int, int]] = []  # per process: its ghosts' rows here
        self.recuts = 0
        self.imbalance = 0.0  # the largest piece over the mean, minus 1, in the last step
        self.ghosts = 0
        self.exchange_time = 0.0  # wall seconds in messages and their packing
        self.migrated = 0  # particles this process handed to another
        self._halo_cache = None  # (cut, cells, their halo_targets rows)

    def pin_threads(self) -> None:
        """Share this machine's cores among its processes: each gets cores / (processes on
        the machine) Numba threads (at least one), unless NUMBA_NUM_THREADS says otherwise."""
        if "NUMBA_NUM_THREADS" in os.environ:
            return
        import numba
        from mpi4py import MPI

        local = self.comm.Split_type(MPI.COMM_TYPE_SHARED)
        share = max(1, (os.cpu_count() or 1) // local.Get_size())
        local.Free()
        numba.set_num_threads(min(share, numba.config.NUMBA_NUM_THREADS))

    # ---------------------------------------------------------------- reductions
    def max(self, value: float) -> float:
        from mpi4py import MPI
        return self._reduce(value, MPI.MAX)

    def min(self, value: float) -> float:
        from mpi4py import MPI
        return self._reduce(value, MPI.MIN)

    def sum(self, value):
        from mpi4py import MPI
        return self._reduce(value, MPI.SUM)

    def _reduce(self, value, op):
        start = _time.perf_counter()
        out = self.comm.allreduce(value, op=op)
        self.exchange_time += _time.perf_counter() - start
        return out

    def exact_sum(self, values: np.ndarray) -> float:
        """The correctly rounded sum of ``values`` over every process, the same for any
        split of the terms (:mod:`multisph.parallel.reduction`)."""
        from mpi4py import MPI

        start = _time.perf_counter()
        bins = new_bins()
        bad = accumulate(np.ascontiguousarray(values, dtype=np.float64).ravel(), bins)
        total = np.empty_like(bins)
        self.comm.Allreduce(bins, total, op=MPI.SUM)
        bad = self.comm.allreduce(bad, op=MPI.SUM)
        self.exchange_time += _time.perf_counter() - start
        return bins_value(total, bad)

    def exact_sums(self, columns: np.ndarray) -> np.ndarray:
        """:meth:`exact_sum` of every column of ``columns`` (n, c), in one reduction."""
        from mpi4py import MPI

        start = _time.perf_counter()
        count = columns.shape[1]
        bins = np.zeros((count, *new_bins().shape), dtype=np.int64)
        bad = np.zeros(count, dtype=np.int64)
        for c in range(count):
            bad[c] = accumulate(np.ascontiguousarray(columns[:, c], dtype=np.float64), bins[c])
        total, bad_total = np.empty_like(bins), np.empty_like(bad)
        self.comm.Allreduce(bins, total, op=MPI.SUM)
        self.comm.Allreduce(bad, bad_total, op=MPI.SUM)
        self.exchange_time += _time.perf_counter() - start
        return np.array([bins_value(total[c], int(bad_total[c])) for c in range(count)])

    def total_count(self) -> int:
        return int(self.sum(self.owned))

    # -------------------------------------------------------------------- pieces
    def _cells(self, sim: Simulation, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Grid cells and their Morton keys of the first ``count`` particles."""
        cells = build_cells(sim.state.position[:count], sim.grid)[0]
        return cells, morton_keys(cell_coordinates(cells, sim.grid))

    def adopt(self, sim: Simulation) -> None:
        """Keep this process's piece of a state that every process holds whole (the start,
        a checkpoint): the keys are its order, the pieces are cut anew."""
        s = sim.state
        self.key = np.arange(s.count, dtype=np.int64)
        _, mk = self._cells(sim, s.count)
        self._cut(*np.unique(mk, return_counts=True))
        mine = np.flatnonzero(owners(mk, self.cuts) == self.rank)
        s.take(mine)
        self.key = self.key[mine]
        self.owned = s.count
        self._sends, self._ghost_rows = [], []
        sim.state_changed()

    def _recut(self, mk: np.ndarray) -> None:
        unique, counts = np.unique(mk, return_counts=True)
        every = self._allgather((unique, counts))
        keys = np.concatenate([k for k, _ in every])
        counts = np.concatenate([c for _, c in every])
        unique, inverse = np.unique(keys, return_inverse=True)
        self._cut(unique, np.bincount(inverse, weights=counts).astype(np.int64))

    def _cut(self, cells: np.ndarray, counts: np.ndarray) -> None:
        """Equal-count cuts of the Morton keys ``cells`` holding ``counts`` particles."""
        self.cuts = equal_cuts(cells, counts, self.size)
        self.recuts += 1

    def gather_ids(self, ids: np.ndarray) -> np.ndarray:
        """The ids of every process, sorted (an emitter's reusable particles)."""
        return np.sort(np.concatenate(self._allgather(np.asarray(ids, dtype=np.int64))),
                       kind="stable")

    def append_new(self, sim: Simulation, new: ParticleState) -> None:
        """Of new particles that every process made alike (an emitter's rows), keep those
        whose cell this piece owns, after the owned ones (the ghosts are dropped here): their
        keys follow every key so far in the order of their ids, as one process appends
        them."""
        cells = build_cells(new.position, sim.grid)[0]
        mine = np.flatnonzero(owners(morton_keys(cell_coordinates(cells, sim.grid)),
                                     self.cuts) == self.rank)
        new.take(mine)
        sim.state.append(new)
        self.key = np.concatenate([self.key, EMITTED_KEY + new.particle_id])
        self.owned = sim.state.count

    def drop_ghosts(self, sim: Simulation) -> None:
        if sim.state.count > self.owned:
            sim.state.take(np.arange(self.owned))
        self._ghost_rows = []

    def distribute(self, sim: Simulation, sort: bool):
        """Before a step's neighbour search: migration, re-cut, the sort's new keys
        (``sort``: one process sorts its arrays now), the ghosts. Returns how the owned rows
        moved since the last step, for the neighbour lists' row sizes: None (particles came or
        went), True (unchanged) or the permutation of the sort."""
        self.drop_ghosts(sim)
        if self.size == 1:  # one piece: no migration, no ghosts
            return self._sort(sim, self._cells(sim, self.owned)[0])[0] if sort else True
        _, mk = self._cells(sim, self.owned)
        piece = owners(mk, self.cuts)
        self.imbalance = self._imbalance(piece)
        if self.imbalance > REBALANCE:
            self._recut(mk)
            piece = owners(mk, self.cuts)
            self.imbalance = self._imbalance(piece)
        moved = self._migrate(sim, piece)
        kept = None if moved else True
        cells, _ = self._cells(sim, self.owned)  # of the piece after the migration
        if sort:
            order, cells = self._sort(sim, cells)
            kept = None if moved else order
        self._build_ghosts(sim, cells)
        return kept

    def _imbalance(self, piece: np.ndarray) -> float:
        """The largest piece's particles over the mean, minus 1, for the pieces ``piece``
        of this process's particles (over every process)."""
        sizes = np.asarray(self.sum(np.bincount(piece, minlength=self.size)))
        return float(sizes.max() / max(sizes.mean(), 1e-300) - 1.0)

    def _sort(self, sim: Simulation, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The owned rows (in ``cells``) by cell, in one process's order within a cell, and
        their new keys (cell << KEY_SHIFT | rank within the cell); returns the permutation
        and the sorted cells."""
        order = np.lexsort((self.key, cells))
        sim.state.take(order)
        cells = cells[order]
        first = np.searchsorted(cells, cells, side="left")
        within = np.arange(cells.size) - first
        if within.size and within.max() >= (1 << KEY_SHIFT):
            raise RuntimeError("more than 2^20 particles in one grid cell")
        self.key = (cells << KEY_SHIFT) | within
        return order, cells

    def _migrate(self, sim: Simulation, piece: np.ndarray) -> bool:
        """Hand the rows of other pieces to their owners; whether any row came or went."""
        s = sim.state
        outgoing = [None if p == self.rank else self._pack(s, np.flatnonzero(piece == p))
                    for p in range(self.size)]
        incoming = self._alltoall(outgoing)
        stay = np.flatnonzero(piece == self.rank)
        self.migrated += piece.size - stay.size
        s.take(stay)
        self.key = self.key[stay]
        arrived = [part for part in incoming if part is not None and part[_KEY].size]
        if arrived:
            for part in arrived:
                self._append(s, part)
            order = np.argsort(self.key, kind="stable")
            s.take(order)
            self.key = self.key[order]
        self.owned = s.count
        return bool(arrived) or stay.size != piece.size

    def _build_ghosts(self, sim: Simulation, cells: np.ndarray) -> None:
        """Ghost copies of the owned particles (in grid ``cells``) that other pieces' halos
        hold, and this piece's ghosts from theirs, after the owned rows."""
        s = sim.state
        unique, inverse = np.unique(cells, return_inverse=True)
        need = self._halo_rows(unique, sim.grid)[inverse]
        self._sends = [np.flatnonzero(need[:, p]) for p in range(self.size)]
        outgoing = [self._pack(s, rows) if rows.size else None for rows in self._sends]
        incoming = self._alltoall(outgoing)
        self._ghost_rows = []
        for part in incoming:
            begin = s.count
            if part is not None:
                self._append(s, part, with_key=False)
            self._ghost_rows.append((begin, s.count))
        self.ghosts = s.count - self.owned

    def _halo_rows(self, cells: np.ndarray, grid) -> np.ndarray:
        """:func:`halo_targets` of the sorted unique ``cells``, from a cache of the cells met
        since the last cut (the pieces' cells change little from step to step)."""
        key = (self.cuts.tobytes(), self.depth)
        if self._halo_cache is None or self._halo_cache[0] != key \
                or self._halo_cache[1].size > 4 * max(cells.size, 1):
            self._halo_cache = (key, np.zeros(0, dtype=np.int64),
                                np.zeros((0, self.size), dtype=bool))
        _, known, rows = self._halo_cache
        at = np.minimum(np.searchsorted(known, cells), max(known.size - 1, 0))
        hit = (known.size > 0) & (known[at] == cells) if known.size else \
            np.zeros(cells.size, dtype=bool)
        if not hit.all():
            new = cells[~hit]
            known = np.concatenate([known, new])
            rows = np.concatenate([rows, halo_targets(new, grid, self.cuts, self.rank,
                                                      self.depth)])
            order = np.argsort(known, kind="stable")
            known, rows = known[order], rows[order]
            self._halo_cache = (key, known, rows)
            at = np.searchsorted(known, cells)
        return rows[at]

    def refresh(self, *arrays: np.ndarray) -> None:
        """The ghosts' rows of ``arrays`` (per-particle arrays of the current layout) from
        their owners: non-blocking point-to-point messages of contiguous buffers between the
        pieces that share a halo, received straight into the ghosts' rows."""
        if self.size == 1:
            return
        start = _time.perf_counter()
        requests, buffers = [], []
        for tag, a in enumerate(arrays):
            for source, (begin, end) in enumerate(self._ghost_rows):
                if end > begin:
                    requests.append(self.comm.Irecv(a[begin:end], source=source, tag=tag))
        for tag, a in enumerate(arrays):
            for target, rows in enumerate(self._sends):
                if rows.size:
                    buffer = np.ascontiguousarray(a[rows])
                    buffers.append(buffer)  # alive until the sends complete
                    requests.append(self.comm.Isend(buffer, dest=target, tag=tag))
        from mpi4py import MPI

        MPI.Request.Waitall(requests)
        self.exchange_time += _time.perf_counter() - start

    def refresh_fields(self, sim: Simulation) -> None:
        """The solver fields of the formulation (the densities, the neighbours' weights and
        scales) on the ghosts from their owners, after every density computation."""
        seen, arrays = set(), []
        for values in (*sim.fields[:4], sim.state.density):
            if (isinstance(values, np.ndarray) and values.shape[:1] == (sim.state.count,)
                    and values.flags.writeable and id(values) not in seen):
                seen.add(id(values))
                arrays.append(values)
        self.refresh(*arrays)

    # ------------------------------------------------------------------- outputs
    def gather(self, sim: Simulation) -> ParticleState | None:
        """The owned particles of every process on process 0, in one process's order (None
        elsewhere)."""
        start = _time.perf_counter()
        parts = self.comm.gather(self._pack(sim.state, np.arange(self.owned)), root=0)
        self.exchange_time += _time.perf_counter() - start
        if self.rank != 0:
            return None
        whole = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
        order = np.argsort(whole.pop(_KEY), kind="stable")
        state = self._state({name: values[order] for name, values in whole.items()},
                            sim.state)
        return state

    def broadcast(self, value):
        return self.comm.bcast(value, root=0)

    # ------------------------------------------------------------------ messages
    def _pack(self, s: ParticleState, rows: np.ndarray) -> dict[str, np.ndarray]:
        part = {name: getattr(s, name)[rows] for name in s.own_fields()}
        part.update((name, values[rows]) for name, values in s.extra.items())
        part[_KEY] = self.key[rows]
        return part

    @staticmethod
    def _state(part: dict[str, np.ndarray], like: ParticleState) -> ParticleState:
        own = {name: part[name] for name in like.own_fields()}
        return ParticleState(**own, extra={name: part[name] for name in like.extra},
                             field_specs=like.field_specs)

    def _append(self, s: ParticleState, part: dict, with_key: bool = True) -> None:
        s.append(self._state(part, s))
        if with_key:
            self.key = np.concatenate([self.key, part[_KEY]])

    def _alltoall(self, outgoing: list):
        start = _time.perf_counter()
        incoming = self.comm.alltoall(outgoing)
        self.exchange_time += _time.perf_counter() - start
        return incoming

    def _allgather(self, value):
        start = _time.perf_counter()
        out = self.comm.allgather(value)
        self.exchange_time += _time.perf_counter() - start
        return out
