"""What ships inside the damper FMU: the physics and its FMI adapter, standard
library only (it runs in whatever CPython the importer has, without numpy or this
project).

``model`` holds the paper's model and the parameters as pure functions, ``gas``
the porous piston, ``bed`` the bouncing bed, ``table`` the tabulated damper,
``dynamics`` the damper stepped in time (one FMU instance's ``doStep``),
``interface`` the FMU's variables, ``state`` the FMU state saved and restored
(Structure.fmu ships it too) and ``slave`` the thin pythonfmu adapter. The
FMU is built from exactly this folder (``damper_fmu.packaging.build``); the host uses it
through the names below (the in-process backend's cores) and never reaches into
its modules.
"""

from .model import BED_MODELS, ETA_FREE_MASS, ETA_PLASTIC_IMPACT, PARAMETER_INFO, \
    RANDOM_CLOSE_PACKING, DamperParameters, ParameterError, acceleration_ratio, eta_bed, \
    evaluate, headspace, particle_mass
from .dynamics import BedCore, DamperCore, StepRejected, TableCore, make_core
from .table import DescribingTable, TableError, read_table, setup_mismatch
from .interface import UNITS
from .state import SavedState

__version__ = "0.1.0"
__all__ = ["DamperParameters", "ParameterError", "PARAMETER_INFO", "BED_MODELS", "evaluate",
           "particle_mass", "headspace", "eta_bed", "acceleration_ratio", "DamperCore",
           "BedCore", "TableCore", "make_core", "StepRejected", "DescribingTable",
           "TableError", "read_table", "setup_mismatch", "UNITS", "ETA_FREE_MASS",
           "ETA_PLASTIC_IMPACT", "RANDOM_CLOSE_PACKING", "SavedState", "__version__"]
