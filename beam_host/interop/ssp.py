"""``python -m beam_host export --kind ssp``: the whole rig as an SSP 1.0 system.

The archive holds ``SystemStructure.ssd`` and, in ``resources/``, the case's
``Structure.fmu`` (:mod:`beam_host.interop.structure_fmu`) and the damper FMU (one
file; with the case's table embedded under ``bed_model = 2``). Components:
``structure`` and ``damper_<hole>`` for each hole. Connections
(host-and-cosim.md section 8): ``structure.v_<hole>`` → ``damper_<hole>.velocity``,
``damper_<hole>.force`` → ``structure.F_<hole>`` and ``structure.frequency``
→ ``damper_<hole>.frequency``. Each component's parameters are bound inline
in one parameter set named :data:`PARAMETER_SET`: Ecos applies a set only when
named (``ecos simulate --path rig.ssp --parameterSet rig``); libcosim and
OMSimulator apply the bindings as they are. The structure carries the
excitation (``excitation_amplitude`` = the case's force, at the chosen
frequency) and, under the paper's model (``bed_model = 0``), each hole's
powder mass rigidly (``rigid_mass_<hole>``), as the host's loaded structure
does. The default experiment: 0 to ``stop_time``.
"""

from __future__ import annotations

import math
import tempfile
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from damper_fmu.packaging.build import BuildError, build
from damper_fmu.component import DamperParameters, particle_mass
from damper_fmu.packaging.fmu_file import FmuError, locate_fmu

from beam_host.errors import InputError
from beam_host.files import atomic_path
from beam_host.structures.modal_data import hole_names
from beam_host.interop.structure_fmu import build_structure_fmu

__all__ = ["PARAMETER_SET", "write_ssp", "rig_parameters"]

#: The name of the one parameter set every component's bindings carry.
PARAMETER_SET = "rig"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
FMU_TYPE = "application/x-fmu-sharedlibrary"


def rig_parameters(case, frequency: float) -> dict:
    """component -> {parameter: value} of the rig's SSP (module docstring).

    Parameters
    ----------
    frequency : float
        The excitation's frequency [Hz].
    """
    holes = hole_names(case)
    dampers = case.dampers
    structure = {"excitation_amplitude": float(case.force_amplitude),
                 "excitation_frequency": float(frequency)}
    for hole, p in zip(holes, dampers):
        structure[f"rigid_mass_{hole}"] = particle_mass(p) if p.bed_model == 0 else 0.0
    out = {"structure": structure}
    for hole, p in zip(holes, dampers):
        values = {n: getattr(p, n) for n in DamperParameters.names()}
        values["table_file"] = ""             # bed_model 2: the FMU's embedded table
        out[f"damper_{hole}"] = values
    return out


def _typed(value) -> tuple:
    if isinstance(value, str):
        return "String", value
    if isinstance(value, int) and not isinstance(value, bool):
        return "Integer", str(value)
    return "Real", repr(float(value))


def _component(elements, name: str, source: str, connectors, parameters: dict) -> None:
    comp = SubElement(elements, "ssd:Component", name=name, source=source, type=FMU_TYPE)
    conns = SubElement(comp, "ssd:Connectors")
    for cname, kind in connectors:
        SubElement(SubElement(conns, "ssd:Connector", name=cname, kind=kind), "ssc:Real")
    for pname, value in parameters.items():
        kind, _ = _typed(value)
        SubElement(SubElement(conns, "ssd:Connector", name=pname, kind="parameter"),
                   f"ssc:{kind}")
    bindings = SubElement(SubElement(comp, "ssd:ParameterBindings"), "ssd:ParameterBinding")
    pset = SubElement(SubElement(bindings, "ssd:ParameterValues"), "ssv:ParameterSet",
                      version="1.0", name=PARAMETER_SET)
    params = SubElement(pset, "ssv:Parameters")
    for pname, value in parameters.items():
        kind, text = _typed(value)
        SubElement(SubElement(params, "ssv:Parameter", name=pname), f"ssv:{kind}", value=text)


