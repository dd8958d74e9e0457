"""The powder by DEM: one hole's grains in LAMMPS, condensed to a describing function
(damper-model.md section 10).

A point (frequency f, velocity amplitude V) is one LAMMPS run, in three stages:

1. **Pour.** N grains are placed at random in the cylinder and fall under
   gravity onto the floor until they rest. N comes from the packing (the solid
   volume α_s π D² h / 4 in grains of diameter d; a coarse-grained d keeps
   the solid fraction and the fill). The bed's height, its bulk solid fraction
   and the headspace above it are measured, and then the lid (if the hole has
   one) closes at the hole's depth.
2. **Vibrate in the wall's frame.** The walls stay fixed and each grain
   gets the body force -m (g + a_w(t)), with a_w = V ω cos ωt for the wall's
   velocity v_w = V sin ωt. This is the same motion as moving the walls,
   without moving the geometry. Warm-up cycles come first.
3. **Measure, cycle by cycle.** The walls' force on the grains is the total
   force on the grains (contacts between grains cancel) minus the body
   forces. The force on the structure, F, is its negative. Its first Fourier
   coefficient over each cycle, F₁, gives D = F₁ / V₁ with V₁ = -iV (the
   e^{-iωt} convention of :func:`damper_fmu.bed.describing_function`):
   c = -Re D, m_eff = -Im D / ω. A bed moving with the wall has c = 0 and
   m_eff = m_p.

Checks on every point:

- c V²/2 against the walls' mean power into the grains (sign and frame);
- steady state: the grains' mechanical energy changes over the measured
  cycles by less than 5 % of the energy dissipated;
- the statistical error of c, from the spread over the cycles;
- the largest overlap between grains, and between a grain and a wall.

The contacts are Hertzian, with LAMMPS's ``coeff_restitution`` damping. That
damping makes a binary or wall impact rebound with the restitution asked, at
any impact speed. Tangential forces follow Mindlin (grain-grain and grain-wall
friction as the powder's). The modulus may be softer than the material's
for speed, as long as the overlaps stay below 2 % of d.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .model import DamperParameters, bed_height

__all__ = ["DemSettings", "DemPoint", "DemError", "find_lammps", "engine_version",
           "grain_count", "check_grains", "run_point", "drop_restitution", "input_script", "OVERLAP_LIMIT", "STEADY_LIMIT", "TABLE_COLUMNS"]

#: The largest overlap allowed, as a fraction of the grain diameter.
OVERLAP_LIMIT = 0.02
#: A steady state: the grains' energy changes by less than this fraction of the
#: energy dissipated over the measured cycles.
STEADY_LIMIT = 0.05
#: table.csv's columns (damper-model.md section 10), then this tool's extras.
TABLE_COLUMNS = ("frequency", "velocity_amplitude", "gamma", "damping", "added_mass",
                 "energy_per_cycle", "std_error", "bed_rests")


#: How coarse grains fill the hole (DemSettings.fill).
FILLS = ("mass", "height")


class DemError(RuntimeError):
    """A DEM run that could not be done: no engine, an engine error, a bad setting."""


@dataclass(frozen=True)
class DemSettings:
    """How a DEM point is run.

    Parameters
    ----------
    grain_diameter : float, optional
        The simulated grains' diameter d [m] (coarse-graining); default the
        powder's own ``particle_diameter``.
    modulus : float
        Young's modulus of grains and walls in the contact law [Pa]; softer than
        the material's for a longer time step (the overlaps are reported).
    poisson : float
        Poisson's ratio [-].
    cycles : int
        Measured cycles [-].
    warmup : int
        Cycles before the measurement [-].
    steps_per_contact : int
        Time steps per Hertzian contact's duration at the wall's speed [-].
    seed : int
        The pour's random seed [-].
    mpi : int
        MPI ranks for the run (1: no MPI launcher) [-].
    lid : bool or None
        Close the hole at its depth; None: as the parameters' ``lid`` says.
    grains : int, optional
        The number of grains, instead of the packing's (a test's single grain).
    fill : str
        "mass" keeps the powder's mass (the packing's grain count); "height"
        pours as many, then removes the grains above the real powder's bed
        height (:func:`damper_fmu.model.bed_height`) and scales the forces by
        the mass removed (``DemPoint.mass_scale``): for coarse grains that
        pack too loosely to fit, or to keep the real headspace.
    """

    grain_diameter: float | None = None
    modulus: float = 5e7
    poisson: float = 0.3
    cycles: int = 8
    warmup: int = 4
    steps_per_contact: int = 150
    seed: int = 12345
    mpi: int = 1
    lid: bool | None = None
    grains: int | None = None
    fill: str = "mass"

    def __post_init__(self):
        checks = [("grain_diameter", self.grain_diameter is None or self.grain_diameter > 0,
                   "> 0 [m]"), ("modulus", self.modulus > 0, "> 0 [Pa]"),
                  ("poisson", 0 <= self.poisson < 0.5, "0 <= poisson < 0.5"),
                  ("cycles", self.cycles >= 2, "an integer >= 2"),
                  ("warmup", self.warmup >= 0, "an integer >= 0"),
                  ("steps_per_contact", self.steps_per_contact >= 10, "an integer >= 10"),
                  ("mpi", self.mpi >= 1, "an integer >= 1"),
                  ("grains", self.grains is None or self.grains >= 1, "an integer >= 1"),
                  ("fill", self.fill in FILLS, " or ".join(map(repr, FILLS)))]
        for name, ok, allowed in checks:
            if not ok:
                raise DemError(f"{name} = {getattr(self, name)!r}: {allowed}")


@dataclass
class DemPoint:
    """One DEM point's result (SI units)."""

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
    wall_power: float
    energy_change: float
    energy_dissipated: float
    cycle_damping: list = field(default_factory=list)
    time_step: float = 0.0
    steps: int = 0
    wall_time: float = 0.0
    mass_scale: float = 1.0      # the powder's mass over the simulated grains' (fill "height")

    def problems(self) -> list:
        """What makes this point doubtful: overlaps of 2 % of d or more (a modulus too
        soft), not a steady state (the grains' energy changed by 5 % or more of
        the energy dissipated over the measured cycles), or a poured bed above the
        hole's depth (the lid pressed it down: not the packing asked)."""
        out = []
        if self.headspace < 0.0:
            out.append(f"the poured bed stood {-1e3 * self.headspace:.2f} mm above the hole's "
                       "depth and the lid pressed it down: use a smaller --grain-diameter or a "
                       "lower packing_ratio")
        worst = max(self.overlap_grains, self.overlap_walls)
        if worst >= OVERLAP_LIMIT:
            out.append(f"overlap {100 * worst:.1f} % of d >= {100 * OVERLAP_LIMIT:g} %: "
                       "raise --modulus")
        if self.energy_dissipated > 0 and \
                abs(self.energy_change) >= STEADY_LIMIT * self.energy_dissipated:
            out.append(f"not steady: the energy changed by "
                       f"{100 * abs(self.energy_change) / self.energy_dissipated:.1f} % of "
                       "the energy dissipated: more --warmup cycles")
        return out

    def row(self) -> list:
        """table.csv's row."""
        return [self.frequency, self.velocity_amplitude, self.gamma, self.damping,
                self.added_mass, self.energy_per_cycle, self.std_error, int(self.bed_rests)]

    def to_dict(self) -> dict:
        return dict(asdict(self), problems=self.problems())


