"""A Dask cluster for the tools' parallel runs: refused in one line, before any work,
when nobody answers at its address (the commands then exit with status 3)."""

from __future__ import annotations

__all__ = ["ClusterUnreachable", "check_scheduler"]


class ClusterUnreachable(RuntimeError):
    """No ``dask.distributed`` scheduler answers at the address given."""


def check_scheduler(address: str, timeout: float = 10.0) -> None:
    """Connect to the scheduler at ``address`` and leave; ClusterUnreachable (one line,
    naming the address and why) if that fails within ``timeout`` [s]."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ClusterUnreachable(f"--scheduler {address}: needs dask.distributed (pip install "
                                 "'dask[distributed]')") from None
    try:
        Client(address, timeout=timeout).close()
    except (OSError, TimeoutError, ValueError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ClusterUnreachable(f"--scheduler {address}: no Dask scheduler answers there "
                                 f"({reason[:160]})") from None
