"""The runtime: how a command has its dampers and runs its jobs, in one object.

Every experiment takes a :class:`Runtime` as its one handle on this (or opens
its own for one call, :func:`own`); the backend is the case's, the FMU the
runtime's. It holds

- the damper FMU, checked when given and otherwise found on first use (a library
  call never builds it: the command line does), unzipped once;
- per backend one bank of damper instances (:class:`beam_host.dampers.bank.SharedBank`),
  re-initialised with the parameters each use needs, and the damping curves of
  harmonic balance, kept (a bouncing bed's describing-function nodes are costly);
- the batch runner (:meth:`Runtime.map`): jobs serially here, over local
  processes or on a Dask cluster, the results in the jobs' order, so that a
  parallel run gives the serial one digit for digit (one BLAS thread per job).
  A job is ``fn(runtime, *args)``: run elsewhere, it gets its process's own
  runtime (:func:`worker_runtime`), opened once for all its jobs; on a cluster
  the FMU travels as bytes;
- progress bars (:meth:`Runtime.bar`), shown on a terminal or when asked.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from damper_fmu.tools.closing import Closing
from damper_fmu.tools.jobs import as_completed, at_exit, connect
from damper_fmu.importer.fmi import ExtractedFmu
from damper_fmu.packaging.fmu_file import FmuBlob, check_fmu, locate_fmu

from beam_host.dampers import BACKENDS, open_bank
from beam_host.dampers.bank import DamperError, SharedBank
from beam_host.solvers.harmonic import DampingCurve

__all__ = ["Runtime", "RuntimeSpec", "own", "worker_runtime", "default_workers"]


@dataclass(frozen=True)
class RuntimeSpec:
    """What a worker process needs to open its own runtime: the FMU (a path on this
    machine, or bytes for another), nothing else (workers run their jobs serially)."""

    fmu: object = None


class Runtime(Closing):
    """The dampers and jobs of one command.

    Parameters
    ----------
    fmu : path or FmuBlob, optional
        The damper FMU (default: the built one, found on first use). A given path
        is checked here (FmuError).
    workers : int
        Local processes for :meth:`map`; 1 runs the jobs here.
    scheduler : str, optional
        A ``dask.distributed`` scheduler's address; it takes precedence over
        ``workers``.
    progress : bool or None
        Show progress bars: always (True), never (False), or on a terminal (None).
    """

    def __init__(self, fmu=None, workers: int = 1, scheduler: str | None = None,
                 progress: bool | None = False):
        if workers < 1:
            raise ValueError(f"workers = {workers!r}: must be >= 1")
        self._fmu = fmu
        self._fmu_path = None if fmu is None or isinstance(fmu, FmuBlob) else check_fmu(fmu)
        self._extracted = None
        self.workers, self.scheduler, self.progress = workers, scheduler, progress
        self._shared, self._curves, self._client = {}, {}, None

    @property
    def parallel(self) -> bool:
        """Whether :meth:`map` runs its jobs elsewhere."""
        return self.scheduler is not None or self.workers > 1

    @property
    def fmu_path(self):
        """The damper FMU's path, found once (FmuError if there is none)."""
        if self._fmu_path is None:
            self._fmu_path = locate_fmu(self._fmu)
        return self._fmu_path

    def _open(self, backend: str):
        def opener(params, frequency):
            if backend == "inprocess":
                return open_bank(backend, params, frequency)
            if self._extracted is None:
                try:
                    self._extracted = ExtractedFmu(self.fmu_path, check=False)   # checked
                except Exception as err:            # FmuError: a bad FMU is the user's
                    raise DamperError(str(err)) from None
            return open_bank(backend, params, frequency, self._extracted)
        return opener

    def shared(self, case) -> SharedBank:
        """The shared bank of ``case``'s backend."""
        if case.backend not in BACKENDS:
            raise ValueError(f"backend = {case.backend!r}: one of {', '.join(BACKENDS)}")
        if case.backend not in self._shared:
            self._shared[case.backend] = SharedBank(self._open(case.backend))
        return self._shared[case.backend]

    def bank(self, case, frequency: float = 10.0, owner=None, params: tuple | None = None):
        """``case``'s dampers (or ``params``, one DamperParameters per hole) on the
        shared bank of its backend, every damper at its initial state with the
        ``frequency`` input at ``frequency`` [Hz]; ``owner`` records who uses them.
        Do not close it: the runtime does."""
        return self.shared(case).lease(params or case.dampers, frequency, owner)

    def damping_curve(self, case, discretization=None, bed_steps: int | None = None,
                      params: tuple | None = None) -> DampingCurve:
        """The damping curve of ``case``'s holes (or of ``params``) on the shared bank,
        kept for the next call with the same parameters and discretization. Do not
        close it: the runtime does."""
        params = tuple(params or case.dampers)
        disc = None if discretization is None else \
            (discretization.step, discretization.min_steps, discretization.rho_inf)
        key = (case.backend, params, disc, bed_steps)
        if key not in self._curves:
            self._curves[key] = DampingCurve(self.shared(case), params, discretization,
                                             bed_steps)
        return self._curves[key]

    def spec(self) -> RuntimeSpec:
        """What this runtime's jobs get elsewhere: the FMU's path here, its bytes on a
        cluster (None if the default FMU is not built: the in-process backend)."""
        try:
            path = self.fmu_path
        except Exception:                          # no FMU: only in-process jobs can run
            return RuntimeSpec(None)
        return RuntimeSpec(FmuBlob.from_path(path) if self.scheduler is not None else path)

    def map(self, fn, jobs: list, progress=None, sizes=None) -> list:
        """[fn(runtime, *job) for job in jobs], wherever they run, in order;
        ``progress.update(sizes[i])`` (default 1) as job i finishes."""
        jobs = list(jobs)
        sizes = [1] * len(jobs) if sizes is None else list(sizes)
        if not self.parallel or len(jobs) <= 1:
            results = []
            for job, size in zip(jobs, sizes):
                results.append(_one_thread(fn, self, job))
                if progress is not None:
                    progress.update(size)
            return results
        spec = self.spec()
        client = None
        if self.scheduler is not None:
            if self._client is None:
                self._client = connect(self.scheduler)
            client = self._client
        results = [None] * len(jobs)
        for i, result in as_completed(_in_worker, [(spec, fn, job) for job in jobs],
                                      self.workers, client=client):
            results[i] = result
            if progress is not None:
                progress.update(sizes[i])
        return results

    def bar(self, **kwargs):
        """A tqdm progress bar (``total``, ``desc``, ``unit``, ...), shown as the
        runtime's ``progress`` says."""
        from tqdm import tqdm

        show = sys.stderr.isatty() if self.progress is None else self.progress
        return tqdm(disable=not show, **kwargs)

    def close(self) -> None:
        """Free every instance, remove the unzipped FMU, close the cluster's client.
        Idempotent."""
        self._curves = {}
        for shared in self._shared.values():
            shared.close()
        self._shared = {}
        if self._extracted is not None:
            self._extracted.close()
            self._extracted = None
        if self._client is not None:
            self._client.close()
            self._client = None


