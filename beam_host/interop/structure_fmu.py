"""``python -m beam_host export --kind fmu``: the case's structure as Structure.fmu.

The empty structure (holes, no powder) is reduced to its modes below twice the
highest frequency of interest plus the static correction of the truncated ones
(:func:`beam_host.structures.reduction.reduce`, for forces and responses at the holes, the
measurement points and the excitation), and written into the FMU as
``resources/structure.json``: ω_k², Z = Tᵀ C0 T, and the holes', points' and
excitation's attachment vectors in that basis. Inside, :mod:`beam_host.structures.modal_step`
(standard library only) steps it exactly; the FMU's binaries are the damper
FMU's portable trampoline and pythonfmu's export library
(:func:`damper_fmu.packaging.build.stage_binaries`).
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
import scipy.linalg

from damper_fmu.packaging.build import BuildError, declare_capabilities, installed_pythonfmu, \
    stage_binaries, write_fmu
from damper_fmu.component import UNITS as DEFINED
from damper_fmu.component import state as state_module

from beam_host.structures import modal_step
from beam_host.structures.modal_step import ModalModel
from beam_host.structures.modal_data import modal_data

__all__ = ["MODEL", "build_structure_fmu"]

MODEL = "Structure"
SLAVE_MODULE = "nopd_structure_slave"
MODAL_MODULE = "nopd_structure_modal"
#: The damper's FMU-state module, shipped as the structure's own top-level module.
STATE_MODULE = "nopd_structure_state"
EXPORT_LIB = "libnopd_structure_pythonfmu.so"
#: The highest frequency of interest [Hz] when the case names none (run's sweep).
HERE = Path(modal_step.__file__).resolve().parent     # the structure's modules that ship
STATE = Path(state_module.__file__)
UNITS = {"F_": "N", "v_": "m/s", "a_": "m/s2", "rigid_mass_": "kg", "excitation_amplitude": "N",
         "excitation_frequency": "Hz", "frequency": "Hz", "energy": "J"}


def _stage(resources: Path, data: dict) -> None:
    resources.mkdir(parents=True)
    shutil.copy2(HERE / "structure_slave.py", resources / f"{SLAVE_MODULE}.py")
    shutil.copy2(HERE / "modal_step.py", resources / f"{MODAL_MODULE}.py")
    shutil.copy2(STATE, resources / f"{STATE_MODULE}.py")
    (resources / "slavemodule.txt").write_text(SLAVE_MODULE)
    runtime = resources / "pythonfmu"
    runtime.mkdir()
    for src in installed_pythonfmu().root.glob("*.py"):
        shutil.copy2(src, runtime / src.name)
    (resources / "structure.json").write_text(json.dumps(data))


def _model_description(resources: Path):
    from pythonfmu.builder import get_model_description

    name, root = get_model_description(resources / f"{SLAVE_MODULE}.py", SLAVE_MODULE, MODEL)
    if name != MODEL:
        raise BuildError(f"slave model name is {name!r}, expected {MODEL!r}")
    declare_capabilities(root)
    unit_defs = Element("UnitDefinitions")        # right after CoSimulation (schema order)
    for unit in sorted(set(UNITS.values())):
        SubElement(SubElement(unit_defs, "Unit", name=unit), "BaseUnit",
                   {k: str(v) for k, v in DEFINED[unit].items()})
    position = [c.tag for c in root].index("CoSimulation") + 1
    root.insert(position, unit_defs)
    for sv in root.find("ModelVariables"):
        real = sv.find("Real")
        if real is None:
            continue
        vname = sv.get("name")
        unit = next((u for prefix, u in UNITS.items() if vname.startswith(prefix)), None)
        if unit:
            real.set("unit", unit)
        if vname.startswith("rigid_mass_") or vname == "excitation_frequency":
            real.set("min", "0.0")
    structure = root.find("ModelStructure")
    for unknown in structure.find("Outputs"):
        unknown.set("dependencies", "")      # outputs change only in doStep
    initial = SubElement(structure, "InitialUnknowns")
    for unknown in structure.find("Outputs"):
        SubElement(initial, "Unknown", index=unknown.get("index"))
    return root


def shipped_transitions(data: dict, prepared) -> list:
    """exp(G h) (the first 2r rows, balanced) for each (h [s], frequency [Hz], rigid
    masses [kg]) of ``prepared``, by scipy, as ``structure.json`` ships them: the
    FMU then skips its pure-Python exponential for those (:meth:`ModalModel.ship`)."""
    out = []
    for h, frequency, masses in prepared:
        m = ModalModel(data["omega2"], data["damping"], data["holes"], data["points"],
                       data["excitation"], [float(x) for x in masses])
        omega = 2.0 * math.pi * float(frequency)          # as ModalModel.step computes it
        G = np.array(m.balanced_generator(omega))
        rows = scipy.linalg.expm(G * float(f"{h:.12g}"))[:2 * m.r]
        out.append({"h": float(h), "omega": omega, "masses": [float(x) for x in masses],
                    "rows": rows.tolist()})
    return out


def build_structure_fmu(case, out_dir, fmax: float | None = None, prepared=()) -> Path:
    """Write ``out_dir/Structure.fmu`` for ``case``'s structure; return its path.
    ``prepared``: (step [s], frequency [Hz], rigid masses [kg]) the FMU ships its
    step for (:func:`shipped_transitions`).

    Parameters
    ----------
    fmax : float, optional
        The modes kept up to this frequency [Hz].
    """
    data = modal_data(case, fmax)
    if prepared:
        data["transitions"] = shipped_transitions(data, prepared)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL}.fmu"
    with tempfile.TemporaryDirectory(prefix="nopd_structure_") as tmp:
        stage = Path(tmp) / "fmu"
        _stage(stage / "resources", data)
        xml = _model_description(stage / "resources")
        stage_binaries(stage, installed_pythonfmu(), True, MODEL, EXPORT_LIB, xml)
        return write_fmu(stage, xml, target)
