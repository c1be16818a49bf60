"""Self-describing output, checkpoints and readers."""

from .atomic import atomic_write
from .checkpoint import load_checkpoint, save_checkpoint
from .timeseries import TimeSeries, open_statistics

__all__ = ["atomic_write", "load_checkpoint", "save_checkpoint", "TimeSeries", "open_statistics"]