def find_lammps() -> Path:
    """The LAMMPS executable: ``lmp`` beside this Python (the PyPI ``lammps`` wheel,
    ``pip install -e ".[dem]"``), else on PATH."""
    here = Path(sys.executable).parent / "lmp"
    if here.is_file() and os.access(here, os.X_OK):
        return here
    found = shutil.which("lmp")
    if found is None:
        raise DemError("LAMMPS not found: no 'lmp' beside this Python nor on PATH "
                       "(install it with: pip install -e \".[dem]\")")
    return Path(found)


def engine_version(lmp: Path | None = None) -> str:
    """LAMMPS's version line (e.g. 'LAMMPS 22 Jul 2025 - Update 4')."""
    lmp = lmp or find_lammps()
    out = subprocess.run([str(lmp), "-h"], capture_output=True, text=True, timeout=60,
                         env=_environment(lmp)).stdout
    for line in out.splitlines():
        if "Large-scale Atomic/Molecular" in line:
            return "LAMMPS " + line.split(" - ", 1)[1].strip()
    return "LAMMPS (unknown version)"


def _environment(lmp: Path) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["PATH"] = f"{Path(lmp).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def solid_volume_fraction(p: DamperParameters) -> float:
    """The hole's solid volume fraction: α_p, or the fill ratio times φ_b."""
    return p.packing_ratio if p.packing_definition == 0 else p.packing_ratio * p.bulk_packing


