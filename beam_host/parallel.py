"""Independent jobs: serially, over a local process pool, or over a Dask cluster.

:class:`Jobs` maps a top-level function over argument tuples and returns the
results in the order of the jobs, so a parallel run gives exactly the serial
result. On a Dask cluster the damper FMU travels to the workers as bytes
(:class:`damper_fmu.fmu_file.FmuBlob`), not as a path, and each worker writes
it once to its own temporary folder. Workers compute and return arrays; the
caller writes every file.
"""

from __future__ import annotations

import os

from damper_fmu.closing import Closing
from damper_fmu.fmu_file import FmuBlob, locate_fmu

__all__ = ["Jobs", "default_workers"]


def _run(fn, job):
    """fn(*job) with one BLAS thread, as on a Dask worker (its nanny sets
    OPENBLAS_NUM_THREADS=1): summation order, hence every digit, is then the
    same wherever a job runs."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return fn(*job)


class Jobs(Closing):
    """Where independent jobs run.

    Parameters
    ----------
    workers : int
        Local processes; 1 runs the jobs in this process.
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``);
        it takes precedence over ``workers``.
    """

    def __init__(self, workers: int = 1, scheduler: str | None = None):
        if workers < 1:
            raise ValueError(f"workers = {workers!r}: must be >= 1")
        self.workers = workers
        self.scheduler = scheduler
        self._client = None

    def fmu(self, path):
        """What to give the jobs for the FMU: a path locally, bytes on a cluster.

        The FMU is found here, once (never built: the command line does it
        first, :func:`damper_fmu.fmu_file.ensure_fmu`).
        """
        if isinstance(path, FmuBlob):
            return path
        resolved = locate_fmu(path)
        return resolved if self.scheduler is None else FmuBlob.from_path(resolved)

    def map(self, fn, jobs: list, progress=None, sizes=None) -> list:
        """[fn(*job) for job in jobs], wherever they run, in order.

        ``progress.update(sizes[i])`` (default 1) is called as job i finishes.
        """
        jobs = list(jobs)
        sizes = [1] * len(jobs) if sizes is None else list(sizes)
        if self.scheduler is not None:
            return self._dask_map(fn, jobs, progress, sizes)
        if self.workers == 1 or len(jobs) <= 1:
            results = []
            for job, size in zip(jobs, sizes):
                results.append(_run(fn, job))
                if progress is not None:
                    progress.update(size)
            return results
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(self.workers, len(jobs))) as pool:
            futures = [pool.submit(_run, fn, job) for job in jobs]
            results = []
            for future, size in zip(futures, sizes):
                results.append(future.result())
                if progress is not None:
                    progress.update(size)
            return results

    def _dask_map(self, fn, jobs, progress, sizes):
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise RuntimeError("--scheduler needs dask.distributed "
                               "(pip install 'dask[distributed]')") from None
        if self._client is None:
            self._client = Client(self.scheduler)
        futures = [self._client.submit(_run, fn, job, pure=False) for job in jobs]
        if progress is not None:
            size = {future.key: n for future, n in zip(futures, sizes)}
            for future in as_completed(futures):
                progress.update(size[future.key])
        return self._client.gather(futures)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None


def default_workers(jobs: int) -> int:
    """One process per core, no more than there are jobs."""
    return max(1, min(os.cpu_count() or 1, jobs))
