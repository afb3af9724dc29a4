"""PyBullet clients for the plants of this process: a small pool of emptied DIRECT
clients (a new plant takes one instead of connecting again), and ``p5 --gui``'s switch
to PyBullet's window (the same physics and the camera's same TinyRenderer, so the
numbers are DIRECT mode's)."""

from __future__ import annotations

import atexit
import contextlib

from ._quiet import quiet_fds
from ..lazy import lazy_module

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)
bullet_client = lazy_module("pybullet_utils.bullet_client", __name__, "bullet_client", quiet_fds)

#: Emptied PyBullet clients kept for the next plants of this process (at most ``_MAX_FREE``).
_FREE_CLIENTS: list = []
_MAX_FREE = 4


@atexit.register
def _disconnect_pool() -> None:
    """At exit, before modules are torn down: a client still connected then would be
    closed by its ``__del__`` after PyBullet's helper module has lost its globals."""
    while _FREE_CLIENTS:
        bc = _FREE_CLIENTS.pop()
        if bc.isConnected():
            bc.disconnect()


#: ``p5 --gui``'s window while a command runs inside ``gui_window()``: asked for, and the one open.
#: PyBullet opens one GUI connection per process, so the window is this process's
#: resource; only ``gui_window`` opens and closes the scope.
_GUI = {"wanted": False, "client": None}


class GuiError(RuntimeError):
    """The simulator's window cannot be opened here (one line: why)."""


@contextlib.contextmanager
def gui_window():
    """``p5 --gui``: inside this block the first new plant's PyBullet client is the GUI
    window (the same physics and the camera's same TinyRenderer, so the numbers are DIRECT
    mode's) and every trial runs in this process; the window closes when the block ends."""
    _GUI["wanted"] = True
    try:
        yield
    finally:
        bc, _GUI["client"], _GUI["wanted"] = _GUI["client"], None, False
        if bc is not None and bc in _FREE_CLIENTS:
            _FREE_CLIENTS.remove(bc)
        if bc is not None and bc.isConnected():
            bc.disconnect()


def gui_on() -> bool:
    """Whether this process runs inside ``gui_window()``."""
    return _GUI["wanted"]


def take_client() -> bullet_client.BulletClient:
    """A client for a new plant: a pooled one, the GUI window once when asked, else a new DIRECT one."""
    while _FREE_CLIENTS:
        bc = _FREE_CLIENTS.pop()
        if bc.isConnected():
            return bc
        # its server went away: drop it, and forget its id, which PyBullet hands to the next
        # connection (the wrapper's __del__ would otherwise disconnect that one)
        bc._client = -1
    if _GUI["wanted"] and _GUI["client"] is None:
        try:
            bc = bullet_client.BulletClient(connection_mode=pb.GUI)
        except Exception as exc:  # no GL context, no window system
            raise GuiError(f"--gui could not open PyBullet's window ({exc}); run without --gui") from None
        _GUI["client"] = bc
        return bc
    with quiet_fds():
        return bullet_client.BulletClient(connection_mode=pb.DIRECT)


def give_client(bc: bullet_client.BulletClient) -> None:
    """Back to the pool, emptied (or disconnected when the pool is full)."""
    if len(_FREE_CLIENTS) < _MAX_FREE:
        bc.resetSimulation()
        _FREE_CLIENTS.append(bc)
    else:
        bc.disconnect()
