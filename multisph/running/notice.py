"""A line on stderr when the first steps of a run take long: Numba compiles the kernels of a
new configuration (precision, dimension, models) on first use, which takes up to a minute and
otherwise passes without a word; later runs load them from Numba's on-disk cache."""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager

NOTICE_AFTER_S = 3.0
COMPILING = ("compiling the numerical kernels for this configuration (once, up to a minute; "
             "later runs load them from the cache)")


def note(message: str) -> None:
    """An informational line on stderr, ``multisph: note: ...`` (beside warnings and errors)."""
    from tqdm import tqdm

    tqdm.write(f"multisph: note: {message}", file=sys.stderr)


@contextmanager
def notice_if_slow(message: str = COMPILING, after: float = NOTICE_AFTER_S):
    """Print ``message`` as a note if the block is still running after ``after`` seconds."""
    timer = threading.Timer(after, note, args=(message,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


__all__ = ["COMPILING", "note", "notice_if_slow"]
