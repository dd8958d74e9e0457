"""``python -m beam_host ssp-check rig.ssp``: the rig's SSP in every FMI master
installed here, each against the host's co-simulation of the same coupling
scheme (host-and-cosim.md section 8).

The reference is the host's exact modal step with an FMI master's fixed-step
(Jacobi) coupling (:mod:`beam_host.experiments.time_history`), run on what the archive holds:
the structure's data inside its Structure.fmu, the rigid masses, excitation
and damper parameters of its SSV set, and its own damper FMU. The masters,
each in a process of its own:

- ``ecos``: Ecos's command line (from the ecospy wheel), ``--parameterSet``;
  its CSV has 6 decimals, so its tolerance is half a printed unit besides;
- ``ecospy``: Ecos's Python API, the set named, stepped one step at a time;
- ``libcosim``: libcosimpy, which applies the bindings as they are;
- ``container``: the FMU Manipulation Toolbox's container of the whole
  system (one FMU: the structure and a damper per hole, linked inside, the
  parameters as start values), run by fmpy.

A master that is not installed is skipped with the reason. Each run's
deviation is the largest difference from the host over the run, relative to
the largest value of that output, over every output compared (the
structure's accelerations and hole velocities, the dampers' forces).
"""

from __future__ import annotations

import json
import logging
import math
import shutil
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from damper_fmu.component import DamperParameters

from beam_host.dampers import open_bank
from beam_host.errors import InputError
from beam_host.solvers.exact_modal import ExactModal, exact_loop

__all__ = ["MASTERS", "TOLERANCE", "PRINTED", "SspSystem", "MasterRun", "SspCheck",
           "read_ssp", "host_reference", "run_master", "ssp_check", "ecos_binary"]

MASTERS = ("ecos", "ecospy", "libcosim", "container")
#: Relative deviation allowed from the host: the masters run the same FMUs in the
#: same order; what differs is exp(Gh) (the FMU's pure-Python Padé against
#: scipy's, ~1e-13 apart) and a master's own time arithmetic.
TOLERANCE = 1e-9
#: Ecos's CSV prints 6 decimals (std::to_string): half a unit of the last one.
PRINTED = 5e-7
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


@dataclass(frozen=True)
class SspSystem:
    """The rig an SSP archive holds (written by ``export --kind ssp``).

    Attributes
    ----------
    path : Path
    parameters : dict
        component -> {parameter: value}, the SSV set's bindings.
    structure : dict
        The structure's data (Structure.fmu's ``resources/structure.json``).
    holes, points : tuple of str
    frequency, amplitude, stop_time : float
        [Hz], [N], [s].
    parameter_set : str
        The set's name (Ecos applies a set only when named).
    """

    path: Path
    parameters: dict
    structure: dict
    holes: tuple
    points: tuple
    frequency: float
    amplitude: float
    stop_time: float
    parameter_set: str

    def outputs(self) -> list:
        """(component, variable) compared: accelerations, hole velocities, forces."""
        return ([("structure", f"a_{p}") for p in self.points]
                + [("structure", f"v_{h}") for h in self.holes]
                + [(f"damper_{h}", "force") for h in self.holes])


@dataclass(frozen=True)
class MasterRun:
    """One master's run; ``values`` (steps, outputs) at t = h, 2h, ..., n h, or
    None with ``skipped`` (not installed) or ``failed`` saying why; ``seconds`` its
    wall time [s]."""

    master: str
    values: np.ndarray | None
    seconds: float
    skipped: str | None = None
    failed: str | None = None