def system_description(case, values: dict, stop_time: float) -> Element:
    """SystemStructure.ssd of the rig (module docstring); ``values`` its
    :func:`rig_parameters`.

    Parameters
    ----------
    stop_time : float
        The default experiment's stop time [s].
    """
    holes = hole_names(case)
    root = Element("ssd:SystemStructureDescription", {f"xmlns:{k}": v for k, v in NS.items()},
                   version="1.0", name="nopd_rig")
    system = SubElement(root, "ssd:System", name="rig")
    elements = SubElement(system, "ssd:Elements")
    points = list(case.point_names)
    _component(elements, "structure", "resources/Structure.fmu",
               [(f"F_{h}", "input") for h in holes] + [("F_excitation", "input")]
               + [(f"v_{h}", "output") for h in holes] + [(f"a_{p}", "output") for p in points]
               + [("frequency", "output")], values["structure"])
    for h in holes:
        _component(elements, f"damper_{h}", "resources/ParticleDamper.fmu",
                   [("velocity", "input"), ("frequency", "input"), ("force", "output")],
                   values[f"damper_{h}"])
    connections = SubElement(system, "ssd:Connections")
    for h in holes:
        for start, sc, end, ec in (("structure", f"v_{h}", f"damper_{h}", "velocity"),
                                   (f"damper_{h}", "force", "structure", f"F_{h}"),
                                   ("structure", "frequency", f"damper_{h}", "frequency")):
            SubElement(connections, "ssd:Connection", startElement=start, startConnector=sc,
                       endElement=end, endConnector=ec)
    SubElement(root, "ssd:DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)))
    return root


def write_ssp(case, out, frequency: float = 11.5, stop_time: float = 2.0,
              fmu_path=None) -> Path:
    """Write the rig of ``case`` as the SSP archive ``out`` (module docstring).

    Parameters
    ----------
    case : Case
        The structure, its holes and their powder.
    out : path
        The archive, a file name ending in ``.ssp``.
    frequency : float
        The excitation's frequency, the structure's internal sine [Hz].
    stop_time : float
        The default experiment's stop time [s].
        (The structure's step is prepared for the case's ``step``: a master
        at that step starts at once; at another it computes exp(G h) first.)
    fmu_path : path, optional
        The damper FMU to put in the archive (default: the built one, checked;
        ``python -m damper_fmu build`` makes it). Under ``bed_model = 2`` a
        damper FMU with the case's table embedded is built instead.
    """
    out = Path(out)
    if out.suffix != ".ssp":
        raise InputError("out", str(out), "a file name ending in .ssp")
    for name, value in (("frequency", frequency), ("stop_time", stop_time)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(name, value, "> 0")
    table = case.damper.table_file if case.bed_model == 2 else None
    damper = None if table else locate_fmu(fmu_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="nopd_ssp_") as tmp:
        values = rig_parameters(case, frequency)
        masses = [values["structure"][f"rigid_mass_{h}"] for h in hole_names(case)]
        # exp(G h) at the case's step, shipped: a master at that step skips the
        # FMU's pure-Python exponential (a minute for a 50-hole plate)
        structure = build_structure_fmu(case, Path(tmp) / "structure",
                                        prepared=[(case.step, frequency, masses)])
        if table:
            try:
                damper = build(Path(tmp) / "damper", table=Path(table))
            except BuildError as err:
                raise FmuError(f"cannot build the damper FMU with table {table}: {err}") \
                    from None
        xml = parseString(tostring(system_description(case, values, stop_time), "UTF-8"))
        with atomic_path(out) as partial, \
                zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml.toprettyxml(encoding="UTF-8"))
            zf.write(structure, "resources/Structure.fmu")
            zf.write(damper, "resources/ParticleDamper.fmu")
    return out
