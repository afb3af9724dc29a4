"""Silence PyBullet's C-level chatter ("pybullet build time", "argv[0]=", b3Warning).

PyBullet prints from C straight to file descriptors 1 and 2, which Python's
``contextlib.redirect_stdout`` cannot catch; this swaps the descriptors themselves.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_fds():
    """Send fds 1 and 2 to /dev/null for the duration (no-op if they cannot be swapped)."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
