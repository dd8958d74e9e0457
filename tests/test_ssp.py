"""The rig as an SSP (host-and-cosim.md section 8): `export --kind ssp` writes the
structure FMU and one damper per hole, connected, with one named parameter set;
Ecos runs it from env -i and gives, step for step, what a Jacobi loop over the
same FMUs in fmpy gives (Ecos's fixed-step algorithm: step every component,
then pass every output on).

libcosim (through libcosimpy) and ecospy (Ecos's Python API, the set named)
run the same archive, its bindings applied, and end where the same loop ends.

Not yet here (issue 19): the toolbox container, the host's own
co-simulation with the exact modal step as the reference, and the bouncing
bed's steady amplitude.
"""

from __future__ import annotations

import csv
import io
import json
import math
import subprocess
import sys
import tempfile
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from beam_host.case import default_case
from beam_host.ssp import PARAMETER_SET, write_ssp
from damper_fmu.fmi import ExtractedFmu, FmuInstance
from test_fmu_foreign import ecos_binary

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
STEP, STEPS = 1e-4, 150
#: Ecos prints values with std::to_string: 6 decimals.
PRINTED = 5e-7


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    return write_ssp(default_case(), tmp_path_factory.mktemp("ssp") / "rig.ssp",
                     frequency=11.5, stop_time=STEP * STEPS)


def _system(ssp: Path):
    with zipfile.ZipFile(ssp) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    comps = {}
    for c in root.iter(f"{{{NS['ssd']}}}Component"):
        values, sets = {}, set()
        for pset in c.iter(f"{{{NS['ssv']}}}ParameterSet"):
            sets.add(pset.get("name"))
        for p in c.iter(f"{{{NS['ssv']}}}Parameter"):
            typed = list(p)[0]
            kind, text = typed.tag.split("}")[1], typed.get("value")
            values[p.get("name")] = float(text) if kind == "Real" else \
                int(text) if kind == "Integer" else text
        comps[c.get("name")] = (c.get("source"), values, sets)
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in root.iter(f"{{{NS['ssd']}}}Connection")]
    return comps, conns


def test_the_ssp_holds_the_rig(rig):
    comps, conns = _system(rig)
    case = default_case()
    holes = [f"H{i + 1}" for i in range(len(case.holes))]
    assert set(comps) == {"structure"} | {f"damper_{h}" for h in holes}, sorted(comps)
    assert all(sets == {PARAMETER_SET} for _, _, sets in comps.values()), \
        "every component's bindings in the one named set"
    assert len(conns) == 3 * len(holes), conns
    for h in holes:
        for c in (("structure", f"v_{h}", f"damper_{h}", "velocity"),
                  (f"damper_{h}", "force", "structure", f"F_{h}"),
                  ("structure", "frequency", f"damper_{h}", "frequency")):
            assert c in conns, f"missing connection {c}"
    structure = comps["structure"][1]
    from damper_fmu.model import DamperParameters, particle_mass
    m_p = particle_mass(DamperParameters(packing_ratio=case.packing_ratio))
    assert structure["rigid_mass_H1"] == pytest.approx(m_p, rel=1e-15), \
        "the paper's model: the powder's mass rigid at the hole, as the host's loaded beam"
    assert structure["excitation_amplitude"] == case.force_amplitude
    assert comps["damper_H1"][1]["packing_ratio"] == case.packing_ratio


#: What the masters' tests compare: the tip, a hole, a damper, two parameters.
OUTPUTS = [("structure", "a_P6"), ("structure", "v_H1"), ("damper_H1", "force"),
           ("damper_H4", "velocity"), ("structure", "rigid_mass_H1"),
           ("structure", "excitation_amplitude")]


@pytest.fixture(scope="module")
def loop(rig) -> list:
    """The Jacobi loop's rows of OUTPUTS (t = 0, h, ..., STEPS h), once per module."""
    return _jacobi(rig, OUTPUTS)


def _jacobi(ssp: Path, outputs) -> list:
    """The SSP's system in fmpy: initialise with the bindings, pass the outputs on,
    then per step: step every component, pass every output on."""
    comps, conns = _system(ssp)
    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(ssp) as zf:
            zf.extractall(tmp)
        fmus = {src: ExtractedFmu(Path(tmp) / src) for src, _, _ in comps.values()}
        inst = {name: FmuInstance(fmus[src], name) for name, (src, _, _) in comps.items()}
        try:
            for name, fmu in inst.items():
                fmu.initialize(**comps[name][1])

            def transfer():
                values = [inst[a].get(b)[0] for a, b, _, _ in conns]
                for (_, _, c, d), v in zip(conns, values):
                    inst[c].set(**{d: v})

            transfer()
            rows = [[inst[c].get(v)[0] for c, v in outputs]]
            for n in range(STEPS):
                for fmu in inst.values():
                    fmu.step(n * STEP, STEP)
                transfer()
                rows.append([inst[c].get(v)[0] for c, v in outputs])
        finally:
            for fmu in inst.values():
                fmu.close()
            for f in fmus.values():
                f.close()
    return rows


