"""Particle damper (Lei & Wu gas-solid flow model) and its FMI 2.0 FMU, in two halves.

- ``damper_fmu.component``: what ships inside the FMU, standard library only (the
  physics, the stepped damper, the FMU's variables and its pythonfmu adapter).
- The tooling beside it: ``build`` (the FMU and its portable binary), ``fmi`` (one
  FMU instance by variable name, through fmpy), ``fmu_file`` (where the FMU is),
  ``describing`` (the describing functions that harmonic balance needs),
  ``characterize`` and the DEM (``dem``, ``dem_table`` and their helpers),
  ``results`` (result files written atomically), ``python -m damper_fmu``.

Importing this package needs only the standard library; the tools import fmpy,
numpy and matplotlib when they run.
"""

from .component import BedCore, DamperCore, DamperParameters, ParameterError, StepRejected, \
    TableCore, __version__, evaluate, make_core

__all__ = ["DamperParameters", "ParameterError", "evaluate", "DamperCore", "BedCore",
           "TableCore", "make_core", "StepRejected", "__version__"]