def grain_count(p: DamperParameters, diameter: float) -> int:
    """Grains of ``diameter`` [m] holding the hole's solid volume (at least 1)."""
    volume = solid_volume_fraction(p) * math.pi * p.hole_diameter ** 2 * p.hole_depth / 4.0
    return max(1, round(volume / (math.pi * diameter ** 3 / 6.0)))


def hertz_contact_time(diameter: float, density: float, modulus: float, poisson: float,
                       speed: float) -> float:
    """The duration [s] of a Hertzian impact of a grain on a wall of the same material
    at ``speed`` [m/s]: 2.87 (m*² / (R* E*² v))^(1/5), m* = m, R* = d/2."""
    m = density * math.pi * diameter ** 3 / 6.0
    e_star = modulus / (2.0 * (1.0 - poisson ** 2))      # grain on an equal wall
    return 2.87 * (m * m / (0.5 * diameter * e_star ** 2 * speed)) ** 0.2


def check_grains(p: DamperParameters, s: DemSettings) -> None:
    """Refuse grains that do not fit the hole (DemError naming the diameter)."""
    d = s.grain_diameter or p.particle_diameter
    if d >= 0.5 * p.hole_diameter or d >= 0.5 * p.hole_depth:
        raise DemError(f"grain_diameter = {d!r}: below half the hole's diameter and depth "
                       f"({p.hole_diameter!r} x {p.hole_depth!r} m)")


def _plan(p: DamperParameters, frequency: float, amplitude: float, s: DemSettings) -> dict:
    check_grains(p, s)
    d = s.grain_diameter or p.particle_diameter
    w = 2.0 * math.pi * frequency
    n = s.grains or grain_count(p, d)
    lid = (p.lid == 1) if s.lid is None else s.lid
    # the fastest impacts: the wall's speed plus a free fall over the headspace
    speed = 2.0 * amplitude + math.sqrt(2.0 * p.gravity * p.hole_depth) + 1e-3
    tc = hertz_contact_time(d, p.particle_density, s.modulus, s.poisson, speed)
    per_cycle = max(200, math.ceil((2.0 * math.pi / w) / (tc / s.steps_per_contact)))
    dt = (1.0 / frequency) / per_cycle
    return dict(d=d, n=n, lid=lid, dt=dt, per_cycle=per_cycle, w=w)


