"""The rig as an SSP (host-and-cosim.md section 8): `export --kind ssp` writes the
structure FMU and one damper per hole, connected, with one named parameter set,
and every FMI master installed runs it as the host's own co-simulation of the
same scheme does.

The host's like-for-like reference is the structure FMU's exact modal step
with a master's fixed-step (Jacobi) coupling (``beam_host.experiments.time_history``):

- it is a Jacobi loop over the archive's FMUs in fmpy, to round-off;
- ecospy, libcosim and the FMU Manipulation Toolbox's container of the whole
  system (run by fmpy) give its tip acceleration, hole velocities and damper
  forces over 2 s at 11.5 Hz to 1e-9 relative (``ssp-check``);
- Ecos's command line, from ``env -i`` with the build Python hidden, gives
  them to the 6 decimals it prints;
- its steady amplitude is the host's default run's (generalized-alpha, implicit)
  within the two schemes' stated errors, for the paper's model; for the
  bouncing bed (whose SSP libcosim runs as the host does, impacts included)
  within 0.5 % at half the host's step.
"""

from __future__ import annotations

import csv
import math
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

import other_pythons
from beam_host.case import default_case
from beam_host.interop.ssp import PARAMETER_SET, write_ssp
from beam_host.interop.masters import PRINTED, TOLERANCE, ecos_binary, host_reference, read_ssp, \
    ssp_check
from beam_host.experiments.time_history import steady_amplitude, transient
from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

FREQUENCY, STOP = 11.5, 2.0
#: the masters' step for the 2 s histories (the structure is exact at any step;
#: the comparison is like for like, so any step serves)
MASTER_STEP = 2e-4
#: the short runs: the Jacobi loop in fmpy, Ecos's CLI
STEP, STEPS = 1e-4, 150


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    return write_ssp(default_case(), tmp_path_factory.mktemp("ssp") / "rig.ssp",
                     frequency=FREQUENCY, stop_time=STOP)


def test_the_ssp_holds_the_rig(rig):
    system = read_ssp(rig)
    case = default_case()
    holes = [f"H{i + 1}" for i in range(len(case.holes))]
    assert set(system.parameters) == {"structure"} | {f"damper_{h}" for h in holes}, \
        sorted(system.parameters)
    assert system.parameter_set == PARAMETER_SET, system.parameter_set
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(rig) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    ns = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in root.iter(f"{ns}Connection")]
    assert len(conns) == 3 * len(holes), conns
    for h in holes:
        for c in (("structure", f"v_{h}", f"damper_{h}", "velocity"),
                  (f"damper_{h}", "force", "structure", f"F_{h}"),
                  ("structure", "frequency", f"damper_{h}", "frequency")):
            assert c in conns, f"missing connection {c}"
    structure = system.parameters["structure"]
    from damper_fmu.component.model import DamperParameters, particle_mass
    m_p = particle_mass(DamperParameters(packing_ratio=case.packing_ratio))
    assert structure["rigid_mass_H1"] == pytest.approx(m_p, rel=1e-15), \
        "the paper's model: the powder's mass rigid at the hole, as the host's loaded beam"
    assert structure["excitation_amplitude"] == case.force_amplitude
    assert system.parameters["damper_H1"]["packing_ratio"] == case.packing_ratio
    assert (system.frequency, system.stop_time) == (FREQUENCY, STOP)


