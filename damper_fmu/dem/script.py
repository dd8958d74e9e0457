"""The LAMMPS inputs of the DEM: the pour, one chunk of a point's cycles, a drop.

A size's grains are poured once (:func:`pour_script`, which ends in a binary
restart); every point of that size starts from that restart, and each point
runs in chunks of whole cycles (:func:`chunk_script`), each ending in a restart
the next chunk continues from, so that a point can run until its error is
small enough. The wall's motion v_w = V sin ωt is applied in the wall's frame:
the walls stay fixed and every grain feels the body force −m (g + a_w) (``fix
gravity`` with a time-varying magnitude), with a_w = V ω cos ωt. The gas's
porous piston (damper-model.md section 11) is a uniform acceleration of every
grain from the bed's mean velocity ū relative to the hole (in this frame, its
velocity): −(A H / m_p)(a ū + b |ū| ū).
"""

from __future__ import annotations

import math

__all__ = ["rest_energy", "contact_law", "pour_script", "stiffen_script", "chunk_script", "drop_script"]


def rest_energy(n: int, d: float, density: float, gravity: float) -> float:
    """The kinetic energy [J] below which ``n`` grains of diameter ``d`` [m] and
    ``density`` [kg/m³] count as at rest: their weight falling 1e-4 d, on average
    (``gravity`` [m/s²])."""
    return n * density * math.pi * d ** 3 / 6.0 * gravity * 1e-4 * d


def contact_law(modulus: float, poisson: float, restitution: float, friction: float) -> str:
    """Hertz with ``coeff_restitution`` damping (a binary impact rebounds with the
    restitution asked) and Mindlin friction.

    Parameters
    ----------
    modulus : float
        E [Pa].
    poisson : float
        ν [-].
    restitution : float
        e [-].
    friction : float
        μ [-].
    """
    return (f"hertz/material {modulus!r} {restitution!r} {poisson!r} damping "
            f"coeff_restitution tangential mindlin NULL 1.0 {friction!r}")


def _common(hole: dict, grains: str, walls: str, dt: float, d: float, lid: bool) -> str:
    """The contact laws, the walls and the integrator (also after a restart: fixes
    are not stored in it, their contact histories are, by fix ID)."""
    lid_fix = (f"fix lid all wall/gran granular {walls} zplane NULL {hole['depth']!r}\n"
               if lid else "")
    return f"""\
pair_style granular
pair_coeff * * {grains}
neighbor {0.2 * d!r} bin
neigh_modify delay 0 every 1 check yes
comm_modify vel yes
fix floor all wall/gran granular {walls} zplane 0.0 NULL
fix side all wall/gran granular {walls} zcylinder {hole['radius']!r}
{lid_fix}fix move all nve/sphere
timestep {dt!r}
"""


#: The spacing of a lattice start, in grain diameters (a simple cubic lattice of
#: solid fraction π/6/1.1³ = 0.39, every grain clear of its neighbours).
LATTICE_SPACING = 1.1


def lattice_column(n: int, d: float, radius: float) -> float:
    """The height [m] of a column of simple-cubic layers (spacing LATTICE_SPACING d,
    inside radius − 0.55 d) that holds ``n`` grains, with one layer to spare.

    Parameters
    ----------
    n : int
        Grains [-].
    d : float
        Their diameter [m].
    radius : float
        The hole's radius [m].
    """
    a = LATTICE_SPACING * d
    r = radius - 0.55 * d
    k = math.floor(r / a)
    per_layer = sum(1 for i in range(-k, k + 1) for j in range(-k, k + 1)
                    if (i * a) ** 2 + (j * a) ** 2 <= r * r)
    return (math.ceil(n / per_layer) + 1) * a