def _one_thread(fn, runtime: Runtime, job):
    """fn(runtime, *job) with one BLAS thread, as on a Dask worker (its nanny sets
    OPENBLAS_NUM_THREADS=1): summation order, hence every digit, is then the
    same wherever a job runs."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return fn(runtime, *job)


_WORKER_RUNTIMES: dict = {}


def worker_runtime(spec: RuntimeSpec) -> Runtime:
    """This process's runtime for ``spec``, opened on first use and closed when the
    process ends: the jobs of a parallel run share it."""
    fmu = spec.fmu.path() if isinstance(spec.fmu, FmuBlob) else spec.fmu
    key = None if fmu is None else str(fmu)
    if key not in _WORKER_RUNTIMES:
        _WORKER_RUNTIMES[key] = Runtime(fmu)
    return _WORKER_RUNTIMES[key]


def _in_worker(spec: RuntimeSpec, fn, job):
    return _one_thread(fn, worker_runtime(spec), job)


def close_worker_runtimes() -> None:
    """Close this process's worker runtimes (they are opened again on next use)."""
    for runtime in _WORKER_RUNTIMES.values():
        runtime.close()
    _WORKER_RUNTIMES.clear()


# at the end of the main process, and of a pool's worker
at_exit(close_worker_runtimes)


class own(Closing):
    """``with own(runtime) as rt``: ``runtime`` itself (left open), or a runtime of its
    own for one call (closed after)."""

    def __init__(self, runtime: Runtime | None):
        self._given = runtime
        self.runtime = runtime if runtime is not None else Runtime()

    def __enter__(self) -> Runtime:
        return self.runtime

    def close(self) -> None:
        if self._given is None:
            self.runtime.close()


def default_workers(jobs: int) -> int:
    """One process per core, no more than there are jobs."""
    return max(1, min(os.cpu_count() or 1, jobs))
