"""The powder by DEM: one hole's grains in LAMMPS, condensed to a describing function
(damper-model.md sections 10 and 10.1).

1. **Pour** (:func:`pour`), once per grain size and pour seed: N grains fall
   into the open hole and settle (the run stops once they are still). N comes
   from the packing (a coarse-grained d keeps the solid fraction and fill);
   with ``fill = "height"`` the grains above the real powder's bed height are
   removed and the forces scaled by the mass removed. The bed's height, bulk
   solid fraction and headspace are measured and the state saved (a LAMMPS
   restart): every point of that size starts from it.
2. **Vibrate in the wall's frame**, in chunks of whole cycles: the walls stay
   fixed (the lid closes at the hole's depth) and every grain feels the body
   force −m (g + a_w(t)), a_w = V ω cos ωt for the wall's v_w = V sin ωt; with
   the gas on, also its share of the porous piston's drag (damper-model.md
   section 11, the real powder's permeability).
3. **Measure, cycle by cycle**: F, the force on the structure, is minus the
   walls' and the gas's force on the grains; its first Fourier coefficient F₁
   per cycle gives D = F₁ / V₁ with V₁ = −iV: c = −Re D, m_eff = −Im D / ω (a
   bed moving with the wall: c = 0, m_eff = m_p). After warm-up, chunks of
   cycles are added until the batch-means error of c is below ``rel_error``
   of |c| (or of a floor, η 0.005, for a bed at rest) and c does not drift, or
   until ``max_cycles`` (:mod:`damper_fmu.dem.stats`).

Checks on every point: the walls' power into the grains from their forces
against the same from the grains' momentum (−a_w P, an independent sum: it
fails if a force is missed or the frame is wrong); the steady state (the
grains' energy changes by less than 5 % of the energy dissipated over the
measured cycles); the drift; the largest overlaps (below 2 % of d).

The contacts are Hertzian with LAMMPS's ``coeff_restitution`` damping, Mindlin
friction. The default modulus, 5 GPa, is softer than tungsten's (overlaps are
reported). The default steps per contact are the fewest that keep a wall
impact's restitution within 2 % of the asked (:func:`steps_per_contact`).
"""

from __future__ import annotations

import contextlib
import math
import re
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from damper_fmu.dem.engine import DemError, check_engine, engine_version, find_lammps, run_engine
from damper_fmu.dem.point import ETA_FLOOR, OVERLAP_LIMIT, POWER_LIMIT, STEADY_LIMIT, DemPoint, combine, \
    condense, describing
from damper_fmu.dem.contacts import contact_resonance, drop_restitution, hertz_contact_time, \
    steps_per_contact
from damper_fmu.dem.script import chunk_script, contact_law, pour_script, rest_energy, \
    stiffen_script
from damper_fmu.dem.settings import FILLINGS, FILLS, DemSettings
from damper_fmu.dem.stats import series_statistics
from damper_fmu.component.gas import drag
from damper_fmu.component.model import DamperParameters, bed_height, particle_mass

__all__ = ["DemSettings", "Pour", "DemPoint", "DemError", "find_lammps", "check_engine",
           "engine_version", "grain_count", "check_grains", "pour", "stiffen", "run_point",
           "measure_point", "combine", "impact_speed", "drop_restitution", "steps_per_contact",
           "OVERLAP_LIMIT",
           "STEADY_LIMIT", "POWER_LIMIT", "ETA_FLOOR", "MAX_GRAINS", "FILLS", "FILLINGS",
           "contact_resonance"]

#: The most grains a point may have.
MAX_GRAINS = 200_000
#: Beds of more grains than this start on a lattice packed to their height, not at
#: random places in a tall column (dem_script.pour_script: O(n), and a short fall).
LATTICE_GRAINS = 2000
#: A bed poured soft (``pour_modulus``) is stiffened to the run's modulus in stages
#: of at most this factor (dem_script.stiffen_script), each STIFFEN_TIME [s] long
#: at most.
STIFFEN_FACTOR = 10.0
STIFFEN_TIME = 0.004