def pour_script(hole: dict, n: int, d: float, density: float, seed: int, laws: tuple,
                dt: float, trim_height: float | None, lattice: bool = False) -> str:
    """Pour ``n`` grains of diameter ``d`` into the open hole and let them settle (the
    run stops once their kinetic energy is tiny); with ``trim_height`` remove the
    grains whose centre is above it and settle again. Writes ``bed.txt`` (the
    grains' positions) and ``pour.restart``.

    The grains start at random places in a column at a solid fraction of 0.15,
    each clear of the others (LAMMPS checks each new grain against all the
    others: O(n²)), or, with ``lattice``, on a simple cubic lattice packed to the
    bed's height (:func:`lattice_column`), the grains beyond n removed at random
    and every grain displaced at random by up to ±0.04 d (O(n): a large bed, and
    a short fall).

    ``hole``: radius, depth [m]; ``laws``: (grain-grain, grain-wall) contact laws.

    Parameters
    ----------
    d : float
        The grains' diameter [m].
    density : float
        Their material's density [kg/m³].
    dt : float
        The step [s].
    trim_height : float or None
        The height above which grains are removed [m].
    """
    R, h, g = hole["radius"], hole["depth"], hole["gravity"]
    if lattice:
        column = lattice_column(n, d, R) + 2 * d
    else:
        column = max(h, n * math.pi * d ** 3 / 6.0 / (0.15 * math.pi * (R - d) ** 2)) + 2 * d
    settle = max(0.05, 4.0 * math.sqrt(2.0 * column / g))
    steps = math.ceil(settle / dt)
    still = rest_energy(n, d, density, g)
    check = max(1, math.ceil(0.002 / dt))
    trim = ""
    if trim_height is not None:
        trim = (f"region above block INF INF INF INF {trim_height!r} INF units box\n"
                f"delete_atoms region above\nrun {steps} upto\n")
    return f"""\
# The pour of damper_fmu.dem: {n} grains of {d!r} m
units si
atom_style sphere
atom_modify map array
boundary f f f
newton off
region box block {-R - d!r} {R + d!r} {-R - d!r} {R + d!r} {-d!r} {column + d!r} units box
create_box 1 box
region column cylinder z 0 0 {R - 0.55 * d!r} {0.55 * d!r} {column - 0.55 * d!r} units box
{_start(n, d, seed, column) if lattice else
 f"create_atoms 1 random {n} {seed} column overlap {1.02 * d!r} maxtry 1000 units box"}
set type 1 diameter {d!r} density {density!r}
{_common(hole, laws[0], laws[1], dt, d, False)}fix grav all gravity {g!r} vector 0 0 -1
compute ke all ke
variable ke equal c_ke
compute zmax all reduce max z
thermo_style custom step time c_ke c_zmax
thermo {max(1, steps // 10)}
thermo_modify lost error
fix still all halt {check} v_ke < {still!r} error continue
run {steps}
{trim}unfix still
print "POURED zmax=$(c_zmax:%.12g) ke=$(c_ke:%.12g)"
write_dump all custom bed.txt id x y z modify format float %.12g
write_restart pour.restart
print "DONE"
"""


