"""Particle damper (Lei & Wu gas-solid flow model) and its FMI 2.0 FMU, in two halves.

- ``damper_fmu.component``: what ships inside the FMU, standard library only (the
  physics, the stepped damper, the FMU's variables and its pythonfmu adapter).
- The tooling beside it, a sub-package per concept: ``packaging`` (the FMU's build
  and its portable binary, where the FMU is), ``importer`` (FMU instances by
  variable name through fmpy, the FMU characterised alone, the describing
  functions that harmonic balance needs), ``dem`` (the powder by DEM, LAMMPS),
  ``shaker`` (a table measured on a shaker), ``tools`` (atomic result files, the
  figure saver, the job runner, UFF 58); ``python -m damper_fmu``.

Importing this package needs only the standard library; the tools import fmpy,
numpy and matplotlib when they run.
"""

from .component import BedCore, DamperCore, DamperParameters, ParameterError, StepRejected, \
    TableCore, __version__, evaluate, make_core

__all__ = ["DamperParameters", "ParameterError", "evaluate", "DamperCore", "BedCore",
           "TableCore", "make_core", "StepRejected", "__version__"]
