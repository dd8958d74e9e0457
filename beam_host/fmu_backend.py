"""The damper FMU through fmpy: one FMU2Slave instance per hole.

The only module of the host that imports fmpy. It follows the FMI 2.0
co-simulation lifecycle (instantiate, setupExperiment, enter/exit
initialisation, doStep, terminate, freeInstance), looks every variable up by
name, and always frees its instances and the extracted FMU, also on errors.
"""

from __future__ import annotations

import shutil
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, \
    fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2True, fmi2ValueReference, \
    calloc, free

from .dampers import STEP_OUTPUTS, DamperError

__all__ = ["FmuBank", "logging_callbacks"]

_ERROR = 3   # fmi2Error and worse


def logging_callbacks(log: list):
    """FMI 2.0 callbacks that append (status, instance, message) to ``log``.

    Keep the returned object alive as long as the instances that use it.
    """
    def logger(env, name, status, category, message):
        log.append((status, (name or b"").decode(), (message or b"").decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


class FmuBank:
    """The dampers of all holes as instances of one FMU.

    Parameters
    ----------
    fmu_path : Path
        The ParticleDamper FMU.
    parameter_sets : list of dict
        FMU parameters (variable name -> value) per hole.
    frequency : float
        Initial value of the ``frequency`` input [Hz].
    """

    def __init__(self, fmu_path, parameter_sets: list, frequency: float):
        self._slaves, self._live, self._log, self._params = [], [], [], []
        self._unzipdir = None
        md = read_model_description(str(fmu_path))
        self._vr = {v.name: v.valueReference for v in md.modelVariables}
        self._type = {v.name: v.type for v in md.modelVariables}
        missing = [n for n in ("velocity", "frequency", "particle_mass", "energy")
                   + STEP_OUTPUTS if n not in self._vr]
        if missing:
            raise DamperError(f"{fmu_path}: the FMU has no variable {', '.join(missing)}")
        # ctypes arrays built once: the per-step calls only fill and read them
        n_out = len(STEP_OUTPUTS)
        self._in_vr = (fmi2ValueReference * 2)(self._vr["velocity"], self._vr["frequency"])
        self._in_val = (fmi2Real * 2)()
        self._out_vr = (fmi2ValueReference * n_out)(*[self._vr[n] for n in STEP_OUTPUTS])
        self._out_val = (fmi2Real * n_out)()
        self._out_view = np.ctypeslib.as_array(self._out_val)
        self._callbacks = logging_callbacks(self._log)
        try:
            self._unzipdir = extract(str(fmu_path))
            for j, params in enumerate(parameter_sets):
                self._open(md, j, params, frequency)
            self.particle_masses = np.array(
                [s.getReal([self._vr["particle_mass"]])[0] for s in self._slaves])
        except BaseException:
            self.close()
            raise

    def _errors(self, name: str) -> str:
        lines = [m for s, n, m in self._log if s >= _ERROR and n == name]
        return lines[0] if lines else "no message in the FMI log"

    def _open(self, md, j: int, params: dict, frequency: float) -> None:
        name = f"hole{j + 1}"
        slave = FMU2Slave(guid=md.guid, unzipDirectory=self._unzipdir,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        saved_path = list(sys.path)
        try:
            slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        finally:
            sys.path[:] = saved_path   # pythonfmu prepends resources/ on every instance
        self._slaves.append(slave)
        self._params.append(params)
        self._initialize(j, frequency, 0.0)

    def _initialize(self, j: int, frequency: float, start: float) -> None:
        """setupExperiment, the parameters, and initialisation of instance j."""
        name, slave = f"hole{j + 1}", self._slaves[j]
        slave.setupExperiment(startTime=start)
        slave.enterInitializationMode()
        for pname, value in self._params[j].items():
            if pname not in self._type:
                raise DamperError(f"{name}: the FMU has no parameter {pname!r}")
            if self._type[pname] == "Integer":
                slave.setInteger([self._vr[pname]], [int(value)])
            else:
                slave.setReal([self._vr[pname]], [float(value)])
        slave.setReal([self._vr["frequency"]], [float(frequency)])
        try:
            slave.exitInitializationMode()
        except FMICallException:
            raise DamperError(f"{name}: {self._errors(name)}") from None
        if slave not in self._live:
            self._live.append(slave)

    def reset(self, frequency: float, start: float = 0.0) -> None:
        """fmi2Reset every instance and initialise it again, with the same
        parameters, for a run that starts at ``start`` [s]."""
        for j, slave in enumerate(self._slaves):
            slave.reset()
            self._initialize(j, frequency, start)

    def step(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        """One doStep of every instance: set velocity and frequency, step, read."""
        out = np.empty((len(self._slaves), len(STEP_OUTPUTS)))
        in_vr, in_val, out_vr, out_val = self._in_vr, self._in_val, self._out_vr, self._out_val
        n_out = len(out_vr)
        read = self._out_view           # numpy view of out_val: a row copy, no conversion
        in_val[1] = frequency
        for j, slave in enumerate(self._slaves):
            in_val[0] = velocities[j]
            slave.fmi2SetReal(slave.component, in_vr, 2, in_val)
            try:
                slave.fmi2DoStep(slave.component, t, h, fmi2True)
            except FMICallException:
                name = f"hole{j + 1}"
                raise DamperError(f"{name}: {self._errors(name)}") from None
            slave.fmi2GetReal(slave.component, out_vr, n_out, out_val)
            out[j] = read
        return out

    def energies(self) -> np.ndarray:
        vr = [self._vr["energy"]]
        return np.array([s.getReal(vr)[0] for s in self._slaves])

    def close(self) -> None:
        """Terminate and free every instance, remove the extracted FMU. Idempotent."""
        for slave in self._slaves:
            if slave in self._live:
                try:
                    slave.terminate()
                except FMICallException:
                    pass
            slave.freeInstance()
        self._slaves, self._live = [], []
        if self._unzipdir is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
