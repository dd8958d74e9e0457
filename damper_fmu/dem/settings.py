"""How a DEM point is run (:class:`DemSettings`): grain size, modulus, cycles and
errors, warm-up, pours, filling; checked once, on creation."""

from __future__ import annotations

import math
from dataclasses import dataclass

from damper_fmu.component.model import DamperParameters
from damper_fmu.dem.engine import DemError

__all__ = ["DemSettings", "FILLS", "FILLINGS"]

#: How coarse grains fill the hole (DemSettings.fill).
FILLS = ("mass", "height")
#: How the powder was put in (DemSettings.filling): poured with its friction, or
#: settled dense (poured without friction, as a tapped powder, then run with it).
FILLINGS = ("poured", "settled")


@dataclass(frozen=True)
class DemSettings:
    """How a DEM point is run.

    Parameters
    ----------
    grain_diameter : float, optional
        The simulated grains' diameter d [m] (coarse-graining); default the
        powder's own ``particle_diameter``.
    modulus : float
        Young's modulus of grains and walls in the contact law [Pa].
    poisson : float
        Poisson's ratio [-].
    cycles : int
        The fewest measured cycles [-].
    max_cycles : int
        The most measured cycles (the cap) [-].
    warmup : int
        Cycles before the measurement [-].
    max_warmup : int
        The most warm-up cycles: a point not steady over its measured cycles
        (:attr:`DemPoint.steady`) counts them as warm-up and is measured again,
        until it is steady or its warm-up would pass this cap (then it is
        flagged) [-].
    steps_per_contact : int, optional
        Time steps per Hertzian contact's duration at the fastest impact [-];
        default (None): :func:`steps_per_contact`.
    rel_error : float
        A point stops once the batch-means error of c is below this fraction of
        |c| (or of the floor ETA_FLOOR m_p ω) and c does not drift [-].
    pours : int
        Independent pours a point is run on; its std_error includes their
        spread [-].
    seed : int
        The first pour's random seed (pour k uses seed + k) [-].
    mpi : int
        MPI ranks for each LAMMPS run (1: no MPI launcher) [-].
    lid : bool or None
        Close the hole at its depth; None: as the parameters' ``lid`` says.
    grains : int, optional
        The number of grains, instead of the packing's (a test's single grain).
    fill : str
        "mass" keeps the powder's mass; "height" pours as many, then removes the
        grains above the real powder's bed height and scales the forces by the
        mass removed (coarse grains that do not fit, or to keep the headspace).
    gas : int or None
        1: the gas's porous piston on the grains, 0: dry; None: as the
        parameters' ``gas_drag``.
    filling : str
        "poured": the grains fall in with their friction (a loosely poured
        powder); "settled": they fall in without friction and settle dense (a
        tapped powder), then every point runs with the friction.
    pour_modulus : float, optional
        The contact modulus of the pour alone [Pa] (default: ``modulus``): a
        softer pour takes longer steps (the step goes as E^(-2/5)); each point
        then restarts from it with its own modulus and settles in its warm-up.
    """

    grain_diameter: float | None = None
    modulus: float = 5e9
    poisson: float = 0.3
    cycles: int = 8
    max_cycles: int = 48
    warmup: int = 3
    max_warmup: int = 40
    steps_per_contact: int | None = None
    rel_error: float = 0.02
    pours: int = 1
    seed: int = 12345
    mpi: int = 1
    lid: bool | None = None
    grains: int | None = None
    fill: str = "mass"
    gas: int | None = None
    filling: str = "poured"
    pour_modulus: float | None = None

    def __post_init__(self):
        checks = [("grain_diameter", self.grain_diameter is None
                   or 0 < self.grain_diameter < math.inf, "finite, > 0 [m]"),
                  ("modulus", 0 < self.modulus < math.inf, "finite, > 0 [Pa]"),
                  ("poisson", 0 <= self.poisson < 0.5, "0 <= poisson < 0.5"),
                  ("cycles", self.cycles >= 2, "an integer >= 2"),
                  ("max_cycles", self.max_cycles >= self.cycles, "an integer >= cycles "
                   f"({self.cycles})"),
                  ("warmup", self.warmup >= 0, "an integer >= 0"),
                  ("max_warmup", self.max_warmup >= self.warmup, "an integer >= warmup "
                   f"({self.warmup})"),
                  ("steps_per_contact", self.steps_per_contact is None
                   or self.steps_per_contact >= 10, "an integer >= 10"),
                  ("rel_error", 0 < self.rel_error < 1, "0 < rel_error < 1"),
                  ("pours", self.pours >= 1, "an integer >= 1"),
                  ("mpi", self.mpi >= 1, "an integer >= 1"),
                  ("grains", self.grains is None or self.grains >= 1, "an integer >= 1"),
                  ("fill", self.fill in FILLS, " or ".join(map(repr, FILLS))),
                  ("filling", self.filling in FILLINGS, " or ".join(map(repr, FILLINGS))),
                  ("pour_modulus", self.pour_modulus is None
                   or 0 < self.pour_modulus < math.inf, "finite, > 0 [Pa]"),
                  ("gas", self.gas in (None, 0, 1), "0 or 1")]
        for name, ok, allowed in checks:
            if not ok:
                err = DemError(f"{name} = {getattr(self, name)!r}: {allowed}")
                err.setting = name
                raise err

    def gas_on(self, p: DamperParameters) -> bool:
        return bool(p.gas_drag if self.gas is None else self.gas)