@dataclass(frozen=True)
class Pour:
    """A poured and settled bed, the state every point of its size starts from."""

    grain_diameter: float
    seed: int
    poured: int            # grains poured
    grains: int            # grains kept (fill "height" removes some)
    bed_height: float      # [m], top of the highest grain
    bulk_packing: float    # the bed's solid fraction [-]
    headspace: float       # hole depth - bed height [m]
    restart: bytes         # LAMMPS's binary restart
    wall_time: float       # [s]
    modulus: float | None = None   # the contact modulus it was settled at [Pa]

    @property
    def mass_scale(self) -> float:
        """The powder's mass over the kept grains'."""
        return self.poured / self.grains


def solid_volume_fraction(p: DamperParameters) -> float:
    """The hole's solid volume fraction: α_p, or the fill ratio times φ_b."""
    return p.packing_ratio if p.packing_definition == 0 else p.packing_ratio * p.bulk_packing


def grain_count(p: DamperParameters, diameter: float) -> int:
    """Grains of ``diameter`` [m] holding the hole's solid volume (at least 1)."""
    volume = solid_volume_fraction(p) * math.pi * p.hole_diameter ** 2 * p.hole_depth / 4.0
    return max(1, round(volume / (math.pi * diameter ** 3 / 6.0)))


def check_grains(p: DamperParameters, s: DemSettings) -> None:
    """Refuse grains that do not fit the hole, or too many of them (DemError, one line)."""
    d = s.grain_diameter or p.particle_diameter
    if d >= 0.5 * p.hole_diameter or d >= 0.5 * p.hole_depth:
        raise DemError(f"grain_diameter = {d!r}: below half the hole's diameter and depth "
                       f"({p.hole_diameter!r} x {p.hole_depth!r} m)")
    n = s.grains or grain_count(p, d)
    if n > MAX_GRAINS:
        smallest = (solid_volume_fraction(p) * 1.5 * p.hole_diameter ** 2 * p.hole_depth
                    / MAX_GRAINS) ** (1.0 / 3.0)
        raise DemError(f"grain_diameter = {d!r}: {n} grains in the hole; at most "
                       f"{MAX_GRAINS} (a grain diameter >= {smallest:.3g} m)")


def _laws(p: DamperParameters, s: DemSettings, friction: bool = True) -> tuple:
    on = 1.0 if friction else 0.0
    return (contact_law(s.modulus, s.poisson, p.restitution, on * p.particle_friction),
            contact_law(s.modulus, s.poisson, p.restitution, on * p.wall_friction))


def _hole(p: DamperParameters) -> dict:
    return dict(radius=0.5 * p.hole_diameter, depth=p.hole_depth, gravity=p.gravity)


def _lid(p: DamperParameters, s: DemSettings) -> bool:
    return (p.lid == 1) if s.lid is None else s.lid


@contextlib.contextmanager
def _work_folder(keep: Path | None, prefix: str):
    """LAMMPS's working folder: ``keep`` if given (kept), else a temporary one."""
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        folder = Path(keep) if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        yield folder


def _heights(folder: Path) -> list:
    """The grains' centre heights z [m] in ``folder/bed.txt`` (a LAMMPS dump)."""
    return [float(line.split()[3]) for line in
            (folder / "bed.txt").read_text().splitlines()[9:] if line.strip()]


def _bulk(p: DamperParameters, n: int, d: float, top: float) -> float:
    """The solid fraction [-] of ``n`` grains of diameter ``d`` [m] filling the hole
    to ``top`` [m]."""
    return n * math.pi * d ** 3 / 6.0 / (math.pi * p.hole_diameter ** 2 / 4.0 * top)