def input_script(p: DamperParameters, frequency: float, amplitude: float, s: DemSettings,
                 plan: dict) -> str:
    """The LAMMPS input of one point (the files it writes are in its working folder)."""
    d, n, dt = plan["d"], plan["n"], plan["dt"]
    R, h, g = 0.5 * p.hole_diameter, p.hole_depth, p.gravity
    # pour from a column tall enough for the grains at a solid fraction of 0.15
    column = max(h, n * math.pi * d ** 3 / 6.0 / (0.15 * math.pi * (R - d) ** 2)) + 2 * d
    contact = (f"hertz/material {s.modulus!r} {{e}} {s.poisson!r} "
               f"damping coeff_restitution tangential mindlin NULL 1.0 {{mu}}")
    grains = contact.format(e=p.restitution, mu=p.particle_friction)
    walls = contact.format(e=p.restitution, mu=p.wall_friction)
    settle = max(0.05, 4.0 * math.sqrt(2.0 * column / g))
    settle_steps = math.ceil(settle / dt)
    lid = (f"fix lid all wall/gran granular {walls} zplane NULL {h!r}\n"
           if plan["lid"] else "")
    trim = ""
    if s.fill == "height":           # down to the real powder's bed, then settle again
        cut = bed_height(p) - 0.5 * d
        trim = (f"region above block INF INF INF INF {cut!r} INF units box\n"
                f"delete_atoms region above\nrun {max(1, settle_steps // 4)}\n")
    lines = f"""\
# One DEM point of damper_fmu.dem: {n} grains, f = {frequency!r} Hz, V = {amplitude!r} m/s
units si
atom_style sphere
atom_modify map array
boundary f f f
comm_modify vel yes
newton off
region box block {-R - d!r} {R + d!r} {-R - d!r} {R + d!r} {-d!r} {column + d!r} units box
create_box 1 box
region column cylinder z 0 0 {R - 0.55 * d!r} {0.55 * d!r} {column - 0.55 * d!r} units box
create_atoms 1 random {n} {s.seed} column overlap {1.02 * d!r} maxtry 1000 units box
set type 1 diameter {d!r} density {p.particle_density!r}
pair_style granular
pair_coeff * * {grains}
neighbor {0.2 * d!r} bin
neigh_modify delay 0 every 1 check yes
fix floor all wall/gran granular {walls} zplane 0.0 NULL
fix side all wall/gran granular {walls} zcylinder {R!r}
fix move all nve/sphere
timestep {dt!r}
variable g equal {g!r}
variable fb atom -mass*v_g
fix body all addforce 0.0 0.0 v_fb
compute ke all ke
compute zmax all reduce max z
compute zmin all reduce min z
variable rr atom sqrt(x*x+y*y)
compute rmax all reduce max v_rr
thermo_style custom step time c_ke c_zmax
thermo {max(1, settle_steps // 10)}
thermo_modify lost error
run {settle_steps}
print "POURED zmax=$(c_zmax:%.12g) ke=$(c_ke:%.12g)"
{trim}write_dump all custom bed.txt id x y z modify format float %.12g
{lid}"""
    return lines + _vibrate_script(p, amplitude, s, plan)


def _vibrate_script(p: DamperParameters, amplitude: float, s: DemSettings, plan: dict) -> str:
    """The input's second part: the wall's motion as body forces, the measurement."""
    d, per_cycle, h, R = plan["d"], plan["per_cycle"], p.hole_depth, 0.5 * p.hole_diameter
    return f"""\
# vibrate in the wall's frame
reset_timestep 0 time 0.0
variable w equal {plan['w']!r}
variable vw equal {amplitude!r}*sin(v_w*time)
variable aw equal {amplitude!r}*v_w*cos(v_w*time)
variable fb atom -mass*(v_g+v_aw)
unfix body
fix body all addforce 0.0 0.0 v_fb
compute fsum all reduce sum fz
variable mtot equal mass(all)
variable fw equal c_fsum+v_mtot*(v_g+v_aw)
variable fs equal -v_fw
variable fc equal v_fs*cos(v_w*time)
variable fn equal v_fs*sin(v_w*time)
variable pw equal v_fw*v_vw
variable mz atom mass*z
compute mzs all reduce sum v_mz
variable mvz atom mass*vz
compute pzs all reduce sum v_mvz
compute pd all pair/local dist
compute dmin all reduce min c_pd inputs local
variable ogrid equal {d!r}-c_dmin
variable ofloor equal {0.5 * d!r}-c_zmin
variable olid equal c_zmax+{0.5 * d - h!r}
variable oside equal c_rmax+{0.5 * d - R!r}
run {s.warmup * per_cycle}
fix cyc all ave/time 1 {per_cycle} {per_cycle} v_fc v_fn v_pw c_ke file cycles.txt format " %.15g"
fix ends all ave/time {per_cycle} 1 {per_cycle} c_ke c_mzs c_pzs file ends.txt format " %.15g"
fix olap all ave/time 5 1 5 v_ogrid v_ofloor v_olid v_oside file overlaps.txt format " %.6g"
thermo {per_cycle}
run {s.cycles * per_cycle}
print "DONE"
"""


def _table(path: Path) -> list:
    rows = []
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            rows.append([float(x) for x in line.split()])
    return rows