def stiffen_script(hole: dict, stages: list, d: float, still: float, check: int) -> str:
    """Bring a bed poured with soft contacts to stiffer ones, a modulus at a time:
    from ``pour.restart``, each stage sets its contact laws and step and runs until
    the grains' kinetic energy is below ``still`` [J] (tested, and printed in the
    log, every ``check`` steps) or its step count is reached. Writes ``bed.txt`` and ``pour.restart``.

    A bed settled at E₀ holds its overlaps δ₀ ∝ E₀^(-2/3) (Hertz under the same
    weights); with E₁ at once they store E₁/E₀ times the bed's elastic energy,
    which throws the bed up (25 201 grains of 0.3 mm from 5·10⁷ to 5·10¹⁰ Pa rise
    at 0.24 m/s). A stage of a factor k releases (k − 1) times the last stage's
    elastic energy, itself k^(-2/3) of the one before: with k ≤ 10 each release is
    a small fraction of the grains' weight times their size.

    ``stages``: [(grain-grain law, grain-wall law, dt [s], steps)], softest first.

    Parameters
    ----------
    d : float
        The grains' diameter [m].
    still : float
        The kinetic energy [J] below which a stage ends.
    """
    parts = []
    for grains, walls, dt, steps in stages:
        parts.append(f"{_common(hole, grains, walls, dt, d, False)}"
                     f"fix still all halt {check} v_ke < {still!r} error continue\n"
                     f"run {steps}\nunfix still\n")
    return f"""\
# Stiffening a poured bed of damper_fmu.dem: {len(stages)} stages
read_restart pour.restart
fix grav all gravity {hole['gravity']!r} vector 0 0 -1
compute ke all ke
variable ke equal c_ke
compute zmax all reduce max z
thermo_style custom step time c_ke c_zmax
thermo {check}
thermo_modify lost error
{"".join(parts)}print "STIFFENED zmax=$(c_zmax:%.12g) ke=$(c_ke:%.12g)"
write_dump all custom bed.txt id x y z modify format float %.12g
write_restart pour.restart
print "DONE"
"""


def chunk_script(hole: dict, laws: tuple, d: float, dt: float, lid: bool, point: dict,
                 restart_in: str, restart_out: str, warmup_steps: int, steps: int,
                 tag: str, overlap_every: int, history: bool = False) -> str:
    """One chunk of a point: from ``restart_in`` (the pour, or the last chunk), run
    ``warmup_steps`` unmeasured, then ``steps`` measured (whole cycles), write
    ``restart_out``. Per cycle, ``cycles_<tag>.txt``: step, ⟨Σf cos ωt⟩, ⟨Σf sin ωt⟩
    (Σf the total force on the grains, body forces included: the walls' and the
    gas's force is Σf + M (g + a_w)), ⟨ū cos ωt⟩ (ū the grains' mean velocity:
    their momentum over M), ⟨KE⟩ and, with the gas, ⟨ū² (g₁ + g₂ |ū|)⟩ (the
    gas's dissipated power over M); at each cycle's end, ``ends_<tag>.txt``:
    step, KE, rotational KE, the grains' centre of mass z and v_z; in the log, the
    line OVERLAPS: the largest overlaps [m] sampled every ``overlap_every`` steps
    (grain-grain, floor, lid, side). With ``history``, ``history_<tag>.txt``: step
    and Σf at every measured step (a shaker test's force record, tests).

    ``point``: w [rad/s], V [m/s], per_cycle [steps], first (bool: time from 0),
    gas1, gas2 (A H a / m_p, A H b / m_p).

    Parameters
    ----------
    d, dt : float
        The grains' diameter [m] and the step [s].
    """
    R, h, g = hole["radius"], hole["depth"], hole["gravity"]
    w, V, n = point["w"], point["V"], point["per_cycle"]
    start = "reset_timestep 0 time 0.0\n" if point["first"] else ""
    gas = gas_power = ""
    if point["gas1"] or point["gas2"]:
        g1, g2 = point["gas1"], point["gas2"]
        gas = f"+vcm(all,z)*({g1!r}+{g2!r}*abs(vcm(all,z)))"
        gas_power = f"variable pg equal vcm(all,z)^2*({g1!r}+{g2!r}*abs(vcm(all,z)))\n"

    def drive(ramp: bool) -> str:
        # the first warm-up cycle ramps the drive up: no jolt at t = 0 to ring down
        up = "*ramp(0.0,1.0)" if ramp else ""        # 0 to 1 over that run
        return f"variable gm equal {g!r}+{V * w!r}*cos({w!r}*time){up}{gas}\n"

    first, warm = drive(warmup_steps > 0), ""
    if warmup_steps > 0:
        warm = f"run {min(n, warmup_steps)}\n" + drive(False)
        if warmup_steps > n:
            warm += f"run {warmup_steps - n}\n"
    # the largest of each overlap over the chunk: fix ave/histo's running maximum
    histograms = "".join(
        f"fix o{i} all ave/histo {overlap_every} 1 {overlap_every} 0 1 1 v_{name} mode scalar "
        "ave running\n" for i, name in enumerate(("ogrid", "ofloor", "olid", "oside"), 1))
    record = (f'fix hist all ave/time 1 1 1 c_fsum file history_{tag}.txt format " %.17g"\n'
              if history else "")
    return f"""\
# A chunk of a point of damper_fmu.dem: f = {w / (2 * math.pi)!r} Hz, V = {V!r} m/s
read_restart {restart_in}
{_common(hole, laws[0], laws[1], dt, d, lid)}{start}thermo_modify lost error
{first}fix grav all gravity v_gm vector 0 0 -1
compute ke all ke
compute er all erotate/sphere
compute fsum all reduce sum fz
variable fc equal c_fsum*cos({w!r}*time)
variable fn equal c_fsum*sin({w!r}*time)
variable pm equal vcm(all,z)*cos({w!r}*time)
{gas_power}variable zc equal xcm(all,z)
variable vc equal vcm(all,z)
compute zmin all reduce min z
compute zmax all reduce max z
variable rr atom sqrt(x*x+y*y)
compute rmax all reduce max v_rr
compute pd all pair/local dist
compute dmin all reduce min c_pd inputs local
variable ogrid equal {d!r}-c_dmin
variable ofloor equal {0.5 * d!r}-c_zmin
variable olid equal c_zmax+{0.5 * d - h!r}
variable oside equal c_rmax+{0.5 * d - R!r}
thermo {n}
{warm}{record}fix cyc all ave/time 1 {n} {n} v_fc v_fn v_pm c_ke{" v_pg" if gas else ""} file cycles_{tag}.txt format " %.17g"
fix ends all ave/time {n} 1 {n} c_ke c_er v_zc v_vc file ends_{tag}.txt format " %.17g"
{histograms}run {steps}
print "OVERLAPS $(f_o1[4]:%.9g) $(f_o2[4]:%.9g) $(f_o3[4]:%.9g) $(f_o4[4]:%.9g)"
write_restart {restart_out}
print "DONE"
"""