def pour(p: DamperParameters, settings: DemSettings | None = None, seed: int | None = None,
         keep: Path | None = None) -> Pour:
    """Pour and settle the hole's grains (see the module's step 1).

    Parameters
    ----------
    p : DamperParameters
        The hole and the powder [SI].
    settings : DemSettings, optional
        Grain size, modulus, fill, steps per contact.
    seed : int, optional
        The pour's random seed (default ``settings.seed``).
    keep : path, optional
        A folder to keep LAMMPS's files in (default: a temporary one).
    """
    run = settings or DemSettings()
    s = run if run.pour_modulus is None else replace(run, modulus=run.pour_modulus)
    check_grains(p, s)
    d = s.grain_diameter or p.particle_diameter
    n = s.grains or grain_count(p, d)
    seed = s.seed if seed is None else seed
    spc = s.steps_per_contact or steps_per_contact(p, s)
    fall = math.sqrt(2.0 * p.gravity * max(p.hole_depth, _column(p, n, d))) + 1e-3
    dt = hertz_contact_time(d, p.particle_density, s.modulus, s.poisson, fall) / spc
    trim = bed_height(p) - 0.5 * d if s.fill == "height" else None
    start = time.perf_counter()
    with _work_folder(keep, "dem-pour-") as folder:
        laws = _laws(p, s, friction=s.filling == "poured")
        run_engine(pour_script(_hole(p), n, d, p.particle_density, seed, laws, dt, trim,
                               lattice=n > LATTICE_GRAINS), folder, s.mpi, "pour.in")
        z = _heights(folder)
        restart = (folder / "pour.restart").read_bytes()
    top = max(z) + 0.5 * d
    kept = len(z)
    result = Pour(d, seed, n, kept, top, _bulk(p, kept, d, top), p.hole_depth - top, restart,
                  time.perf_counter() - start, s.modulus)
    if _lid(p, s) and top > p.hole_depth and s.fill == "mass":
        raise DemError(f"the poured bed of {n} grains of {1e3 * d:g} mm reaches "
                       f"{1e3 * top:.2f} mm, above the hole's depth {1e3 * p.hole_depth:g} mm: "
                       f"at packing_ratio = {p.packing_ratio!r} they do not fit under the lid "
                       "(coarse grains pack looser in a narrow hole); use a smaller "
                       "--grain-diameter, a lower packing_ratio, or --fill height")
    return stiffen(p, run, result, keep)


def stiffen(p: DamperParameters, settings: DemSettings, bed: Pour,
            keep: Path | None = None) -> Pour:
    """``bed`` settled at ``settings.modulus``: a bed poured softer is brought there
    in stages of at most STIFFEN_FACTOR (:func:`damper_fmu.dem.script.stiffen_script`:
    at once, the soft overlaps would throw the bed up); a bed at that modulus or
    stiffer is returned as it is. The bed's height is measured again and the
    stages' time added to its ``wall_time``.

    Parameters
    ----------
    settings : DemSettings
        Its ``modulus`` [Pa] is the one to reach; its ``filling``, the friction.
    keep : path, optional
        A folder to keep LAMMPS's files in.
    """
    s, soft = settings, bed.modulus
    if soft is None or soft >= s.modulus:
        return bed
    d, n = bed.grain_diameter, bed.grains
    k = math.ceil(math.log(s.modulus / soft) / math.log(STIFFEN_FACTOR) - 1e-9)
    spc = s.steps_per_contact or steps_per_contact(p, s)
    fall = math.sqrt(2.0 * p.gravity * p.hole_depth) + 1e-3
    stages = []
    for i in range(1, k + 1):
        e = s.modulus if i == k else soft * (s.modulus / soft) ** (i / k)
        grains, walls = _laws(p, replace(s, modulus=e), friction=s.filling == "poured")
        dt = hertz_contact_time(d, p.particle_density, e, s.poisson, fall) / spc
        stages.append((grains, walls, dt, math.ceil(STIFFEN_TIME / dt)))
    still = rest_energy(n, d, p.particle_density, p.gravity)       # as the pour's
    check = max(1, math.ceil(0.05 * STIFFEN_TIME / stages[-1][2]))
    start = time.perf_counter()
    with _work_folder(keep, "dem-stiffen-") as folder:
        (folder / "pour.restart").write_bytes(bed.restart)
        run_engine(stiffen_script(_hole(p), stages, d, still, check), folder, s.mpi,
                   "stiffen.in")
        top = max(_heights(folder)) + 0.5 * d
        restart = (folder / "pour.restart").read_bytes()
    return replace(bed, bed_height=top, bulk_packing=_bulk(p, n, d, top),
                   headspace=p.hole_depth - top,
                   restart=restart, modulus=s.modulus,
                   wall_time=bed.wall_time + time.perf_counter() - start)


