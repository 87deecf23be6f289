"""Beyond one process: MPI domain decomposition (:mod:`multisph.parallel.domain`) along Morton
cuts of the neighbour grid (:mod:`multisph.parallel.decomposition`). Ensembles of independent
runs (sweeps, the validation cases) are in :mod:`multisph.ensembles`."""

from multisph.parallel.decomposition import HALO_CELLS
from multisph.parallel.domain import Domain, launched_by_mpi, unsupported, world

__all__ = ["HALO_CELLS", "Domain", "launched_by_mpi", "unsupported", "world"]