@dataclass(frozen=True)
class SspCheck:
    """The host's reference and every master's run of one archive; time first.

    Attributes
    ----------
    time : ndarray (n,)
        t = h ... n h [s].
    outputs : tuple of (component, variable)
    reference : ndarray (n, outputs)
        The host's exact modal step, Jacobi coupling.
    runs : tuple of MasterRun
    step : float
        [s].
    """

    time: np.ndarray
    outputs: tuple
    reference: np.ndarray
    runs: tuple
    step: float

    def deviation(self, run: MasterRun) -> float:
        """max over outputs of max_t |run - host| / max_t |host| (NaN if skipped)."""
        if run.values is None:
            return math.nan
        scale = np.maximum(np.max(np.abs(self.reference), axis=0), np.finfo(float).tiny)
        return float(np.max(np.max(np.abs(run.values - self.reference), axis=0) / scale))

    def allowed(self, run: MasterRun) -> np.ndarray:
        """(outputs,) the absolute difference allowed from the host: TOLERANCE of the
        output's largest value, and Ecos's CSV printing besides."""
        scale = np.max(np.abs(self.reference), axis=0)
        return TOLERANCE * scale + (PRINTED if run.master == "ecos" else 0.0)

    def same(self, run: MasterRun) -> bool:
        """Every output of ``run`` within :meth:`allowed` of the host at every step."""
        return bool(np.all(np.abs(run.values - self.reference) <= self.allowed(run)))

    def passed(self) -> bool:
        """No master failed, and every run was within its tolerance (skipped ones aside)."""
        return all(r.failed is None and (r.values is None or self.same(r)) for r in self.runs)


def _typed(elem) -> object:
    kind, text = elem.tag.split("}")[1], elem.get("value")
    return float(text) if kind == "Real" else int(text) if kind == "Integer" else text


def read_ssp(path) -> SspSystem:
    """The rig in ``path`` (an archive of ``export --kind ssp``); InputError otherwise."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("SystemStructure.ssd"))
            with zipfile.ZipFile(zf.open("resources/Structure.fmu")) as inner:
                structure = json.loads(inner.read("resources/structure.json"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as err:
        raise InputError("ssp", str(path), f"an archive of export --kind ssp ({err})") from None
    parameters, sets = {}, set()
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        values = parameters.setdefault(comp.get("name"), {})
        for pset in comp.iter(f"{{{NS['ssv']}}}ParameterSet"):
            sets.add(pset.get("name"))
        for p in comp.iter(f"{{{NS['ssv']}}}Parameter"):
            values[p.get("name")] = _typed(list(p)[0])
    holes = tuple(structure["hole_names"])
    missing = [n for n in ["structure"] + [f"damper_{h}" for h in holes] if n not in parameters]
    if missing or len(sets) != 1:
        raise InputError("ssp", str(path), "the rig of export --kind ssp (components structure "
                         "and damper_<hole>, one parameter set)"
                         + (f"; missing {', '.join(missing)}" if missing else ""))
    experiment = root.find(f"{{{NS['ssd']}}}DefaultExperiment")
    s = parameters["structure"]
    return SspSystem(path, parameters, structure, holes, tuple(structure["point_names"]),
                     float(s["excitation_frequency"]), float(s["excitation_amplitude"]),
                     float(experiment.get("stopTime")) if experiment is not None else 2.0,
                     sets.pop())


def host_reference(system: SspSystem, step: float, steps: int, workdir: Path) -> np.ndarray:
    """(steps, outputs): the host's exact modal step, Jacobi coupling, with the
    archive's own damper FMU and parameters (t = h ... steps h)."""
    with zipfile.ZipFile(system.path) as zf:
        damper = Path(workdir) / "ParticleDamper.fmu"
        damper.write_bytes(zf.read("resources/ParticleDamper.fmu"))
    s = system.parameters["structure"]
    masses = [s[f"rigid_mass_{h}"] for h in system.holes]
    sets = []
    for h in system.holes:
        p = dict(system.parameters[f"damper_{h}"])
        if p.get("table_file") == "":
            del p["table_file"]                # the embedded table, as in the archive
        sets.append(DamperParameters(**p))
    with open_bank("fmu", tuple(sets), system.frequency, damper) as bank:
        model = ExactModal(system.structure, masses)
        acc, hv, fd = exact_loop(model, bank, system.amplitude, system.frequency, steps,
                                 step, "jacobi")
    return np.hstack([acc, hv, fd])[1:]


def ecos_binary(folder: Path) -> Path:
    """Ecos's command-line master from the ecospy wheel, copied into ``folder`` and
    made executable (the wheel ships it without the execute bit)."""
    import ecospy

    src = Path(ecospy.__file__).parent / "binaries"
    dst = Path(folder) / "ecos-bin"
    dst.mkdir(exist_ok=True)
    for name in ("ecos", "libecosc.so", "proxyfmu"):
        shutil.copy2(src / name, dst / name)
        (dst / name).chmod((dst / name).stat().st_mode | stat.S_IXUSR)
    return dst / "ecos"