def _column(p: DamperParameters, n: int, d: float) -> float:
    r = 0.5 * p.hole_diameter
    return n * math.pi * d ** 3 / 6.0 / (0.15 * math.pi * (r - d) ** 2) + 2 * d


def impact_speed(p: DamperParameters, bed: Pour, frequency: float, amplitude: float) -> float:
    """The fastest impact expected [m/s], for the time step: the relative speed a
    grain gains crossing the free height s (the headspace and a grain's size) at
    the wall's acceleration V ω, at most 2 V, plus a free fall over the hole's
    depth.

    Parameters
    ----------
    frequency : float
        f [Hz].
    amplitude : float
        The wall's V [m/s].
    """
    s = max(bed.headspace, 0.0) + bed.grain_diameter
    relative = min(2.0 * amplitude, math.sqrt(2.0 * amplitude * 2.0 * math.pi * frequency * s))
    return relative + math.sqrt(2.0 * p.gravity * p.hole_depth) + 1e-3


def _table(path: Path) -> list:
    if not path.exists():
        return []
    return [[float(x) for x in line.split()] for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")]


def measure_point(p: DamperParameters, bed: Pour, frequency: float, amplitude: float,
                  settings: DemSettings | None = None, keep: Path | None = None,
                  history: bool = False) -> DemPoint:
    """One pour's describing function at ``frequency`` [Hz] and the wall's velocity
    amplitude ``amplitude`` [m/s], from the poured ``bed`` (steps 2 and 3); a bed
    settled softer than ``settings.modulus`` (a ladder's stiffer rung) is first
    stiffened to it (:func:`stiffen`; the result's ``start``). With
    ``keep`` and ``history``, the folder also keeps every measured step's Σf
    (``history_<chunk>.txt``: step, Σf [N]), a synthetic shaker test's record."""
    s = settings or DemSettings()
    if not (frequency > 0 and amplitude > 0 and math.isfinite(frequency)
            and math.isfinite(amplitude)):
        raise DemError(f"frequency = {frequency!r}, amplitude = {amplitude!r}: both > 0")
    start = time.perf_counter()
    how = "settled"
    if bed.modulus is not None and bed.modulus < s.modulus:     # a ladder's stiffer rung
        bed, how = stiffen(p, s, bed), "stiffened"
    d, w = bed.grain_diameter, 2.0 * math.pi * frequency
    spc = s.steps_per_contact or steps_per_contact(p, s)
    speed = impact_speed(p, bed, frequency, amplitude)
    tc = hertz_contact_time(d, p.particle_density, s.modulus, s.poisson, speed)
    per_cycle = max(200, math.ceil((1.0 / frequency) / (tc / spc)))
    dt = (1.0 / frequency) / per_cycle
    m_p = particle_mass(p)
    gas = drag(replace(p, gas_drag=1)) if s.gas_on(p) else None
    point = dict(w=w, V=amplitude, per_cycle=per_cycle, first=True,
                 gas1=gas.linear / m_p if gas else 0.0,
                 gas2=gas.quadratic / m_p if gas else 0.0)
    hole, laws, lid = _hole(p), _laws(p, s), _lid(p, s)
    floor = ETA_FLOOR * m_p * w
    mass = bed.grains * p.particle_density * math.pi * d ** 3 / 6.0
    warmed, steps = s.warmup, s.warmup * per_cycle
    with _work_folder(keep, "dem-") as folder:
        (folder / "pour.restart").write_bytes(bed.restart)
        source, chunk = "pour.restart", 0
        while True:             # a measurement; again, after more warm-up, if not steady
            cycles, ends, overlaps, todo, first = [], [], [], s.cycles, chunk
            while True:
                tag = str(chunk)
                warm = s.warmup * per_cycle if chunk == 0 else 0
                log = run_engine(chunk_script(hole, laws, d, dt, lid, point, source,
                                              f"point{tag}.restart", warm, todo * per_cycle,
                                              tag, max(1, spc // 5), history),
                                 folder, s.mpi, f"chunk{tag}.in")
                steps += todo * per_cycle
                cycles += _table(folder / f"cycles_{tag}.txt")
                ends += _table(folder / f"ends_{tag}.txt")
                found = re.search(r"^OVERLAPS (\S+) (\S+) (\S+) (\S+)", log, re.M)
                overlaps.append([float(x) for x in found.groups()])
                point["first"], source = False, f"point{tag}.restart"
                if chunk > 0:
                    (folder / f"point{chunk - 1}.restart").unlink()
                c = [-describing(row, amplitude, w, mass, bed.mass_scale).real
                     for row in cycles]
                stats = series_statistics(c, floor, s.rel_error, s.cycles)
                target = s.rel_error * max(abs(stats.mean), floor)
                done = (stats.std_error <= target and not stats.drifting
                        and stats.used >= s.cycles)
                chunk += 1
                if done or len(cycles) >= s.max_cycles:
                    break
                todo = min(s.max_cycles - len(cycles),
                           max(s.cycles // 2, len(cycles) // 2, 2))
            result = condense(p, frequency, amplitude, bed, s, spc, dt, per_cycle, cycles,
                              ends, overlaps, stats, done, time.perf_counter() - start, lid)
            if result.steady or warmed + len(cycles) > s.max_warmup:
                break
            warmed += len(cycles)               # those cycles were warm-up after all
            if history:
                for k in range(first, chunk):
                    (folder / f"history_{k}.txt").unlink(missing_ok=True)
    return replace(result, warmup_cycles=warmed, steps=steps, start=how)


def run_point(p: DamperParameters, frequency: float, amplitude: float,
              settings: DemSettings | None = None, keep: Path | None = None,
              beds: list | None = None) -> DemPoint:
    """One DEM point: the describing function of the hole's powder at the wall's
    velocity amplitude ``amplitude`` [m/s] and ``frequency`` [Hz], on
    ``settings.pours`` pours (poured here unless ``beds`` gives them).

    Parameters
    ----------
    p : DamperParameters
        The hole and powder: diameter, depth, lid, packing, density, restitution,
        the two frictions, gravity, the gas [SI].
    frequency, amplitude : float
        f [Hz] and V [m/s].
    settings : DemSettings, optional
        Grain size, modulus, cycles, error asked, pours, ... (default
        :class:`DemSettings`).
    keep : path, optional
        A folder to keep LAMMPS's files in (one sub-folder per pour).
    beds : list of Pour, optional
        The pours to start from.
    """
    s = settings or DemSettings()
    if not (frequency > 0 and amplitude > 0):
        raise DemError(f"frequency = {frequency!r}, amplitude = {amplitude!r}: both > 0")
    check_grains(p, s)
    check_engine()
    if s.steps_per_contact is None:
        s = replace(s, steps_per_contact=steps_per_contact(p, s))
    if beds is None:
        beds = [pour(p, s, s.seed + k) for k in range(s.pours)]
    points = []
    for k, bed in enumerate(beds):
        where = None if keep is None else Path(keep) / f"pour{k}"
        points.append(measure_point(p, bed, frequency, amplitude, s, where))
    return combine(points)
