"""Dask distributed: the same trial functions on a cluster (``--scheduler tcp://HOST:PORT``).

Start a cluster with ``dask scheduler`` on one machine and ``dask worker
tcp://HOST:8786 --nthreads 1`` on each (one thread per worker process: a PyBullet
client lives in the process that made it).  Every worker needs this package installed
(``pip install '.[dask]'``; the default plant and settings ship inside it).
"""

from __future__ import annotations

_CLIENTS: dict[str, object] = {}


class SchedulerError(RuntimeError):
    """No Dask scheduler answers at the address given."""


def _refused(address: str, timeout_s: float) -> bool:
    """Whether a TCP connection to ``tcp://HOST:PORT`` is refused outright (nothing listens
    there): the Client would retry it for its whole timeout."""
    import socket

    host, _, port = address.removeprefix("tcp://").rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            return False
    except ConnectionRefusedError:
        return True
    except (OSError, ValueError):  # unreachable, slow or unparsable: the Client's own timeout decides
        return False


def client_for(address: str, timeout_s: float = 10.0):
    """A ``distributed.Client`` for ``address`` (one per address per process)."""
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError("--scheduler needs dask.distributed: pip install -e '.[dask]'") from None
    if address not in _CLIENTS:
        if _refused(address, timeout_s):
            raise SchedulerError(f"no Dask scheduler answers at {address} (ConnectionRefusedError); "
                                 f"start one with `dask scheduler` or drop --scheduler")
        try:
            _CLIENTS[address] = Client(address, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerError(f"no Dask scheduler answers at {address} ({exc.__class__.__name__}); "
                                 f"start one with `dask scheduler` or drop --scheduler") from None
    return _CLIENTS[address]
