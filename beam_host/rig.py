"""The rig opened once: the FMU resolved, checked and unzipped once, one bank of
damper instances (one per hole) reused by every computation of a command.

A command's sweeps, seeds, peak refinements and diagnostics each need the
dampers, in two modes: stepped in time (a stepped sine, a free vibration) and
as a damping curve c_eq(V, f) (harmonic balance, the seeds). Opening them
every time unzips the FMU and instantiates every hole again; a :class:`Rig`
opens them once and hands out the same instances, re-initialised with the
parameters each use needs (fmi2Reset, then the new parameters: a run that
starts at t = 0), and keeps each damping curve (with a bouncing bed's
describing-function nodes, which are costly) for the next use.

Use it as a context manager (``with Rig("fmu", path) as rig: ...``), which
always frees the instances; a function given no rig opens one for its own
call (:func:`using`). Worker processes of a parallel run each open their own
rig once (:func:`process_rig`).
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing.util

from damper_fmu.closing import Closing

__all__ = ["Rig", "using", "process_rig", "close_process_rigs"]


class Rig(Closing):
    """The dampers of one command, opened once.

    Parameters
    ----------
    backend : str
        "fmu" (one FMU instance per hole) or "inprocess" (the damper model's cores).
    fmu_path : path or FmuBlob, optional
        The damper FMU (default: the built one); resolved and checked here, once.
    """

    def __init__(self, backend: str, fmu_path=None):
        from beam_host.dampers import BACKENDS

        if backend not in BACKENDS:
            raise ValueError(f"backend = {backend!r}: one of {', '.join(BACKENDS)}")
        self.backend = backend
        self.fmu_path = None
        self._fmu = None
        self._bank = None
        self._sets = None
        self.owner = None
        self._curves = {}
        if backend == "fmu":
            from damper_fmu.fmu_file import locate_fmu

            self.fmu_path = locate_fmu(fmu_path)     # never built here: the CLI does it

    def bank(self, parameter_sets: list, frequency: float, owner=None):
        """The rig's bank with ``parameter_sets`` (FMU parameters, one dict per
        hole), every damper at its initial state with the ``frequency`` input at
        ``frequency`` [Hz]. The same instances each time (new ones only for
        another number of holes); ``owner`` records who configured them last.
        Do not close it: the rig does."""
        sets = [dict(p) for p in parameter_sets]
        if self._bank is not None and len(sets) != len(self._sets):
            self._bank.close()
            self._bank = None
        if self._bank is None:
            self._bank = self._open(sets, frequency)
        elif sets != self._sets:
            self._bank.reconfigure(sets, frequency)
        else:
            self._bank.reset(frequency)
        self._sets, self.owner = sets, owner
        return self._bank

    def _open(self, sets: list, frequency: float):
        if self.backend == "inprocess":
            from beam_host.dampers.inprocess import InProcessBank

            return InProcessBank(sets, frequency)
        from damper_fmu.fmi import ExtractedFmu

        from beam_host.dampers.bank import DamperError
        from beam_host.dampers.fmu_backend import FmuBank

        if self._fmu is None:
            try:
                self._fmu = ExtractedFmu(self.fmu_path, check=False)   # checked above
            except Exception as err:           # FmuError: a bad FMU is the user's
                raise DamperError(str(err)) from None
        return FmuBank(self._fmu, sets, frequency)

    def damping_curve(self, parameter_sets: list, discretization=None, bed_steps=None):
        """The damping curve of ``parameter_sets`` on this rig's bank, kept for the
        next call with the same parameters and discretization (a bed's describing
        function is computed once). Do not close it: the rig does."""
        from beam_host.solvers.harmonic import DampingCurve

        disc = None if discretization is None else \
            (discretization.step, discretization.min_steps, discretization.rho_inf)
        key = (tuple(tuple(sorted(p.items())) for p in parameter_sets), disc, bed_steps)
        curve = self._curves.get(key)
        if curve is None:
            curve = DampingCurve(self.backend, parameter_sets, discretization=discretization,
                                 bed_steps=bed_steps, rig=self)
            self._curves[key] = curve
        return curve

    def close(self) -> None:
        """Free every instance and remove the unzipped FMU. Idempotent."""
        self._curves = {}
        if self._bank is not None:
            self._bank.close()
            self._bank = None
        if self._fmu is not None:
            self._fmu.close()
            self._fmu = None


@contextlib.contextmanager
def using(rig: Rig | None, backend: str, fmu_path=None):
    """``rig`` itself (left open), or a rig of its own for one call (closed after)."""
    if rig is not None:
        yield rig
        return
    with Rig(backend, fmu_path) as own:
        yield own


_PROCESS_RIGS: dict = {}


def process_rig(backend: str, fmu_path=None) -> Rig:
    """This process's rig for ``backend`` and ``fmu_path``, opened on first use and
    closed when the process ends: the jobs of a parallel run share it."""
    from damper_fmu.fmu_file import FmuBlob

    if isinstance(fmu_path, FmuBlob):
        fmu_path = fmu_path.path()             # written once per machine, named by digest
    key = (backend, None if fmu_path is None else str(fmu_path))
    if key not in _PROCESS_RIGS:
        _PROCESS_RIGS[key] = Rig(backend, fmu_path)
    return _PROCESS_RIGS[key]


def close_process_rigs() -> None:
    """Close this process's rigs (they are opened again on next use)."""
    for rig in _PROCESS_RIGS.values():
        rig.close()
    _PROCESS_RIGS.clear()


# at the end of the main process, and of a pool's worker (which ends by os._exit:
# atexit would not run there, multiprocessing's finalizers do)
atexit.register(close_process_rigs)
multiprocessing.util.Finalize(None, close_process_rigs, exitpriority=10)
