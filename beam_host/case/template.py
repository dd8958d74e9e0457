"""The embedded default case: the paper's rig as a case file.

The beam and its holes as printed; every damper default and its words come from
the damper's parameter table (:data:`damper_fmu.component.PARAMETER_INFO`), so
that the case file and the FMU's model description state them once.
"""

from __future__ import annotations

from damper_fmu.component import PARAMETER_INFO, DamperParameters

from beam_host.case.model import DAMPER_SHARED, SET_FIELDS, SET_OPTIONAL, parameter_name

__all__ = ["DEFAULT_CASE_TOML"]

DEFAULT_CASE_TOML_TEMPLATE = """\
# The paper's rig (Lei & Wu, section 3). Lengths m, masses kg, SI throughout.
[beam]
length = 1.0            # clamped at x = 0
width = 0.04
thickness = 0.015       # bending in the thin direction, I = b t^3 / 12
youngs_modulus = 67e9
density = 2750.0
elements = 40           # Euler-Bernoulli Hermite elements

# Holes drilled into the top face; the removed aluminium leaves the beam's
# mass, the loss of bending stiffness is neglected. A hole may hold its own
# packing_ratio (it then overrides [particles]' for that hole).
[[holes]]
position = 0.92
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.94
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.96
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.98
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[particles]
set = "tungsten"        # tungsten | steel (see [particle_sets])
packing_ratio = {packing_ratio}

{damper_section}
[particle_sets.tungsten]
{tungsten}

[particle_sets.steel]            # the paper: the diameter "increased from 0.3 mm to 1 mm"
particle_density = 7858.0
particle_diameter = 1e-3
restitution = 0.55
particle_friction = 0.4
wall_friction = 0.35
particle_modulus = 2.1e11
particle_poisson = 0.29

# Rayleigh damping of the empty beam: zeta at two of its modes.
[damping]
zeta = 0.003
modes = [1, 4]

# Harmonic force F0 sin(2 pi f t) at measurement point P<point>.
[excitation]
amplitude = 1.0
point = 6

[simulation]
step = 1e-4             # communication step [s] of time-domain runs
coupling = "implicit"   # implicit | explicit | monolithic (the reference: backend inprocess)
backend = "fmu"         # fmu | inprocess
rho_inf = 0.9           # generalized-alpha high-frequency radius; 1 = Newmark average acceleration

# Point masses (none by default), e.g. a 0.5 kg shaker armature at the tip:
# [[point_masses]]
# position = 1.0
# mass = 0.5
"""


def _toml_value(value) -> str:
    return f'"{value}"' if isinstance(value, str) else repr(value)


def _default_lines(names) -> str:
    """``key = default   # description`` for each of ``names``: the default and the
    words from the damper's parameter table (:data:`damper_fmu.component.model.PARAMETER_INFO`),
    so that the case file and the FMU's model description state them once."""
    defaults = DamperParameters()
    lines = []
    for name in names:
        field_name = parameter_name(name)
        info = PARAMETER_INFO[field_name]
        unit = f" [{info.unit}]" if info.unit not in ("", "1") else ""
        words = ("bed_model 2's describing-function CSV (python -m damper_fmu dem's "
                 "table.csv), relative to this file" if name == "table" else info.description)
        lines.append(f"{name} = {_toml_value(getattr(defaults, field_name))}"
                     f"    # {words}{unit}")
    return "\n".join(lines)


def _default_toml() -> str:
    defaults = DamperParameters()
    damper = ("# Damper parameters shared by every hole (FMU parameter names).\n[damper]\n"
              + _default_lines(DAMPER_SHARED) + "\n")
    return DEFAULT_CASE_TOML_TEMPLATE.format(
        packing_ratio=defaults.packing_ratio, hole_diameter=defaults.hole_diameter,
        hole_depth=defaults.hole_depth, damper_section=damper,
        tungsten=_default_lines(SET_FIELDS + SET_OPTIONAL))


#: The paper's rig as a case file: the beam and its holes as printed, every damper
#: default generated from :class:`damper_fmu.component.model.DamperParameters`.
DEFAULT_CASE_TOML = _default_toml()
