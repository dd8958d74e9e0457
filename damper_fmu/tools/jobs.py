"""The one job runner of both packages: independent calls run serially, over
local processes or on a Dask cluster, each result handed back as it finishes.

The DEM (:mod:`damper_fmu.dem.table`) records each point as it ends;
:meth:`beam_host.runtime.Runtime.map` puts the results back in order. Either
way the results equal the serial run's: each call is a pure function of its
arguments (the FMU travels to the workers as bytes).
"""

from __future__ import annotations

__all__ = ["as_completed", "connect", "at_exit"]


def connect(scheduler: str, timeout: float | None = None):
    """An open dask.distributed client of the scheduler at ``scheduler`` (a caller
    that maps many times keeps one), waiting at most ``timeout`` [s] for it (None:
    Dask's default); RuntimeError naming the extra if Dask is not installed."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise RuntimeError("--scheduler needs dask.distributed "
                           "(pip install 'dask[distributed]')") from None
    return Client(scheduler) if timeout is None else Client(scheduler, timeout=timeout)


def at_exit(fn) -> None:
    """Call ``fn()`` at the end of this process: the main one (atexit) and a
    process pool's worker, which ends by os._exit (atexit would not run there;
    multiprocessing's finalizers do)."""
    import atexit
    import multiprocessing.util

    atexit.register(fn)
    multiprocessing.util.Finalize(None, fn, exitpriority=10)


def as_completed(fn, arglists: list, workers: int = 1, scheduler: str | None = None,
                 client=None):
    """Yield ``(i, fn(*arglists[i]))`` as each call finishes.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled to the workers).
    arglists : list of tuple
        One argument tuple per call.
    workers : int
        Local processes [-]; 1 (or a single call): serially, in order.
    scheduler : str, optional
        A dask.distributed scheduler's address: the calls run there (a client is
        opened for them and closed after).
    client : dask.distributed.Client, optional
        An open client to use instead (kept open).
    """
    arglists = list(arglists)
    if client is not None or scheduler is not None:
        from dask.distributed import as_completed as finished

        own = client is None
        client = client if client is not None else connect(scheduler, timeout=10)
        try:
            futures = {client.submit(fn, *args, pure=False): i
                       for i, args in enumerate(arglists)}
            for future in finished(futures):
                yield futures[future], future.result()
        finally:
            if own:
                client.close()
        return
    if workers <= 1 or len(arglists) <= 1:
        for i, args in enumerate(arglists):
            yield i, fn(*args)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed as finished

    with ProcessPoolExecutor(max_workers=min(workers, len(arglists))) as pool:
        futures = {pool.submit(fn, *args): i for i, args in enumerate(arglists)}
        for future in finished(futures):
            yield futures[future], future.result()
