"""A DEM point's result: its describing function, its errors and its checks
(:class:`DemPoint`), condensed from LAMMPS's per-cycle rows, and several pours of
one point combined (:func:`combine`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

__all__ = ["DemPoint", "describing", "condense", "combine", "OVERLAP_LIMIT",
           "STEADY_LIMIT", "POWER_LIMIT", "ETA_FLOOR"]

#: The largest overlap allowed, as a fraction of the grain diameter.
OVERLAP_LIMIT = 0.02
#: A steady state: the grains' energy changes by less than this fraction of the
#: energy dissipated over the measured cycles.
STEADY_LIMIT = 0.05
#: The walls' power from their forces and from the grains' momentum agree to this
#: fraction of the larger of the power and the reactive power's scale (below).
POWER_LIMIT = 0.01
#: The scale of c below which a bed counts as at rest, as eta = c / (m_p w).
ETA_FLOOR = 0.005


@dataclass
class DemPoint:
    """One DEM point's result (SI units); with several pours, their aggregate.

    Attributes
    ----------
    frequency : float
        f [Hz].
    velocity_amplitude : float
        The wall's V [m/s].
    gamma : float
        Γ = V ω / g [-].
    damping : float
        c, the describing function's real part [N·s/m].
    added_mass : float
        m_eff [kg].
    energy_per_cycle : float
        π c V² / ω [J].
    std_error : float
        c's batch-means standard error [N·s/m].
    grain_diameter : float
        d of the simulated grains [m].
    grain_mass : float
        One grain's mass [kg].
    bed_height : float
        The poured bed's top [m].
    bulk_packing : float
        Its solid fraction [-].
    headspace : float
        Hole depth − bed height [m].
    overlap_grains, overlap_walls : float
        The largest overlaps, grain-grain and grain-wall, over d [-].
    wall_power : float
        The walls' mean power into the grains, from their forces [W].
    momentum_power : float
        The same from the grains' momentum, −⟨a_w P⟩ [W].
    gas_power : float
        The gas's mean dissipated power [W].
    energy_change : float
        The grains' energy change over the measured cycles [J].
    energy_dissipated : float
        The energy dissipated over them [J].
    drift : float
        c's relative change over the window [-].
    lag1 : float
        The lag-1 autocorrelation of the per-cycle c [-].
    time_step : float
        The step [s].
    wall_time : float
        The run's time [s].
    mass_scale : float
        The powder's mass over the simulated grains' [-].
    rel_error : float
        The error asked, a fraction of c [-].
    modulus : float or None
        The contact law's Young's modulus [Pa].
    start : str
        How the point's bed met its modulus: "settled" (poured or stiffened to it
        before), "stiffened" (a softer bed, a ladder's softest rung's, stiffened
        to it in stages for this point: damper_fmu.dem.run.stiffen), "" unknown (a
        run from before the stiffer rungs were stiffened: it switched at once).
    """

    frequency: float
    velocity_amplitude: float
    gamma: float
    damping: float
    added_mass: float
    energy_per_cycle: float
    std_error: float
    bed_rests: bool
    grains: int
    grain_diameter: float
    grain_mass: float
    bed_height: float
    bulk_packing: float
    headspace: float
    overlap_grains: float
    overlap_walls: float
    wall_power: float          # the walls' mean power into the grains, from the forces [W]
    momentum_power: float      # the same from the grains' momentum, -<a_w P> [W]
    gas_power: float           # the gas's mean dissipated power [W]
    energy_change: float       # the grains' energy over the measured cycles [J]
    energy_dissipated: float   # over the measured cycles [J]
    cycle_damping: list = field(default_factory=list)
    cycles: int = 0            # measured cycles (the last pour's)
    discarded: int = 0         # of them dropped as a drifting start
    period: int = 1            # detected period [cycles]
    block: int = 1             # batch length of the error [cycles]
    drift: float = 0.0         # relative change of c over the window
    drifting: bool = False
    lag1: float = 0.0          # lag-1 autocorrelation of the per-cycle c
    converged: bool = True     # the error asked was reached without drift
    pours: int = 1
    pour_damping: list = field(default_factory=list)
    pour_std_error: list = field(default_factory=list)
    steps_per_contact: int = 0
    time_step: float = 0.0
    steps: int = 0
    wall_time: float = 0.0
    mass_scale: float = 1.0    # the powder's mass over the simulated grains'
    rel_error: float = 0.02    # the error asked
    warmup_cycles: int | None = None   # cycles run before the measured ones (None: unknown)
    modulus: float | None = None       # the contact law's Young's modulus [Pa]
    start: str = ""                    # "settled", "stiffened" or "" (unknown: at once)

    @property
    def unsteadiness(self) -> float:
        """The grains' energy change over the measured cycles, over the energy they
        dissipated there (or over what η = ETA_FLOOR would dissipate, for a bed at
        rest, which dissipates next to nothing) [-]."""
        floor = math.pi * ETA_FLOOR * self.grains * self.grain_mass * self.mass_scale \
            * self.velocity_amplitude ** 2 * (self.cycles - self.discarded)
        return abs(self.energy_change) / max(self.energy_dissipated, floor)

    @property
    def steady(self) -> bool:
        """Whether the energy changed by less than STEADY_LIMIT of the dissipation."""
        return self.unsteadiness < STEADY_LIMIT

    def problems(self) -> list:
        """What makes this point doubtful (the dem command prints each as a warning)."""
        out = []
        if self.headspace < 0.0:
            out.append(f"the poured bed stood {-1e3 * self.headspace:.2f} mm above the hole's "
                       "depth and the lid pressed it down: use a smaller --grain-diameter or a "
                       "lower packing_ratio")
        worst = max(self.overlap_grains, self.overlap_walls)
        if worst >= OVERLAP_LIMIT:
            out.append(f"overlap {100 * worst:.1f} % of d >= {100 * OVERLAP_LIMIT:g} %: "
                       "raise --modulus")
        if not self.steady:
            warm = "" if self.warmup_cycles is None else \
                f" after {self.warmup_cycles} warm-up cycles"
            out.append(f"not steady{warm}: the energy changed by "
                       f"{100 * self.unsteadiness:.1f} % of the energy dissipated: raise "
                       "--max-warmup")
        if self.drifting:
            out.append(f"c drifts by {100 * self.drift:.0f} % over the last {self.cycles - self.discarded} "
                       f"cycles at the cap of {self.cycles}: more --max-cycles")
        elif not self.converged:
            out.append(f"std error {self.std_error:.3g} N s/m is above the {100 * self.rel_error:g} "
                       f"% asked at the cap of {self.cycles} cycles: more --max-cycles")
        scale = max(abs(self.wall_power), abs(self.momentum_power))
        if scale > 0 and abs(self.wall_power - self.momentum_power) > POWER_LIMIT * scale \
                and not self.bed_rests:
            out.append(f"the walls' power from their forces ({self.wall_power:.4g} W) and from "
                       f"the grains' momentum ({self.momentum_power:.4g} W) differ by more "
                       f"than {100 * POWER_LIMIT:g} %")
        return out

    def to_dict(self) -> dict:
        return dict(asdict(self), problems=self.problems(), steady=self.steady)


def describing(row: list, amplitude: float, w: float, mass: float, scale: float) -> complex:
    """D = F₁ / V₁ of one cycle's row (see :func:`damper_fmu.dem.script.chunk_script`):
    F = −(Σf + M (g + a_w)) and, over whole cycles of samples, ⟨cos⟩ = ⟨sin cos⟩ = 0,
    ⟨cos²⟩ = 1/2, so ⟨F cos⟩ = −⟨Σf cos⟩ − M V ω / 2 and ⟨F sin⟩ = −⟨Σf sin⟩.

    Parameters
    ----------
    row : list
        One cycle's row.
    amplitude : float
        V [m/s].
    w : float
        ω [rad/s].
    mass : float
        The simulated grains' mass M [kg].
    scale : float
        The powder's mass over M [-].
    """
    f_cos = -(row[1] + 0.5 * mass * amplitude * w)
    f_sin = -row[2]
    return 2.0 * scale * (f_cos - 1j * f_sin) / (-1j * amplitude)


def condense(p, f, V, bed, s, spc, dt, per_cycle, cycles, ends, overlaps, stats, done,
             wall, lid: bool) -> DemPoint:
    """The point's describing function and checks from LAMMPS's per-cycle rows:
    ``cycles`` and ``ends`` as :func:`damper_fmu.dem.script.chunk_script` writes
    them; the first of ``ends`` is the start of the measurement."""
    w, d, scale = 2.0 * math.pi * f, bed.grain_diameter, bed.mass_scale
    grain_mass = p.particle_density * math.pi * d ** 3 / 6.0
    total = bed.grains * grain_mass
    rows = np.array(cycles)[stats.discarded:]
    D = np.array([describing(r, V, w, total, scale) for r in rows])
    added = float((-D.imag / w).mean())
    period = 1.0 / f
    # the grains' energy at the cycle ends (v_w = 0 there: the same frame energy)
    e = [scale * (r[1] + r[2] + p.gravity * total * r[3]) for r in ends]
    first = stats.discarded
    change = e[-1] - e[first] if len(e) > first + 1 else 0.0
    wall_power = float(scale * V * rows[:, 2].mean())
    momentum_power = float(-scale * V * w * total * rows[:, 3].mean())
    dissipated = wall_power * period * len(rows) - change
    olap = np.array(overlaps)
    walls = olap[:, [1, 2, 3]] if lid else olap[:, [1, 3]]
    c = float(stats.mean)
    ke = rows[:, 4]
    all_c = [-describing(r, V, w, total, scale).real for r in cycles]
    return DemPoint(
        frequency=f, velocity_amplitude=V, gamma=V * w / p.gravity, damping=c,
        added_mass=added, energy_per_cycle=math.pi * c * V * V / w,
        std_error=float(stats.std_error), bed_rests=bool(ke.max() < 1e-3 * 0.5 * total * V * V),
        grains=bed.grains, grain_diameter=d, grain_mass=grain_mass, bed_height=bed.bed_height,
        bulk_packing=bed.bulk_packing, headspace=bed.headspace,
        overlap_grains=max(0.0, float(olap[:, 0].max())) / d,
        overlap_walls=max(0.0, float(walls.max())) / d,
        wall_power=wall_power, momentum_power=momentum_power,
        gas_power=float(scale * total * rows[:, 5].mean()) if rows.shape[1] > 5 else 0.0,
        energy_change=change,
        energy_dissipated=dissipated, cycle_damping=[float(x) for x in all_c],
        cycles=len(cycles), discarded=stats.discarded, period=stats.period,
        block=stats.block, drift=stats.drift, drifting=stats.drifting, lag1=stats.lag1,
        converged=bool(done), pours=1, pour_damping=[c], pour_std_error=[float(stats.std_error)],
        steps_per_contact=spc, time_step=dt, steps=(s.warmup + len(cycles)) * per_cycle,
        wall_time=wall, mass_scale=scale, rel_error=s.rel_error)


def combine(points: list) -> DemPoint:
    """One point from its pours: the mean c and m_eff; std_error² = (the mean of
    their squared errors + their spread's variance) / N, so that it holds the
    pour-to-pour spread; the checks' worst, the costs summed."""
    if len(points) == 1:
        return points[0]
    n = len(points)
    c = np.array([q.damping for q in points])
    se = np.array([q.std_error for q in points])
    error = math.sqrt((float((se ** 2).mean()) + float(c.var(ddof=1))) / n)
    first = points[0]
    mean = float(c.mean())
    return replace(
        first, damping=mean, added_mass=float(np.mean([q.added_mass for q in points])),
        energy_per_cycle=math.pi * mean * first.velocity_amplitude ** 2
        / (2 * math.pi * first.frequency),
        std_error=error, bed_rests=all(q.bed_rests for q in points),
        bed_height=float(np.mean([q.bed_height for q in points])),
        bulk_packing=float(np.mean([q.bulk_packing for q in points])),
        headspace=min(q.headspace for q in points),
        overlap_grains=max(q.overlap_grains for q in points),
        overlap_walls=max(q.overlap_walls for q in points),
        wall_power=float(np.mean([q.wall_power for q in points])),
        momentum_power=float(np.mean([q.momentum_power for q in points])),
        gas_power=float(np.mean([q.gas_power for q in points])),
        energy_change=max((q.energy_change for q in points), key=abs),
        energy_dissipated=min(q.energy_dissipated for q in points),
        drift=max(q.drift for q in points), drifting=any(q.drifting for q in points),
        converged=all(q.converged for q in points), pours=n,
        pour_damping=[q.damping for q in points],
        pour_std_error=[q.std_error for q in points],
        steps=sum(q.steps for q in points), wall_time=sum(q.wall_time for q in points))