def _jacobi_loop(ssp: Path, outputs, steps: int, h: float) -> np.ndarray:
    """The SSP's system in fmpy: initialise with the bindings, pass the outputs on,
    then per step: step every component, pass every output on (Ecos's and
    libcosim's fixed-step algorithm). Rows at t = h ... steps h."""
    system = read_ssp(ssp)
    conns = [("structure", f"v_{k}", f"damper_{k}", "velocity") for k in system.holes] + \
        [(f"damper_{k}", "force", "structure", f"F_{k}") for k in system.holes] + \
        [("structure", "frequency", f"damper_{k}", "frequency") for k in system.holes]
    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(ssp) as zf:
            zf.extractall(tmp)
        fmus = {n: ExtractedFmu(Path(tmp) / "resources" / n)
                for n in ("Structure.fmu", "ParticleDamper.fmu")}
        inst = {c: FmuInstance(fmus["Structure.fmu" if c == "structure" else
                                    "ParticleDamper.fmu"], c) for c in system.parameters}
        try:
            for name, fmu in inst.items():
                fmu.initialize(**system.parameters[name])

            def transfer():
                values = [inst[a].get(b)[0] for a, b, _, _ in conns]
                for (_, _, c, d), v in zip(conns, values):
                    inst[c].set(**{d: v})

            transfer()
            rows = []
            for n in range(steps):
                for fmu in inst.values():
                    fmu.step(n * h, h)
                transfer()
                rows.append([inst[c].get(v)[0] for c, v in outputs])
        finally:
            for fmu in inst.values():
                fmu.close()
            for f in fmus.values():
                f.close()
    return np.array(rows)


def _tip(system) -> int:
    return system.outputs().index(("structure", "a_P6"))


def _relative(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.max(np.abs(a - ref), axis=0) / np.max(np.abs(ref), axis=0)))


def test_the_hosts_exact_modal_jacobi_run_is_a_jacobi_loop_over_the_ssps_fmus(rig, tmp_path):
    system = read_ssp(rig)
    ref = host_reference(system, STEP, STEPS, tmp_path)
    loop = _jacobi_loop(rig, system.outputs(), STEPS, STEP)
    assert np.max(np.abs(loop[:, _tip(system)])) > 1.0, "the excitation did not act"
    # the same FMU dampers; the structure's exp(Gh) by the FMU's Pade in pure Python
    # against scipy's: ~eps ||G h|| per step (1e-11 here), well inside TOLERANCE
    assert _relative(ref, loop) <= TOLERANCE, \
        f"host against the fmpy Jacobi loop: {_relative(ref, loop):.3g} relative"


@pytest.fixture(scope="module")
def check(rig):
    return ssp_check(rig, step=MASTER_STEP, stop_time=STOP,
                     masters=("ecospy", "libcosim", "container"))


@pytest.mark.slow
@pytest.mark.parametrize("master", ["ecospy", "libcosim", "container"])
def test_a_master_runs_the_ssp_as_the_host_does_over_2_s(check, master):
    run = next(r for r in check.runs if r.master == master)
    if run.skipped:
        pytest.skip(run.skipped)
    assert run.failed is None, run.failed
    assert len(check.time) == round(STOP / MASTER_STEP), len(check.time)
    # a master that dropped the bindings runs an unexcited rig, or a lighter one
    assert np.max(np.abs(check.reference[:, check.outputs.index(("structure", "a_P6"))])) \
        > 5.0, "the excitation did not act"
    dev = check.deviation(run)
    assert dev <= TOLERANCE, f"{master}: {dev:.3g} relative from the host (allowed {TOLERANCE})"


def test_ecos_cli_from_env_i_with_the_build_python_hidden_runs_the_ssp(rig, tmp_path):
    pytest.importorskip("ecospy", reason="ecospy is not installed (test extras)")
    exe = ecos_binary(tmp_path)
    work = tmp_path / "run"
    work.mkdir()
    cmd = ["env", "-i", "PATH=/usr/bin:/bin", str(exe), "simulate", "--path", str(rig),
           "--stepSize", repr(STEP), "--stopTime", repr(STEP * (STEPS + 0.5)),
           "--parameterSet", PARAMETER_SET]
    hide = other_pythons.can_hide()
    others = other_pythons.others()
    if hide is None and others:
        cmd[2] = f"PATH={Path(others[0]['exe']).parent}:/usr/bin:/bin"
        cmd = other_pythons.hidden(cmd)
    done = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    with open(work / "rig.csv") as fh:
        table = list(csv.reader(fh, skipinitialspace=True))
    col = {h.split("[")[0].strip(): i for i, h in enumerate(table[0])}
    system = read_ssp(rig)
    got = np.array([[float(row[col[f"{c}::{v}"]]) for c, v in system.outputs()]
                    for row in table[2:STEPS + 2]])
    ref = host_reference(system, STEP, STEPS, tmp_path)
    scale = np.max(np.abs(ref), axis=0)
    # Ecos prints 6 decimals (std::to_string): half a unit of the last one, besides
    bad = np.abs(got - ref) > TOLERANCE * scale + PRINTED
    assert not bad.any(), f"Ecos from env -i differs at {np.argwhere(bad)[:5].tolist()}" + \
        ("" if hide is None else f" (build Python not hidden: {hide})")


