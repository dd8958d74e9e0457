"""A small FMI 2.0 co-simulation driver over fmpy for the tests."""

from __future__ import annotations

from contextlib import contextmanager

from fmpy.fmi2 import FMU2Slave

from beam_host.fmu_backend import logging_callbacks


class Instance:
    """One instance of the FMU, variables looked up by name, log collected."""

    def __init__(self, md, unzipdir, name="damper"):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.log = []        # (status, instance name, message)
        self._callbacks = logging_callbacks(self.log)     # kept alive with the instance
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)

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
