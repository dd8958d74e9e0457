"""The built FMU: validation by two tools, the interface of spec sections 7 and 9."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from damper_fmu.component.model import DamperParameters

# Spec sections 7, 9 and 11: name -> unit; "1" or None for dimensionless.
PARAMETER_UNITS = {
    "packing_ratio": "1", "particle_density": "kg/m3", "particle_diameter": "m",
    "restitution": "1", "particle_friction": "1", "wall_friction": "1",
    "strain_rate_invariant": "1/s2", "hole_diameter": "m", "hole_depth": "m",
    "gas_density": "kg/m3", "gravity": "m/s2", "damping_scale": "1", "bulk_packing": "1",
    "bed_restitution": "1", "gas_viscosity": "Pa.s", "particle_modulus": "Pa",
    "particle_poisson": "1",
}
SWITCHES = ("coefficient_set", "amplitude_mode", "frequency_source", "packing_definition",
            "bed_model", "lid", "gas_drag")
OUTPUT_UNITS = {
    "force_bottom": "N", "force_lateral": "N", "force": "N",
    "damping_bottom": "N.s/m", "damping_lateral": "N.s/m", "damping": "N.s/m",
    "damping_collision": "N.s/m", "damping_friction": "N.s/m",
    "velocity_amplitude": "m/s", "frequency_used": "Hz", "power": "W", "energy": "J",
    "series_x_collision": "1", "series_x_friction": "1", "in_validity": "1", "eta_bed": "1",
}
CALCULATED_UNITS = {"particle_mass": "kg", "epsilon": "1", "janssen_coefficient": "1",
                    "static_force_bottom": "N", "static_force_lateral": "N", "rigid_mass": "kg",
                    "headspace": "m"}
INPUT_UNITS = {"velocity": "m/s", "frequency": "Hz"}


def test_fmpy_validation_has_no_problems(fmu_path):
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(fmu_path))
    assert problems == [], f"validate_fmu problems: {problems}"


def test_fmu_manipulation_toolbox_check(fmu_path):
    exe = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    done = subprocess.run([exe, "-input", str(fmu_path), "-check"], capture_output=True,
                          text=True, timeout=300)
    text = done.stdout + done.stderr
    assert done.returncode == 0, text
    assert "compliant with FMI-2.0" in text, text
    assert "No semantic error" in text, text
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


def _variables(md):
    return {v.name: v for v in md.modelVariables}


def test_every_spec_variable_has_causality_variability_unit_description(fmu):
    md = fmu.model_description
    v = _variables(md)
    expected = {}
    expected.update({n: ("parameter", "fixed", u, "Real") for n, u in PARAMETER_UNITS.items()})
    expected.update({n: ("parameter", "fixed", None, "Integer") for n in SWITCHES})
    expected["table_file"] = ("parameter", "fixed", None, "String")
    expected.update({n: ("input", "continuous", u, "Real") for n, u in INPUT_UNITS.items()})
    expected.update({n: ("output", "continuous", u, "Real") for n, u in OUTPUT_UNITS.items()})
    expected.update({n: ("calculatedParameter", "fixed", u, "Real")
                     for n, u in CALCULATED_UNITS.items()})
    assert set(v) == set(expected), f"extra {set(v) - set(expected)}, " \
                                    f"missing {set(expected) - set(v)}"
    units = {u.name for u in md.unitDefinitions}
    for name, (causality, variability, unit, vtype) in expected.items():
        var = v[name]
        assert var.causality == causality, f"{name}: causality {var.causality}"
        assert var.variability == variability, f"{name}: variability {var.variability}"
        assert var.type == vtype, f"{name}: type {var.type}"
        assert var.description and len(var.description) > 10, f"{name}: no description"
        if unit is not None:
            assert var.unit == unit, f"{name}: unit {var.unit!r}, expected {unit!r}"
            assert unit in units, f"{name}: unit {unit} not in UnitDefinitions"


def test_start_values_are_the_spec_defaults(fmu):
    md = fmu.model_description
    v = _variables(md)
    defaults = DamperParameters()
    for name in DamperParameters.names():
        if name in DamperParameters.strings():
            assert (v[name].start or "") == getattr(defaults, name), name
            continue
        assert float(v[name].start) == float(getattr(defaults, name)), name
    assert float(v["velocity"].start) == 0.0
    assert float(v["frequency"].start) == 10.0


def test_every_bounded_parameter_carries_its_range_as_min_and_max(fmu_path):
    """min/max (inclusive, as FMI has them) agree with the model's own check: the
    bound itself is where the check changes, open bounds refused at the bound."""
    from damper_fmu.component.model import PARAMETER_INFO, ParameterError

    with zipfile.ZipFile(fmu_path) as zf:
        root = ElementTree.fromstring(zf.read("modelDescription.xml"))
    typed = {sv.get("name"): sv[0] for sv in root.find("ModelVariables")}
    bounded = 0
    for name, info in PARAMETER_INFO.items():
        element = typed[name]
        for attr, bound in (("min", info.minimum), ("max", info.maximum)):
            if bound is None:
                assert element.get(attr) is None, f"{name}: {attr} without a bound"
                continue
            bounded += 1
            assert float(element.get(attr)) == bound, (name, attr, element.get(attr))
            step = 1 if info.switch else 1e-9 * max(1.0, abs(bound))
            outside = bound - step if attr == "min" else bound + step
            assert not info.ok(outside), f"{name} = {outside} passes the check beyond {attr}"
            if name != "particle_diameter":
                with pytest.raises(ParameterError):
                    DamperParameters(**{name: int(outside) if info.switch else outside})
    assert bounded >= 25, f"{bounded} bounds"


def test_model_structure_and_metadata(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        root = ElementTree.fromstring(zf.read("modelDescription.xml"))
    for attr in ("author", "version", "license", "description"):
        assert root.get(attr), f"modelDescription has no {attr}"
    assert root.find("DefaultExperiment") is not None, "no DefaultExperiment"
    variables = list(root.find("ModelVariables"))
    names = {str(i): sv.get("name") for i, sv in enumerate(variables, start=1)}
    outputs = root.find("ModelStructure/Outputs")
    assert {names[u.get("index")] for u in outputs} == set(OUTPUT_UNITS)
    for u in outputs:
        assert u.get("dependencies") == "", f"{names[u.get('index')]}: dependencies " \
                                            f"{u.get('dependencies')!r}; must be empty"
    initial = root.find("ModelStructure/InitialUnknowns")
    assert initial is not None, "no InitialUnknowns"
    assert {names[u.get("index")] for u in initial} == set(OUTPUT_UNITS) | set(CALCULATED_UNITS)


def test_resources_have_unique_top_level_names_and_the_portable_binary(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        files = zf.namelist()
    top = {f.split("/")[1] for f in files if f.startswith("resources/")}
    assert top == {"nopd_particle_damper", "nopd_particle_damper_slave.py", "pythonfmu",
                   "slavemodule.txt"}, top
    for binary in ("binaries/linux64/ParticleDamper.so", "binaries/linux64/libnopd_pythonfmu.so",
                   "binaries/win64/ParticleDamper.dll", "documentation/index.html"):
        assert binary in files, f"{binary} missing: was the FMU built without a C compiler?"


def test_documentation_lists_every_variable_and_a_reference_result(fmu):
    page = Path(fmu.unzipdir, "documentation", "index.html").read_text()
    for name in fmu.variables:
        assert f"<code>{name}</code>" in page, f"{name} is not documented"
    # spec section 8: c_eq at V = 0.01 m/s, f = 12 Hz
    assert "<td>0.180273</td>" in page, "the reference result is missing"


def test_without_a_c_compiler_the_plain_fmu_is_built_and_said(tmp_path):
    """No cc/gcc on PATH: the plain pythonfmu FMU, a warning saying what it costs."""
    from fmpy.validation import validate_fmu

    root = Path(__file__).resolve().parents[1]
    empty_bin = tmp_path / "bin"
    empty_bin.mkdir()
    env = {"PATH": str(empty_bin), "HOME": str(tmp_path)}
    done = subprocess.run([sys.executable, str(root / "build_fmu.py"), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "plain pythonfmu FMU" in done.stderr and "no C compiler" in done.stderr, done.stderr
    assert "LD_PRELOAD" in done.stderr, "the warning must say what the plain FMU costs"
    fmu = tmp_path / "out" / "ParticleDamper.fmu"
    with zipfile.ZipFile(fmu) as zf:
        assert "binaries/linux64/libnopd_pythonfmu.so" not in zf.namelist(), \
            "no compiler: no trampoline, the export library is the binary"
    assert validate_fmu(str(fmu)) == [], "the plain FMU validates too"


def test_a_failed_build_exits_2_with_one_line(tmp_path):
    """A compiler that fails: status 2, one line, no traceback, no FMU written."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "cc").write_text("#!/bin/sh\necho 'cc: fatal error: no space left' >&2\nexit 1\n")
    (fake / "cc").chmod(0o755)
    env = {"PATH": f"{fake}:/usr/bin:/bin", "HOME": str(tmp_path), "CC": str(fake / "cc")}
    done = subprocess.run([sys.executable, "-m", "damper_fmu", "build", "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, env=env,
                          timeout=120, cwd=Path(__file__).resolve().parents[1])
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "no space left" in lines[0] and "Traceback" not in done.stderr, lines
    assert not list((tmp_path / "out").glob("*.fmu")), "a half-built FMU was left"


def test_a_non_editable_install_builds_into_the_user_cache(tmp_path):
    """pip install . (not -e): the FMU is built on first use into the per-user cache,
    never into site-packages; host commands work from any directory."""
    root = Path(__file__).resolve().parents[1]
    target, cache, elsewhere = tmp_path / "site", tmp_path / "cache", tmp_path / "work"
    elsewhere.mkdir()
    done = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                           "--no-build-isolation", "--target", str(target), str(root)],
                          capture_output=True, text=True, timeout=300)
    if done.returncode != 0 and "bdist_wheel" in done.stderr:
        pytest.skip("this setuptools cannot build wheels offline (pip install 'setuptools>=70.1')")
    assert done.returncode == 0, done.stderr[-3000:]
    env = dict(os.environ, PYTHONPATH=str(target), XDG_CACHE_HOME=str(cache))
    probe = subprocess.run([sys.executable, "-c", "import damper_fmu; print(damper_fmu.__file__)"],
                           capture_output=True, text=True, env=env, cwd=elsewhere)
    assert probe.stdout.strip() == str(target / "damper_fmu" / "__init__.py"), probe.stdout
    done = subprocess.run([sys.executable, "-m", "beam_host", "modes", "--json"],
                          capture_output=True, text=True, env=env, cwd=elsewhere, timeout=300)
    assert done.returncode == 0, done.stderr
    built = cache / "nopd-damping" / damper_fmu_version() / "ParticleDamper.fmu"
    assert built.is_file(), f"not built into the cache: {list(cache.rglob('*'))}"
    assert "first use" in done.stderr, done.stderr
    assert not list(target.rglob("*.fmu")), "an FMU was written into site-packages"
    assert not list(elsewhere.iterdir()), "the command wrote into the working directory"
    again = subprocess.run([sys.executable, "-m", "damper_fmu", "build"], capture_output=True,
                           text=True, env=env, cwd=elsewhere, timeout=300)
    assert again.returncode == 0 and again.stdout.strip() == str(built), again


def damper_fmu_version() -> str:
    from damper_fmu import __version__

    return __version__
