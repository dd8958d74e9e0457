"""Case files: merging a user's file over the default, reading and writing TOML.

A case file holds only what it changes: :func:`load_case` merges it over the
embedded default (:data:`beam_host.case.template.DEFAULT_CASE_TOML`) and parses
the result once; :func:`case_to_toml` writes the effective case back (what
``python -m beam_host case`` prints).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from beam_host.case.model import DAMPER_SHARED, Case, Hole, parameter_name
from beam_host.case.parse import parse_case
from beam_host.case.template import DEFAULT_CASE_TOML
from beam_host.errors import CaseError

__all__ = ["merge", "read_toml", "load_case", "default_case", "case_to_toml"]


def merge(base: dict, override: dict) -> dict:
    """``override`` over ``base``: tables merge key by key, everything else
    (numbers, strings, arrays such as [[holes]]) replaces."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def read_toml(path: Path) -> dict:
    """A TOML file as a table; a file that cannot be read or parsed is a CaseError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise CaseError("--case", str(path), f"cannot be read ({err.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError("--case", str(path), f"not valid TOML: {err}") from None


def load_case(path: Path | None = None) -> Case:
    """Read and validate a case file merged over the embedded default
    (:data:`DEFAULT_CASE_TOML`): a file needs to hold only what it changes.
    ``None`` gives the default itself.

    Parameters
    ----------
    path : path, optional
        The case file (TOML) [-]; ``None`` gives the embedded default.
    """
    data = tomllib.loads(DEFAULT_CASE_TOML)
    if path is None:
        return parse_case(data)
    return parse_case(merge(data, read_toml(path)), Path(path).resolve().parent)


def default_case() -> Case:
    """The embedded default case, the paper's rig (:data:`DEFAULT_CASE_TOML`): four
    10 × 12 mm holes, tungsten at packing 0.4, 1 N at P6."""
    return load_case(None)


def _hole_table(h: Hole, imported: bool) -> dict:
    where = dict(location=h.location) if imported else dict(position=h.position)
    own = {} if h.packing_ratio is None else dict(packing_ratio=h.packing_ratio)
    return dict(where, diameter=h.diameter, depth=h.depth, **own)


def case_to_toml(case: Case) -> str:
    """The effective case as TOML (what ``python -m beam_host case`` prints)."""
    import tomli_w

    b = case.beam
    data = {
        "beam": dict(length=b.length, width=b.width, thickness=b.thickness,
                     youngs_modulus=b.youngs_modulus, density=b.density, elements=b.elements),
        "holes": [_hole_table(h, case.imported) for h in case.holes],
        "particles": {"set": case.particle_set, "packing_ratio": case.packing_ratio},
        "damper": {key: getattr(case.damper, parameter_name(key)) for key in DAMPER_SHARED},
        "particle_sets": {k: dict(v) for k, v in case.particle_sets.items()},
        "damping": {"zeta": case.zeta, "modes": list(case.damping_modes)},
        "excitation": {"amplitude": case.force_amplitude, "point": case.excite_point},
        "simulation": {"step": case.step, "coupling": case.coupling, "backend": case.backend,
                       "rho_inf": case.rho_inf},
    }
    if case.point_masses:
        data["point_masses"] = [dict(position=m.position, mass=m.mass)
                                for m in case.point_masses]
    if case.imported:
        data["structure"] = case.structure.to_table()      # absolute paths
        data["measurement"] = {"points": list(case.point_names)}
    header = ("# Effective case (python -m beam_host case). Edit and pass with --case FILE;\n"
              "# a file needs to hold only what it changes. SI units: m, kg, s, N, Pa.\n")
    return header + tomli_w.dumps(data)