def test_ecos_runs_the_ssp_from_env_i_like_a_jacobi_loop_in_fmpy(rig, loop, tmp_path):
    pytest.importorskip("ecospy", reason="ecospy is not installed (test extras)")
    ecos = ecos_binary(tmp_path)
    work = tmp_path / "run"
    work.mkdir()
    done = subprocess.run(["env", "-i", str(ecos), "simulate", "--path", str(rig),
                           "--stepSize", repr(STEP), "--stopTime", repr(STEP * (STEPS + 0.5)),
                           "--parameterSet", PARAMETER_SET],
                          cwd=work, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    with open(work / "rig.csv") as fh:
        table = list(csv.reader(fh, skipinitialspace=True))
    col = {h.split("[")[0]: i for i, h in enumerate(table[0])}
    data = table[1:]
    assert len(data) == STEPS + 1, f"{len(data)} rows"
    want = loop
    assert max(abs(r[0]) for r in want) > 1.0, "the excitation did not act"
    assert max(abs(r[2]) for r in want) > 1e-3, "the dampers did not act"
    for n, (row, ref) in enumerate(zip(data, want)):
        for (c, v), expected in zip(OUTPUTS, ref):
            got = float(row[col[f"{c}::{v}"]])
            # Ecos's CSV rounds to 6 decimals; the FMUs' arithmetic is the same
            assert abs(got - expected) <= PRINTED + 1e-9 * abs(expected), \
                f"step {n}, {c}.{v}: Ecos {got}, fmpy {expected!r}"


LIBCOSIM_SSP = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    ex = CosimExecution.from_ssp_file(sys.argv[1], step_size=int(sys.argv[2]))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)}
            for name, i in index.items()}
    ex.simulate_until(target_time=int(sys.argv[3]))
    wanted = json.loads(sys.argv[4])
    print("RESULT", json.dumps([observer.last_real_values(index[c], [refs[c][v]])[0]
                                for c, v in wanted]))
""")


def _result(script: str, *args) -> list:
    """Run ``script`` in a fresh interpreter (a master of its own, apart from this
    process's fmpy) and return the JSON list it prints after "RESULT "."""
    done = subprocess.run([sys.executable, "-c", script, *map(str, args)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert len(lines) == 1, done.stdout[-3000:]
    return json.loads(lines[0][len("RESULT "):])


def test_libcosim_runs_the_ssp_like_a_jacobi_loop_in_fmpy(rig, loop):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (test extras)")
    step_ns = round(STEP * 1e9)
    got = _result(LIBCOSIM_SSP, rig, step_ns, STEPS * step_ns, json.dumps(OUTPUTS))
    want = loop[-1]
    comps, _ = _system(rig)
    assert got[4:] == [comps["structure"][1]["rigid_mass_H1"], 1.0], \
        f"libcosim did not apply the bindings: {got[4:]}"
    bound = _roundoff_bound(rig)
    # outputs only: which step's value an input holds at the end is the master's choice
    for (c, v), a, b in zip(OUTPUTS[:3], got, want):
        assert abs(a - b) <= bound * abs(b), f"{c}.{v}: libcosim {a!r}, fmpy loop {b!r}"


def _roundoff_bound(rig) -> float:
    """Relative: a master's own round-off in h or t (libcosim's integer nanoseconds,
    Ecos's accumulated time), raised by the stiffest basis vector (omega_max /
    omega_1) over the steps."""
    with zipfile.ZipFile(rig) as zf, \
            zipfile.ZipFile(io.BytesIO(zf.read("resources/Structure.fmu"))) as inner:
        w2 = json.loads(inner.read("resources/structure.json"))["omega2"]
    return STEPS * math.sqrt(w2[-1] / w2[0]) * 2.2e-16


ECOSPY_SSP = textwrap.dedent("""
    import json, sys
    from ecospy import EcosSimulation
    sim = EcosSimulation(step_size=float(sys.argv[2]), ssp_path=sys.argv[1])
    sim.init(parameter_set=sys.argv[4])
    sim.step(int(sys.argv[3]))
    wanted = json.loads(sys.argv[5])
    print("RESULT", json.dumps([sim.get_real(f"{c}::{v}") for c, v in wanted]))
    sim.terminate()
    sim.free()
""")


def test_ecospy_runs_the_ssp_with_the_named_set_like_a_jacobi_loop(rig, loop):
    pytest.importorskip("ecospy", reason="ecospy is not installed (test extras)")
    got = _result(ECOSPY_SSP, rig, repr(STEP), STEPS, PARAMETER_SET, json.dumps(OUTPUTS))
    want = loop[-1]
    assert got[4:] == [_system(rig)[0]["structure"][1]["rigid_mass_H1"], 1.0], \
        f"ecospy did not apply the set {PARAMETER_SET!r}: {got[4:]}"
    bound = _roundoff_bound(rig)
    for (c, v), a, b in zip(OUTPUTS[:3], got, want):          # outputs, as above
        assert abs(a - b) <= bound * abs(b), f"{c}.{v}: ecospy {a!r}, fmpy loop {b!r}"