def _run_engine(script: str, folder: Path, s: DemSettings) -> str:
    lmp = find_lammps()
    (folder / "in.dem").write_text(script)
    cmd = [str(lmp), "-in", "in.dem", "-log", "log.lammps", "-screen", "none", "-nocite"]
    if s.mpi > 1:
        launcher = shutil.which("mpiexec", path=_environment(lmp)["PATH"])
        if launcher is None:
            raise DemError(f"mpi = {s.mpi}: no mpiexec beside {lmp}")
        cmd = [launcher, "-n", str(s.mpi)] + cmd
    done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True,
                          env=_environment(lmp))
    log = (folder / "log.lammps").read_text() if (folder / "log.lammps").exists() else ""
    if done.returncode != 0 or "DONE" not in log:
        errors = [line for line in log.splitlines() + done.stderr.splitlines()
                  if "ERROR" in line]
        raise DemError("LAMMPS failed: " + (errors[0] if errors else
                                             (done.stderr.strip() or "no output")[-300:]))
    return log


def _overfull(folder: Path, p: DamperParameters, plan: dict) -> DemError | None:
    """The reason a failed run failed, if its poured bed did not fit under the lid."""
    log = folder / "log.lammps"
    found = re.search(r"POURED zmax=([-+0-9.eE]+) ", log.read_text()) if log.exists() else None
    if found is None or not plan["lid"]:
        return None
    d, top = plan["d"], float(found.group(1)) + 0.5 * plan["d"]
    if top <= p.hole_depth:
        return None
    return DemError(f"the poured bed of {plan['n']} grains of {1e3 * d:g} mm reaches "
                    f"{1e3 * top:.2f} mm, above the hole's depth {1e3 * p.hole_depth:g} mm: "
                    f"at packing_ratio = {p.packing_ratio!r} they do not fit under the lid "
                    "(coarse grains pack looser in a narrow hole); use a smaller "
                    "--grain-diameter, or a lower packing_ratio")


def run_point(p: DamperParameters, frequency: float, amplitude: float,
              settings: DemSettings | None = None, keep: Path | None = None) -> DemPoint:
    """One DEM point: the describing function of the hole's powder at the wall's
    velocity amplitude ``amplitude`` [m/s] and ``frequency`` [Hz].

    Parameters
    ----------
    p : DamperParameters
        The hole and powder: diameter, depth, lid, packing, density, restitution,
        the two frictions, gravity [SI].
    frequency : float
        f [Hz].
    amplitude : float
        V [m/s], the wall's velocity amplitude.
    settings : DemSettings, optional
        Grain size, modulus, cycles, ... (default :class:`DemSettings`).
    keep : path, optional
        A folder to keep LAMMPS's input and outputs in (default: a temporary one,
        removed).
    """
    s = settings or DemSettings()
    if not (frequency > 0 and amplitude > 0):
        raise DemError(f"frequency = {frequency!r}, amplitude = {amplitude!r}: both > 0")
    plan = _plan(p, frequency, amplitude, s)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="dem-") as tmp:
        folder = Path(keep) if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        try:
            _run_engine(input_script(p, frequency, amplitude, s, plan), folder, s)
        except DemError as err:
            raise _overfull(folder, p, plan) or err from None
        cycles, ends = _table(folder / "cycles.txt"), _table(folder / "ends.txt")
        overlaps = _table(folder / "overlaps.txt")
        bed = [float(line.split()[3]) for line in
               (folder / "bed.txt").read_text().splitlines()[9:] if line.strip()]
    return _condense(p, frequency, amplitude, s, plan, cycles, ends, overlaps, bed,
                     time.perf_counter() - start)


