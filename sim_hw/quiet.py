"""pybullet's C-level banners kept off the terminal.

pybullet prints ``pybullet build time: …`` (to stderr) when it is imported and ``argv[0]=``
(to stdout) for every ``DIRECT`` connection, from C, straight to file descriptors 2 and 1:
Python's ``sys.stdout``/``sys.stderr`` never see them. :func:`c_output_silenced` points both
descriptors at ``/dev/null`` for the duration (flushing C's stdio buffers before it gives
them back, else a buffered line would still be written to a pipe later). Python exceptions
raised inside are not affected: they are printed after the block.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["c_output_silenced"]

_LIBC = ctypes.CDLL(None)


@contextmanager
def c_output_silenced() -> Iterator[None]:
    """Discard what C code writes to file descriptors 1 and 2 inside the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _LIBC.fflush(None)
        for fd, copy in zip((1, 2), saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
