"""A small FMI 2.0 co-simulation driver over fmpy for the tests."""

from __future__ import annotations

from contextlib import contextmanager

from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free


class Instance:
    """One instance of the FMU, variables looked up by name, log collected."""

    def __init__(self, md, unzipdir, name="damper"):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.log = []        # (status, category, message)

        def logger(env, instance, status, category, message):
            self.log.append((status, (category or b"").decode(), (message or b"").decode()))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb           # keep the ctypes callbacks alive
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(callbacks=cb, loggingOn=True)

    def set(self, **values):
        for name, value in values.items():
            if self.types[name] == "Integer":
                self.slave.setInteger([self.vr[name]], [int(value)])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])

    def get(self, *names):
        out = []
        for name in names:
            if self.types[name] == "Integer":
                out.append(self.slave.getInteger([self.vr[name]])[0])
            else:
                out.append(self.slave.getReal([self.vr[name]])[0])
        return out

    def initialize(self, **params):
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(**params)
        self.slave.exitInitializationMode()

    def free(self):
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()

    def messages(self, status=None):
        return [m for s, _, m in self.log if status is None or s == status]


@contextmanager
def instance(md, unzipdir, name="damper", **params):
    """An initialised instance, always terminated and freed."""
    inst = Instance(md, unzipdir, name)
    try:
        inst.initialize(**params)
        yield inst
    finally:
        inst.free()