def _condense(p, frequency, amplitude, s, plan, cycles, ends, overlaps, bed, wall) -> DemPoint:
    """The point's describing function, errors and checks from LAMMPS's tables:
    ``cycles`` one row per cycle (step, <F cos ωt>, <F sin ωt>, <F_w v_w>, <KE>),
    ``ends`` the cycle ends (step, KE, Σ m z, Σ m v_z)."""
    import numpy as np

    w, V, d = plan["w"], amplitude, plan["d"]
    n = len(bed)                                        # the grains kept (fill "height")
    scale = plan["n"] / n                               # the powder's mass over theirs
    period = 1.0 / frequency
    c = np.array([row[1] for row in cycles]), np.array([row[2] for row in cycles])
    F1 = 2.0 * scale * (c[0] - 1j * c[1])               # per cycle, for the powder's mass
    D = F1 / (-1j * V)
    damping, added = -D.real, -D.imag / w
    power = scale * np.array([row[3] for row in cycles])
    grain_mass = p.particle_density * math.pi * d ** 3 / 6.0
    total = n * grain_mass
    # mechanical energy at the cycle ends (phase 0: v_w = 0, the same wall position)
    energy = [scale * (row[1] + p.gravity * row[2]) for row in ends]
    # the energy just before the measurement: the first end is a cycle in
    change = energy[-1] - energy[0] if len(energy) > 1 else 0.0
    work = float(power[1:].sum() * period) if len(energy) > 1 else float(power.sum() * period)
    dissipated = work - change
    top = max(bed) + 0.5 * d
    bulk = n * math.pi * d ** 3 / 6.0 / (math.pi * p.hole_diameter ** 2 / 4.0 * top)
    ke = np.array([row[4] for row in cycles])
    olap = np.array(overlaps)[:, 1:] if overlaps else np.zeros((1, 4))
    walls = olap[:, 1:3] if plan["lid"] else olap[:, 1:2]
    walls = np.concatenate([walls, olap[:, 3:4]], axis=1)
    mean_c = float(damping.mean())
    return DemPoint(
        frequency=frequency, velocity_amplitude=V, gamma=V * w / p.gravity,
        damping=mean_c, added_mass=float(added.mean()),
        energy_per_cycle=math.pi * mean_c * V * V / w,
        std_error=float(damping.std(ddof=1) / math.sqrt(len(damping))),
        bed_rests=bool(ke.max() < 1e-3 * 0.5 * total * V * V),
        grains=n, grain_diameter=d, grain_mass=grain_mass, bed_height=top,
        bulk_packing=bulk, headspace=p.hole_depth - top,
        overlap_grains=max(0.0, float(olap[:, 0].max())) / d,
        overlap_walls=max(0.0, float(walls.max())) / d,
        wall_power=float(power.mean()), energy_change=change, energy_dissipated=dissipated,
        cycle_damping=[float(x) for x in damping], time_step=plan["dt"],
        steps=(s.warmup + s.cycles) * plan["per_cycle"], wall_time=wall, mass_scale=scale)


def drop_restitution(p: DamperParameters, speed: float,
                     settings: DemSettings | None = None) -> float:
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
        Grain size, modulus, steps per contact (default :class:`DemSettings`).
    """
    s = settings or DemSettings()
    d = s.grain_diameter or p.particle_diameter
    tc = hertz_contact_time(d, p.particle_density, s.modulus, s.poisson, speed)
    dt = tc / s.steps_per_contact
    steps = math.ceil((0.5 * d / speed + 3.0 * tc) / dt)
    contact = (f"hertz/material {s.modulus!r} {p.restitution!r} {s.poisson!r} "
               f"damping coeff_restitution tangential mindlin NULL 1.0 {p.wall_friction!r}")
    script = f"""\
units si
atom_style sphere
atom_modify map array
boundary f f f
comm_modify vel yes
region box block {-d!r} {d!r} {-d!r} {d!r} {-d!r} {3 * d!r} units box
create_box 1 box
create_atoms 1 single 0 0 {d!r} units box
set type 1 diameter {d!r} density {p.particle_density!r}
velocity all set 0 0 {-speed!r} units box
pair_style granular
pair_coeff * * {contact}
fix floor all wall/gran granular {contact} zplane 0.0 NULL
fix move all nve/sphere
timestep {dt!r}
variable vz equal vz[1]
run {steps}
print "REBOUND $(v_vz:%.15g)"
print "DONE"
"""
    with tempfile.TemporaryDirectory(prefix="dem-drop-") as tmp:
        log = _run_engine(script, Path(tmp), s)
    line = next(x for x in log.splitlines() if x.startswith("REBOUND"))
    return float(line.split()[1]) / speed
