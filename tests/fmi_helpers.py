"""An initialised FMU instance for a test, always terminated and freed."""

from __future__ import annotations

from contextlib import contextmanager

from damper_fmu.importer.fmi import FmuInstance


@contextmanager
def instance(fmu, name="damper", **params):
    """A :class:`damper_fmu.importer.fmi.FmuInstance` of ``fmu``, initialised with ``params``."""
    with FmuInstance(fmu, name) as inst:
        inst.initialize(0.0, **params)
        yield inst
