"""Output and restart I/O: VTK particle files, ParaView time series, checkpoints."""

from .checkpoint import checkpoint_name, latest_checkpoint, load_checkpoint, save_checkpoint
from .vtk import PvdIndex, read_vtp, write_vtp

__all__ = [
    "PvdIndex",
    "checkpoint_name",
    "latest_checkpoint",
    "load_checkpoint",
    "read_vtp",
    "save_checkpoint",
    "write_vtp",
]
