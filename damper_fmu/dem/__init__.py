"""The powder by DEM: one hole's grains in LAMMPS condensed to a describing-function
table (damper-model.md sections 10 and 10.2).

- :mod:`~damper_fmu.dem.run`: a point (the pour, the cycles, the checks), its settings;
- :mod:`~damper_fmu.dem.engine` (LAMMPS), :mod:`~damper_fmu.dem.script` (its inputs),
  :mod:`~damper_fmu.dem.point` (a point's result), :mod:`~damper_fmu.dem.stats` (its
  errors, the grain-size extrapolation, the modulus ladder);
- :mod:`~damper_fmu.dem.table` (``python -m damper_fmu dem``), with its folder's files
  (:mod:`~damper_fmu.dem.files`) and figures (:mod:`~damper_fmu.dem.figures`).

The package's names are those of :mod:`~damper_fmu.dem.run`.
"""

from .run import (
    DemSettings, Pour, DemPoint, DemError, find_lammps, check_engine, engine_version,
    grain_count, check_grains, pour, run_point, measure_point, combine, impact_speed,
    drop_restitution, steps_per_contact, OVERLAP_LIMIT, STEADY_LIMIT, POWER_LIMIT,
    ETA_FLOOR, MAX_GRAINS, FILLS, FILLINGS, contact_resonance)
from .contacts import RESTITUTION_TOLERANCE, STEP_LADDER, hertz_contact_time

__all__ = ["RESTITUTION_TOLERANCE", "STEP_LADDER", "hertz_contact_time", "DemSettings",
           "Pour", "DemPoint", "DemError", "find_lammps", "check_engine", "engine_version",
           "grain_count", "check_grains", "pour", "run_point", "measure_point", "combine",
           "impact_speed", "drop_restitution", "steps_per_contact", "OVERLAP_LIMIT",
           "STEADY_LIMIT", "POWER_LIMIT", "ETA_FLOOR", "MAX_GRAINS", "FILLS", "FILLINGS",
           "contact_resonance"]