ECOSPY = textwrap.dedent("""
    import json, sys
    from ecospy import EcosSimulation
    ssp, h, n, pset, wanted, out = sys.argv[1:7]
    names = [f"{c}::{v}" for c, v in json.loads(wanted)]
    sim = EcosSimulation(step_size=float(h), ssp_path=ssp)
    sim.init(parameter_set=pset)
    rows = []
    for _ in range(int(n)):
        sim.step(1)
        rows.append([sim.get_real(x) for x in names])
    sim.terminate()
    sim.free()
    json.dump(rows, open(out, "w"))
""")

LIBCOSIM = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    ssp, h, n, pset, wanted, out = sys.argv[1:7]
    n = int(n)
    ex = CosimExecution.from_ssp_file(ssp, step_size=round(float(h) * 1e9))
    observer = CosimObserver.create_time_series(buffer_size=n + 1)
    ex.add_observer(observer=observer)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {c: {v.name.decode(): v.reference for v in ex.slave_variables(i)}
            for c, i in index.items()}
    wanted = [(index[c], refs[c][v]) for c, v in json.loads(wanted)]
    for i, r in wanted:
        observer.start_time_series(i, r, CosimVariableType.REAL)
    ex.step(n)
    columns = []
    for i, r in wanted:
        _, steps, values = observer.time_series_real_samples(i, r, from_step=1, sample_count=n)
        assert list(steps) == list(range(1, n + 1)), (steps[:3], len(steps))
        columns.append(values)
    json.dump([list(row) for row in zip(*columns)], open(out, "w"))
""")

CONTAINER = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu
    fmu, h, n, names, out = sys.argv[1:6]
    names, h, n = json.loads(names), float(h), int(n)
    res = simulate_fmu(fmu, step_size=h, output_interval=h, stop_time=(n + 0.5) * h,
                       output=names, fmi_type="CoSimulation")
    rows = [[float(r[x]) for x in names] for r in res[1:n + 1]]
    json.dump(rows, open(out, "w"))
""")


def _python(script: str, args, out: Path, timeout: float) -> np.ndarray:
    done = subprocess.run([sys.executable, "-c", script, *map(str, args), str(out)],
                          capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"exit {done.returncode}: {last[-500:]}")
    return np.array(json.loads(out.read_text()), dtype=float)