def _steady(case, integrator: str, h: float, stop: float, periods: int = 6, **kw) -> float:
    run = transient(case, FREQUENCY, stop, h, integrator, **kw)
    return steady_amplitude(run, list(case.point_names).index("P6"), periods)


@pytest.mark.slow
def test_the_ssps_steady_amplitude_is_the_hosts_default_runs_within_their_errors():
    """The paper's model, 2 s at 11.5 Hz from rest (its transient is gone in 1 s).

    - the exact modal step with the masters' coupling: the structure is exact,
      the coupling first order. A damper's force acts on the structure over
      [t_n+1, t_n+2] from v(t_n): on average 1.5 h late, a phase lag of
      1.5 w h on the damping force, which moves the response's amplitude by at
      most that much relative;
    - the host's default (generalized-alpha, implicit coupling: the
      coefficients join the step, no lag in a steady state): second order,
      (w h)^2.

    The SSP's own history is this run's to 1e-9 (above), so the host runs it at
    the case's step here."""
    case = default_case()
    h = case.step
    w = 2 * math.pi * FREQUENCY
    jacobi = _steady(case, "exact-modal", h, STOP, coupling="jacobi")
    alpha = _steady(case, "generalized-alpha", h, STOP)
    bound = 1.5 * w * h + (w * h) ** 2
    assert abs(jacobi / alpha - 1) <= bound, \
        f"tip amplitude {jacobi:.6g} (exact, Jacobi) against {alpha:.6g} (default), " \
        f"{100 * (jacobi / alpha - 1):.3g} % (stated {100 * bound:.3g} %)"


@pytest.mark.slow
def test_with_the_bouncing_bed_the_steady_amplitude_is_within_half_a_percent(tmp_path):
    """The bed (bed_model 1) at 11.5 Hz, Γ about 2.4 at the holes once steady
    (above 1, so flying and striking, from 0.17 s on). The beam's damping is
    raised to ζ = 3 % so that the transient from rest dies within the 3 s run
    (at the rig's 0.5 % it takes 10 s).

    The bed's SSP in libcosim is the host's exact-modal Jacobi run to 1e-9 over
    its first 0.5 s, impacts included; that run's steady amplitude is the
    host's default run's within 0.5 %. The bed's force is inertial while it
    rests, and a Jacobi master applies it a step late: the masters' scheme
    needs half the host's step for 0.5 % (docs/host.md)."""
    # the dry bed: what is compared is the SSP's master against the host's (the gas
    # only makes every step dearer, in both)
    case = default_case().with_options(bed_model=1, gas_drag=0).with_options(zeta=0.03)
    h = case.step / 2
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (test extras)")
    # prepared for h: the FMU steps with the host's exp(G h) (scipy's), so what is
    # left is the products' round-off, which the impacts' timing then raises
    ssp = write_ssp(case.with_options(step=h), tmp_path / "bed.ssp", frequency=FREQUENCY,
                    stop_time=0.5)
    check = ssp_check(ssp, step=h, masters=("libcosim",))
    run = check.runs[0]
    assert run.failed is None, run.failed
    assert check.deviation(run) <= TOLERANCE, \
        f"the bed's SSP in libcosim: {check.deviation(run):.3g} relative from the host"
    jacobi = _steady(case, "exact-modal", h, 3.0, coupling="jacobi")
    alpha = _steady(case, "generalized-alpha", case.step, 3.0)
    assert abs(jacobi / alpha - 1) <= 0.005, \
        f"bed: tip amplitude {jacobi:.6g} (exact, Jacobi) against {alpha:.6g} (default): " \
        f"{100 * (jacobi / alpha - 1):.3g} %"