def _start(n: int, d: float, seed: int, column: float) -> str:
    """Grains on a jittered simple cubic lattice in the region ``column``: the lattice's
    points there, those beyond ``n`` deleted at random."""
    a = LATTICE_SPACING * d
    return (f"lattice sc {a!r}\n"
            f"create_atoms 1 region column units box\n"
            f"variable extra equal count(all)-{n}\n"
            f"if \"${{extra}} > 0\" then \"delete_atoms random count ${{extra}} yes all "
            f"NULL {seed}\"\n"
            f"displace_atoms all random {0.04 * d!r} {0.04 * d!r} {0.04 * d!r} {seed + 1} "
            "units box")


def drop_script(d: float, density: float, speed: float, law: str, dt: float,
                steps: int) -> str:
    """One grain arriving at ``speed`` on the floor, no gravity; prints its rebound
    velocity (REBOUND).

    Parameters
    ----------
    d : float
        The grain's diameter [m].
    density : float
        Its density [kg/m³].
    speed : float
        Its speed at the floor [m/s].
    dt : float
        The step [s].
    """
    return f"""\
units si
atom_style sphere
atom_modify map array
boundary f f f
comm_modify vel yes
region box block {-d!r} {d!r} {-d!r} {d!r} {-d!r} {3 * d!r} units box
create_box 1 box
create_atoms 1 single 0 0 {d!r} units box
set type 1 diameter {d!r} density {density!r}
velocity all set 0 0 {-speed!r} units box
pair_style granular
pair_coeff * * {law}
fix floor all wall/gran granular {law} zplane 0.0 NULL
fix move all nve/sphere
timestep {dt!r}
variable vz equal vz[1]
run {steps}
print "REBOUND $(v_vz:%.15g)"
print "DONE"
"""
