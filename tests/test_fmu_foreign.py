"""The FMU outside fmpy: Ecos's C++ master, libcosim, and a bare interpreter."""

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import other_pythons
from beam_host.interop.masters import ecos_binary
from damper_fmu.component.dynamics import OUTPUT_NAMES
from fmi_helpers import instance

# (time, velocity [m/s], frequency [Hz]) actions; each holds until the next.
ACTIONS = [(0.0, 0.3, 30.0), (0.004, -0.5, 30.0), (0.011, 0.2, 45.0), (0.019, -0.6, 45.0),
           (0.027, 0.45, 20.0)]
STEP, STEPS = 1e-3, 40


def scenario_xml() -> str:
    rows = []
    for t, v, f in ACTIONS:
        rows.append(f'  <ecos:Action t="{t!r}">'
                    f'<ecos:Variable id="instance::velocity"><ecos:real value="{v!r}"/>'
                    f'</ecos:Variable><ecos:Variable id="instance::frequency">'
                    f'<ecos:real value="{f!r}"/></ecos:Variable></ecos:Action>')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<ecos:Scenario '
            'xmlns:ecos="http://github.com/Ecos-platform/ecos">\n' + "\n".join(rows)
            + "\n</ecos:Scenario>\n")


def inputs_at(t: float):
    current = ACTIONS[0]
    for action in ACTIONS:
        if action[0] <= t + 1e-9 * STEP:
            current = action
    return current[1], current[2]


def _ecos_rows(fmu_path, tmp_path, wrap) -> tuple:
    """Ecos's CSV of the scenario: (column index by name, data rows)."""
    ecos = ecos_binary(tmp_path)
    work = tmp_path / "run"
    work.mkdir()
    (work / "scenario.xml").write_text(scenario_xml())
    cmd = [str(ecos), "simulate", "--path", str(fmu_path), "--stepSize", repr(STEP),
           # Ecos accumulates time: a half step of margin gives exactly STEPS steps
           "--stopTime", repr(STEP * (STEPS + 0.5)), "--scenarioConfig", "scenario.xml",
           "--noParallel"]
    done = subprocess.run(wrap(cmd), cwd=work, capture_output=True, text=True, timeout=300)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log
    out = work / "ParticleDamper.csv"
    assert out.exists(), f"no CSV from ecos:\n{log}"
    with open(out) as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    header, data = rows[0], rows[1:]
    assert len(data) == STEPS + 1, f"{len(data)} rows"
    return {h.split("::")[-1].split("[")[0]: i for i, h in enumerate(header)}, data


def _fmpy_expected(fmu) -> list:
    """fmpy, the same inputs: the action in force at t_n drives step [t_n, t_n+1]."""
    expected = []
    with instance(fmu, frequency=ACTIONS[0][2]) as fm:
        for n in range(STEPS):
            v, f = inputs_at(n * STEP)
            fm.set(velocity=v, frequency=f)
            fm.step(n * STEP, STEP)
            expected.append(dict(zip(OUTPUT_NAMES, fm.get(*OUTPUT_NAMES))))
    return expected


def _wraps():
    """How Ecos is started: from env -i; and from env -i with the build installation
    hidden and another CPython on PATH (the trampoline must find it)."""
    yield "env -i", lambda cmd: ["env", "-i"] + cmd
    reason = other_pythons.can_hide()
    others = other_pythons.others()
    if reason is None and others:
        # Ecos unzips the FMU with the shell's unzip: the system folders follow
        path = f"{Path(others[0]['exe']).parent}:/usr/bin:/bin"
        yield f"build hidden, {others[0]['name']} first on PATH", \
            lambda cmd: other_pythons.hidden(["env", "-i", f"PATH={path}"] + cmd)
    else:
        yield "build hidden", reason or "no other CPython >= 3.9 with a shared libpython"


WRAPS = list(_wraps())


