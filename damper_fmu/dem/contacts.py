"""The DEM's contacts: a Hertzian impact's duration, the bed's contact resonance
(damper-model.md section 10.2), and the steps per contact that keep an impact's
restitution (a grain dropped on the floor)."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from damper_fmu.component.model import DamperParameters, bed_height
from damper_fmu.dem.engine import run_engine
from damper_fmu.dem.script import contact_law, drop_script
from damper_fmu.dem.settings import DemSettings

__all__ = ["hertz_contact_time", "contact_resonance", "drop_restitution", "steps_per_contact",
           "STEP_LADDER", "RESTITUTION_TOLERANCE"]

#: The steps per contact tried for the default, fewest first.
STEP_LADDER = (10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 150, 200, 300)
#: A wall impact's restitution is kept within this fraction of the asked.
RESTITUTION_TOLERANCE = 0.02


def hertz_contact_time(diameter: float, density: float, modulus: float, poisson: float,
                       speed: float) -> float:
    """The duration [s] of a Hertzian impact of a grain on a wall of the same material
    at ``speed`` [m/s]: 2.87 (m*² / (R* E*² v))^(1/5), m* = m, R* = d/2.

    Parameters
    ----------
    diameter : float
        d [m].
    density : float
        ρ_p [kg/m³].
    modulus : float
        E [Pa].
    poisson : float
        ν [-].
    speed : float
        The impact speed [m/s].
    """
    m = density * math.pi * diameter ** 3 / 6.0
    e_star = modulus / (2.0 * (1.0 - poisson ** 2))      # grain on an equal wall
    return 2.87 * (m * m / (0.5 * diameter * e_star ** 2 * speed)) ** 0.2


def contact_resonance(p: DamperParameters, modulus: float, poisson: float) -> float:
    """The first contact resonance f_c [Hz] of the hole's powder bed with Hertzian
    contacts of ``modulus`` [Pa] and ``poisson`` [-] (damper-model.md section 10.2).

    The bed, height H at solid fraction φ_b, is a column whose stiffness comes
    from its grains' contacts under its own weight: at mid-depth the pressure is
    P = ρ_p φ_b g H / 2, a grain's contact force F = P d², and a Hertzian
    contact (R* = d/4, E* = E / (2 (1 − ν²))) there has the normal stiffness
    k = 2 (E* √R*)^(2/3) (3F/4)^(1/3). The column's modulus M = k / d =
    2 E*^(2/3) (3P/16)^(1/3) does not depend on d; its wave speed is
    c = √(M / (ρ_p φ_b)) and the fixed–free column resonates at c / (4 H).
    So f_c goes as E^(1/3): a soft contact law brings the bed's own resonance
    down towards the drive.
    """
    phi, h = p.bulk_packing, bed_height(p)
    pressure = p.particle_density * phi * p.gravity * h / 2.0
    e_star = modulus / (2.0 * (1.0 - poisson ** 2))
    m = 2.0 * e_star ** (2.0 / 3.0) * (3.0 * pressure / 16.0) ** (1.0 / 3.0)
    return math.sqrt(m / (p.particle_density * phi)) / (4.0 * h)


def drop_restitution(p: DamperParameters, speed: float,
                     settings: DemSettings | None = None,
                     steps: int | None = None) -> float:
    """The restitution a grain of the DEM's contact law has against the floor: one
    grain arrives at ``speed`` [m/s] (no gravity), and the ratio of its speeds
    after and before the impact is returned.

    Parameters
    ----------
    p : DamperParameters
        The powder (density, restitution, wall friction) [SI].
    speed : float
        The impact speed [m/s].
    settings : DemSettings, optional
        Grain size, modulus (default :class:`DemSettings`).
    steps : int, optional
        Steps per contact (default the settings', else 150).
    """
    s = settings or DemSettings()
    d = s.grain_diameter or p.particle_diameter
    spc = steps or s.steps_per_contact or 150
    tc = hertz_contact_time(d, p.particle_density, s.modulus, s.poisson, speed)
    dt = tc / spc
    n = math.ceil((0.5 * d / speed + 3.0 * tc) / dt)
    law = contact_law(s.modulus, s.poisson, p.restitution, p.wall_friction)
    with tempfile.TemporaryDirectory(prefix="dem-drop-") as tmp:
        log = run_engine(drop_script(d, p.particle_density, speed, law, dt, n), Path(tmp),
                         1, "drop.in")
    line = next(x for x in log.splitlines() if x.startswith("REBOUND"))
    return float(line.split()[1]) / speed


_STEPS_CACHE: dict = {}


def steps_per_contact(p: DamperParameters, settings: DemSettings | None = None,
                      speeds: tuple = (0.05, 0.2, 0.5, 2.0, 5.0)) -> int:
    """The fewest steps per contact (out of STEP_LADDER) for which a grain's impact on
    the floor rebounds within 2 % of the asked restitution (of 0.1 below e = 0.1) at
    every one of ``speeds`` [m/s]; the ladder's last if none does. Kept per powder
    and contact law for the process."""
    s = settings or DemSettings()
    d = s.grain_diameter or p.particle_diameter
    key = (p.particle_density, p.restitution, p.wall_friction, s.modulus, s.poisson, d, speeds)
    if key not in _STEPS_CACHE:
        chosen = STEP_LADDER[-1]
        allowed = RESTITUTION_TOLERANCE * max(p.restitution, 0.1)
        for n in STEP_LADDER:
            if all(abs(drop_restitution(p, v, s, n) - p.restitution) <= allowed
                   for v in speeds):
                chosen = n
                break
        _STEPS_CACHE[key] = chosen
    return _STEPS_CACHE[key]
