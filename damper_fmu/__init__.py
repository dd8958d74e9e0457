"""Particle damper (Lei & Wu gas-solid flow model) and its FMI 2.0 FMU.

``model`` holds the physics as pure functions, ``dynamics`` the damper
stepped in time, ``interface`` the FMU's variables and ``slave`` the thin
pythonfmu adapter. Importing this package needs only the standard library;
the tools (``python -m damper_fmu``) import fmpy and matplotlib when run.
"""

from .model import DamperParameters, ParameterError, evaluate
from .dynamics import BedCore, DamperCore, StepRejected, make_core

__version__ = "0.1.0"
__all__ = ["DamperParameters", "ParameterError", "evaluate", "DamperCore", "BedCore",
           "make_core", "StepRejected", "__version__"]