@pytest.mark.parametrize("how,wrap", WRAPS, ids=[w[0] for w in WRAPS])
def test_ecos_runs_the_fmu_in_a_clean_environment_like_fmpy(fmu, fmu_path, tmp_path, how,
                                                            wrap):
    if isinstance(wrap, str):
        pytest.skip(wrap)
    col, data = _ecos_rows(fmu_path, tmp_path, wrap)
    expected = _fmpy_expected(fmu)
    # Ecos prints with std::to_string (6 decimals): compare fmpy printed alike.
    for n, row in enumerate(data[1:]):
        assert float(row[col["time"]]) == pytest.approx((n + 1) * STEP, abs=1e-12), \
            f"{how}: time of row {n + 1}"
        for name in OUTPUT_NAMES:
            got = float(row[col[name]])
            want = float(f"{expected[n][name]:f}")
            assert abs(got - want) <= 1e-9, \
                f"{how}, step {n} {name}: ecos {row[col[name]]}, fmpy {expected[n][name]!r}"
    energy = float(data[-1][col["energy"]])
    assert energy > 1e-3, f"ecos run dissipated only {energy} J: inputs not applied?"


def test_slave_runs_on_the_standard_library_alone(fmu):
    """The FMU's own resources under `python -I -S`: no site-packages, no project."""
    unzipdir = fmu.unzipdir
    resources = Path(unzipdir, "resources")
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(resources)!r})
        for name in ("numpy", "damper_fmu", "fmpy"):
            try:
                __import__(name)
            except ImportError:
                pass
            else:
                raise SystemExit(name + " is importable: the check proves nothing")
        import nopd_particle_damper_slave as m
        slave = m.ParticleDamper(instance_name="bare", resources={str(resources)!r})
        slave.packing_ratio = 0.57
        slave.exit_initialization_mode()
        for k in range(100):
            slave.velocity = 0.02 * (-1) ** k
            slave.frequency = 25.0
            assert slave.do_step(k * 1e-3, 1e-3)
        assert slave._core.outputs.energy > 0
        third = [n for n in sys.modules if n.split(".")[0] in ("numpy", "scipy", "fmpy")]
        assert not third, third
        print("ok", slave._core.outputs.damping, m.__file__)
    """)
    done = subprocess.run([sys.executable, "-I", "-S", "-c", code], capture_output=True,
                          text=True, timeout=60, env={})
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ok "), done.stdout
    assert str(resources) in done.stdout, "slave not imported from the FMU's resources"


LIBCOSIM_RUN = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=int(STEP_NS))
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=sys.argv[1],
                                                          instance_name="hole"))
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=manipulator)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    manipulator.slave_real_values(idx, [refs["velocity"], refs["frequency"]], [V, F])
    ex.simulate_until(target_time=int(STEPS * STEP_NS))
    names = ["damping", "velocity_amplitude", "power", "energy"]
    print("RESULT", json.dumps(dict(zip(names, observer.last_real_values(
        idx, [refs[n] for n in names])))))
""")


def test_libcosim_runs_the_fmu_like_the_model(fmu_path):
    """libcosim (its C++ FMI layer, through libcosimpy): a constant input for 20
    steps of 1 ms gives the pure model's outputs. libcosim keeps time in
    integer nanoseconds and hands the FMU h = 1e6 ns as a double, which differs
    from 1e-3 by round-off: the energy agrees to 1e-12."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (test extras)")
    from damper_fmu.component.dynamics import DamperCore
    from damper_fmu.component.model import DamperParameters

    v, f, steps = 0.05, 30.0, 20
    script = LIBCOSIM_RUN.replace("STEP_NS", "1e6").replace("STEPS", str(steps)) \
        .replace("V, F", f"{v!r}, {f!r}")
    done = subprocess.run([sys.executable, "-c", script, str(fmu_path)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert len(lines) == 1, done.stdout[-3000:]
    got = json.loads(lines[0][len("RESULT "):])
    core = DamperCore(DamperParameters(), f)
    for n in range(steps):
        out = core.step(n * 1e-3, 1e-3, v, f)
    assert got["damping"] == pytest.approx(out.damping, rel=1e-12), (got, out)
    assert got["velocity_amplitude"] == pytest.approx(out.velocity_amplitude, rel=1e-12), got
    assert got["energy"] == pytest.approx(out.energy, rel=1e-12), (got, out.energy)
    assert got["energy"] > 0, "nothing dissipated: inputs not applied?"
