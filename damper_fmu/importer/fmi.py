"""Drive FMI 2.0 co-simulation instances through fmpy, by variable name.

:class:`ExtractedFmu` is an FMU unzipped once, with its variable table;
:class:`FmuInstance` is one instance of it that follows the FMI lifecycle
(instantiate, setupExperiment, enter/exit initialisation, doStep, terminate,
freeInstance), looks every variable up by name, dispatches Real and Integer
values, collects the FMU's log, and is always terminated and freed (also
when a call fails). The host's ``fmu`` backend, ``characterize`` and the
tests all use it.

This module imports fmpy (and numpy, through fmpy); the rest of the package
does not.
"""

from __future__ import annotations

import shutil
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, \
    fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, \
    fmi2True, fmi2ValueReference, calloc, free

from damper_fmu.tools.closing import Closing
from damper_fmu.packaging.fmu_file import FmuError, check_fmu

__all__ = ["FmuError", "ExtractedFmu", "FmuInstance", "logging_callbacks", "FATAL", "ERROR",
           "WARNING"]

#: fmi2Status values of the log entries.
WARNING, ERROR, FATAL = 1, 3, 4


def logging_callbacks(log: list):
    """FMI 2.0 callbacks that append (status, instance, message) to ``log``.

    Keep the returned object alive as long as the instances that use it.
    """
    def logger(env, name, status, category, message):
        log.append((status, (name or b"").decode(errors="replace"),
                    (message or b"").decode(errors="replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def _c_function(slave, name: str):
    """The FMI function ``name`` of ``slave``'s library as a ctypes function (fmpy
    keeps them, argument types set, in ``_functions``); fmpy's checking method of
    the same name where this fmpy keeps none (it raises instead of returning a
    bad status)."""
    raw = getattr(slave, "_functions", None) or {}
    return raw.get(name) or getattr(slave, name)


class ExtractedFmu(Closing):
    """A co-simulation FMU unzipped into a temporary folder; ``close`` removes it.
    ``check=False`` skips :func:`check_fmu` for a path checked already.

    Raises
    ------
    FmuError
        If ``path`` is not a readable FMI 2.0 co-simulation FMU.
    """

    def __init__(self, path, check: bool = True):
        self.path = check_fmu(path) if check else path
        try:
            md = read_model_description(str(self.path))
        except Exception as err:     # fmpy raises bare Exceptions, lxml errors, KeyError
            raise FmuError(f"{self.path}: not a valid FMU ({err})") from None
        self.model_description = md
        #: name -> (value reference, "Real" | "Integer" | ...)
        self.variables = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
        self.unzipdir = extract(str(self.path))

    def close(self) -> None:
        """Remove the extracted folder. Idempotent."""
        if self.unzipdir is not None:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None


class FmuInstance(Closing):
    """One instance of an :class:`ExtractedFmu`, driven by variable name.

    It is instantiated on creation (with logging on) and freed by
    :meth:`close`, which also terminates it if it was initialised.

    Parameters
    ----------
    fmu : ExtractedFmu
    name : str
        The instance name (it appears in the FMU's log).
    log : list, optional
        Where the FMU's log entries (status, instance name, message) go;
        shared by instances that pass the same list.
    """

    def __init__(self, fmu: ExtractedFmu, name: str = "instance", log: list | None = None):
        md = fmu.model_description
        self.fmu, self.name = fmu, name
        self.log = [] if log is None else log
        self._callbacks = logging_callbacks(self.log)   # alive as long as the instance
        self._initialized = False
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmu.unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        saved_path = list(sys.path)
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:
            self.slave.freeLibrary()
            self.slave = None
            raise FmuError(f"{name}: fmi2Instantiate failed: {self.first_error()}") from None
        finally:
            sys.path[:] = saved_path     # pythonfmu prepends resources/ on every instance

    # -- variables ---------------------------------------------------------

    def _lookup(self, name: str) -> tuple:
        try:
            return self.fmu.variables[name]
        except KeyError:
            raise FmuError(f"{self.name}: the FMU has no variable {name!r}") from None

    def set(self, **values) -> None:
        """Set variables by name (Integer, String or Real, as the FMU declares them)."""
        for name, value in values.items():
            vr, kind = self._lookup(name)
            if kind == "Integer":
                self.slave.setInteger([vr], [int(value)])
            elif kind == "String":
                self.slave.setString([vr], [str(value)])
            else:
                self.slave.setReal([vr], [float(value)])

    def get(self, *names) -> list:
        """The values of the named variables, in order."""
        out = []
        for name in names:
            vr, kind = self._lookup(name)
            if kind == "Integer":
                out.append(self.slave.getInteger([vr])[0])
            elif kind == "String":
                value = self.slave.getString([vr])[0]
                out.append(value.decode() if isinstance(value, bytes) else value)
            else:
                out.append(self.slave.getReal([vr])[0])
        return out

    # -- lifecycle ---------------------------------------------------------

    def initialize(self, start: float = 0.0, **values) -> None:
        """setupExperiment, enter initialisation, set ``values``, exit initialisation.

        Raises
        ------
        FmuError
            If the FMU rejects the values; the message is the FMU's first
            error-level log line (which names the variable, value and range).

        Parameters
        ----------
        start : float
            The start time [s].
        """
        self.slave.setupExperiment(startTime=start)
        self.slave.enterInitializationMode()
        try:
            self.set(**values)          # fmi2Error for a value outside its min/max
            self.slave.exitInitializationMode()
        except FMICallException:
            raise FmuError(f"{self.name}: {self.first_error()}") from None
        self._initialized = True

    def step(self, t: float, h: float) -> None:
        """fmi2DoStep over [t, t+h]; raises FmuError with the FMU's message.

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        """
        try:
            self.slave.doStep(t, h)
        except FMICallException:
            raise FmuError(f"{self.name}: {self.first_error()}") from None

    # -- FMU state (damper-model.md section 7) --------------------------------

    def get_state(self):
        """fmi2GetFMUstate: the whole internal state now, for :meth:`set_state`
        (free it with :meth:`free_state`)."""
        return self._state_call("fmi2GetFMUstate", self.slave.getFMUState)

    def set_state(self, state) -> None:
        """fmi2SetFMUstate: back to ``state``; the next step continues from it."""
        self._state_call("fmi2SetFMUstate", self.slave.setFMUState, state)

    def free_state(self, state) -> None:
        """fmi2FreeFMUstate."""
        self._state_call("fmi2FreeFMUstate", self.slave.freeFMUState, state)

    def serialize(self, state) -> bytes:
        """fmi2SerializeFMUstate: ``state`` as bytes, for another instance or process."""
        return bytes(self._state_call("fmi2SerializeFMUstate", self.slave.serializeFMUState,
                                      state))

    def deserialize(self, data: bytes):
        """fmi2DeSerializeFMUstate: a state of ``data`` (set it with :meth:`set_state`)."""
        return self._state_call("fmi2DeSerializeFMUstate", self.slave.deserializeFMUState,
                                bytes(data))

    def _state_call(self, what: str, call, *args):
        try:
            return call(*args)
        except FMICallException:
            raise FmuError(f"{self.name}: {what}: {self.first_error()}") from None

    def reset(self) -> None:
        """fmi2Reset: every variable back to its start value; initialise again after."""
        self.slave.reset()
        self._initialized = False

    def fast_io(self, inputs, outputs):
        """A function ``io(values, t, h) -> outputs`` for a hot loop.

        It sets the Real ``inputs`` to ``values``, steps over [t, t+h] and
        returns a numpy view of the Real ``outputs`` (overwritten by the next
        call: copy what you keep). The value-reference and value arrays are
        built once; each call is one fmi2SetReal, fmi2DoStep and fmi2GetReal,
        made on the library's C functions themselves (fmpy's checking wrapper
        costs more than the damper's step), their status checked here.
        """
        slave = self.slave
        in_vr = (fmi2ValueReference * len(inputs))(*[self._lookup(n)[0] for n in inputs])
        in_val = (fmi2Real * len(inputs))()
        out_vr = (fmi2ValueReference * len(outputs))(*[self._lookup(n)[0] for n in outputs])
        out_val = (fmi2Real * len(outputs))()
        view = np.ctypeslib.as_array(out_val)
        n_in, n_out = len(inputs), len(outputs)
        set_real, do_step, get_real = (_c_function(slave, name) for name in
                                       ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        component = slave.component

        def io(values, t, h):
            for i in range(n_in):
                in_val[i] = values[i]
            try:
                if (set_real(component, in_vr, n_in, in_val) > WARNING
                        or do_step(component, t, h, fmi2True) > WARNING
                        or get_real(component, out_vr, n_out, out_val) > WARNING):
                    raise FMICallException("fmi2DoStep", ERROR)
            except FMICallException:
                raise FmuError(f"{self.name}: {self.first_error()}") from None
            return view

        return io

    def close(self) -> None:
        """Terminate (if initialised) and free the instance. Idempotent."""
        if self.slave is None:
            return
        if self._initialized:
            try:
                self.slave.terminate()
            except FMICallException:
                pass
        self.slave.freeInstance()
        self.slave = None

    # -- the FMU's log -----------------------------------------------------

    def messages(self, status: int | None = None) -> list:
        """This instance's log messages, all or those of one status."""
        return [m for s, n, m in self.log if n == self.name and (status is None or s == status)]

    def first_error(self) -> str:
        """The first error-or-worse message of this instance (or a note that there is none)."""
        lines = [m for s, n, m in self.log if s >= ERROR and n == self.name]
        return lines[0] if lines else "no message in the FMI log"

