"""Silence PyBullet's C-level stdout chatter (URDF_MERGE_FIXED_LINKS prints every link it merges)."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys

_LIBC = ctypes.CDLL(None)


def _flush_c_stdout() -> None:
    try:
        _LIBC.fflush(None)
    except Exception:  # pragma: no cover - no libc symbol
        pass


@contextlib.contextmanager
def quiet_stdout():
    """Redirect file descriptor 1 to /dev/null for the duration of the block."""
    fd = 1  # the C library writes to file descriptor 1 whatever sys.stdout is
    try:
        sys.stdout.flush()
    except (AttributeError, OSError, ValueError):
        pass
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
            _flush_c_stdout()
    finally:
        os.dup2(saved, fd)
        os.close(saved)