def _ecos(system: SspSystem, step: float, steps: int, work: Path, timeout: float):
    exe = ecos_binary(work)
    run = work / "ecos-run"
    run.mkdir()
    done = subprocess.run([str(exe), "simulate", "--path", str(system.path.resolve()),
                           "--stepSize", repr(step), "--stopTime", repr(step * (steps + 0.5)),
                           "--parameterSet", system.parameter_set],
                          cwd=run, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        last = ((done.stdout + done.stderr).strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"exit {done.returncode}: {last[-500:]}")
    import csv

    with open(run / f"{system.path.stem}.csv") as fh:
        table = list(csv.reader(fh, skipinitialspace=True))
    col = {name.split("[")[0].strip(): i for i, name in enumerate(table[0])}
    return np.array([[float(row[col[f"{c}::{v}"]]) for c, v in system.outputs()]
                     for row in table[2:steps + 2]])


def container_description(system: SspSystem, step: float) -> dict:
    """The toolbox's JSON description of the rig as one container: an FMU entry
    per component (the damper file under each hole's name), the SSD's links,
    the SSV set as start values, the compared outputs exposed."""
    fmus = ["structure.fmu"] + [f"damper_{h}.fmu" for h in system.holes]
    links, start = [], []
    for h in system.holes:
        d = f"damper_{h}.fmu"
        links += [["structure.fmu", f"v_{h}", d, "velocity"],
                  [d, "force", "structure.fmu", f"F_{h}"],
                  ["structure.fmu", "frequency", d, "frequency"]]
    for comp, values in system.parameters.items():
        for name, value in values.items():
            start.append([f"{comp}.fmu", name, value if isinstance(value, str) else repr(value)])
    outputs = [[f"{c}.fmu", v, f"{c}_{v}"] for c, v in system.outputs()]
    return {"name": "rig_container.fmu", "step_size": step, "auto_link": False,
            "auto_input": False, "auto_output": False, "fmu": fmus,
            "path": {f"damper_{h}.fmu": "ParticleDamper.fmu" for h in system.holes},
            "link": links, "start": start, "output": outputs}


def build_container(system: SspSystem, step: float, work: Path) -> Path:
    """The toolbox container of the rig in ``work`` (its FMUs unpacked there)."""
    from fmu_manipulation_toolbox.assembly import Assembly

    with zipfile.ZipFile(system.path) as zf:
        for name in ("Structure.fmu", "ParticleDamper.fmu"):
            (work / ("structure.fmu" if name == "Structure.fmu" else name)).write_bytes(
                zf.read(f"resources/{name}"))
    desc = work / "rig_container.json"
    desc.write_text(json.dumps(container_description(system, step), indent=1))
    # the toolbox reports every output left unconnected, as warnings: dozens of lines
    log = logging.getLogger("fmu_manipulation_toolbox")
    level, log.level = log.level, logging.ERROR
    try:
        Assembly(desc.name, fmu_directory=work).make_fmu()
    finally:
        log.setLevel(level)
    return work / "rig_container.fmu"


def run_master(master: str, system: SspSystem, step: float, steps: int, work: Path,
               timeout: float = 1800.0) -> MasterRun:
    """``master`` (one of :data:`MASTERS`) on ``system``: ``steps`` steps of ``step``."""
    import importlib.util

    need = {"ecos": "ecospy", "ecospy": "ecospy", "libcosim": "libcosimpy",
            "container": "fmu_manipulation_toolbox"}[master]
    if importlib.util.find_spec(need) is None:
        return MasterRun(master, None, 0.0, f"{need} is not installed")
    work = Path(work) / master
    work.mkdir(parents=True)
    start = time.perf_counter()
    try:
        values = _run(master, system, step, steps, work, timeout)
    except Exception as err:            # a master's failure is the check's finding, not a crash
        return MasterRun(master, None, time.perf_counter() - start,
                         failed=f"{type(err).__name__}: {err}")
    if values.shape != (steps, len(system.outputs())):
        return MasterRun(master, None, time.perf_counter() - start,
                         failed=f"{values.shape[0]} steps of output, {steps} expected")
    return MasterRun(master, values, time.perf_counter() - start)


def _run(master: str, system: SspSystem, step: float, steps: int, work: Path,
         timeout: float) -> np.ndarray:
    wanted = json.dumps(system.outputs())
    if master == "ecos":
        return _ecos(system, step, steps, work, timeout)
    if master == "container":
        fmu = build_container(system, step, work)
        names = json.dumps([f"{c}_{v}" for c, v in system.outputs()])
        return _python(CONTAINER, [fmu, repr(step), steps, names], work / "out.json", timeout)
    script = ECOSPY if master == "ecospy" else LIBCOSIM
    return _python(script, [system.path.resolve(), repr(step), steps, system.parameter_set,
                            wanted], work / "out.json", timeout)


def ssp_check(ssp, step: float = 1e-4, stop_time: float | None = None,
              masters=MASTERS) -> SspCheck:
    """Run the archive ``ssp`` in each of ``masters`` and the host (module docstring).

    Parameters
    ----------
    ssp : path
        An archive of ``export --kind ssp``.
    step : float
        The communication step [s].
    stop_time : float, optional
        [s] (default: the archive's default experiment).
    masters : sequence of str
        Out of :data:`MASTERS`.
    """
    unknown = [m for m in masters if m not in MASTERS]
    if unknown:
        raise InputError("masters", ",".join(unknown), f"out of {', '.join(MASTERS)}")
    if not (math.isfinite(step) and step > 0):
        raise InputError("step", step, "> 0 [s]")
    system = read_ssp(ssp)
    stop = system.stop_time if stop_time is None else float(stop_time)
    if not (math.isfinite(stop) and stop >= step):
        raise InputError("stop_time", stop, f">= step ({step!r} s)")
    steps = int(round(stop / step))
    with tempfile.TemporaryDirectory(prefix="nopd_ssp_check_") as tmp:
        reference = host_reference(system, step, steps, Path(tmp))
        runs = tuple(run_master(m, system, step, steps, Path(tmp)) for m in masters)
    return SspCheck(step * np.arange(1, steps + 1), tuple(system.outputs()), reference, runs,
                    step)
