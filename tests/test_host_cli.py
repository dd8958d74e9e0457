"""`python -m beam_host`: files and columns of the interfaces spec, clear errors."""

import csv
import json
import subprocess
import sys
import tomllib

import pytest

from beam_host.case import DEFAULT_CASE_TOML, default_case, parse_case
from beam_host.structures.structure import assemble
from damper_fmu.component.model import DamperParameters, particle_mass
from figures import assert_figure
from reference import direct_inertance

POINTS = [f"P{i}" for i in range(1, 7)]


def run(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "beam_host", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def header(path):
    with open(path) as fh:
        return next(csv.reader(fh))


def test_case_prints_the_effective_case_as_toml():
    done = run("case", "--packing", "0.57", "--particles", "steel")
    assert done.returncode == 0, done.stderr
    case = parse_case(tomllib.loads(done.stdout))
    assert case.packing_ratio == 0.57 and case.particle_set == "steel"
    assert case.with_options(packing_ratio=0.4, particle_set="tungsten") == default_case()


@pytest.mark.slow
def test_free_writes_its_files(fmu_path, tmp_path):
    done = run("free", "--fmu", fmu_path, "--out", tmp_path, "--duration", "1.1")
    assert done.returncode == 0, done.stderr
    for name in ("free.csv", "free_empty.csv"):
        assert header(tmp_path / name) == ["time"] + POINTS, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("f1_empty", "f1_loaded", "zeta_empty", "zeta_loaded"):
        assert isinstance(summary[key], float), key
    assert summary["f1_loaded"] < summary["f1_empty"], summary
    assert summary["zeta_loaded"] > 2 * summary["zeta_empty"], summary
    assert_figure(tmp_path / "free.png", min_size=(1000, 700))
    assert_figure(tmp_path / "decay.png", min_size=(600, 400))
    curves = summary["zeta_vs_amplitude"]
    assert set(curves) == {"empty", "loaded"}, curves.keys()
    for name, pairs in curves.items():
        assert pairs and all(len(p) == 2 for p in pairs), (name, pairs)
        assert all(a > b for (a, _), (b, _) in zip(pairs, pairs[1:])), \
            f"{name}: amplitudes not largest first"
    with open(tmp_path / "free.csv") as fh:
        rows = sum(1 for _ in fh) - 1
    assert rows == 11_001, "1.1 s at 1e-4 s: t0 .. t0 + 11000 h"


@pytest.mark.slow
def test_frf_cosim_writes_its_files(tmp_path):
    done = run("frf", "--backend", "inprocess", "--fmin", "10", "--fmax", "14", "--df", "1",
               "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    assert header(tmp_path / "frf.csv") == ["frequency"] + [f"empty_{p}" for p in POINTS] \
        + [f"loaded_{p}" for p in POINTS]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["method"] == "cosim", summary["method"]
    case = default_case()
    masses = [particle_mass(DamperParameters(**case.damper_parameters(j))) for j in range(4)]
    assert summary["particle_mass"] == pytest.approx(sum(masses), rel=1e-15), \
        "summary's particle_mass is the powder of all four holes"
    keys = {"mode", "point", "frequency_empty", "frequency_loaded", "a_f", "a_p", "delta_a",
            "delta_a_per_mass"}
    assert summary["peaks"] and all(set(p) == keys for p in summary["peaks"]), summary["peaks"]
    tip = [p for p in summary["peaks"] if p["point"] == 6 and p["mode"] == 1][0]
    assert tip["delta_a"] > 0, "the powder lowers the first peak at the tip"
    # the empty peak at the tip: the linear beam's own FRF there (independent solve),
    # to the stepped sine's discretisation error O((w h)^2) ~ 1e-3 at 12 Hz
    direct = abs(direct_inertance(assemble(case, "empty"), [tip["frequency_empty"]], 6)[0, 5])
    assert tip["a_f"] == pytest.approx(direct, rel=1e-2), (tip["a_f"], direct)
    assert_figure(tmp_path / "frf.png", min_size=(1000, 700))


BAD_CASES = [
    ("[beam]\nlength = 1.0", "[beam]\nlength = -2.0", "beam.length = -2.0", "> 0"),
    ("packing_ratio = 0.4", "packing_ratio = 1.4", "particles.packing_ratio = 1.4",
     "0 < packing_ratio < 1"),
    ("[[holes]]\nposition = 0.92\ndiameter = 0.010", "[[holes]]\nposition = 0.92\n"
     "diameter = 0.0001", "particle_diameter", "hole_diameter"),
    ('coupling = "implicit"', 'coupling = "sideways"', "simulation.coupling = 'sideways'",
     "implicit, explicit"),
    ("[damping]\nzeta = 0.003", "[damping]\nzeta = 0.003\nmystery = 1", "damping.mystery",
     "unknown field"),
]


@pytest.mark.parametrize("old,new,field,allowed", BAD_CASES)
def test_bad_case_exits_2_with_one_line_and_writes_nothing(tmp_path, old, new, field, allowed):
    assert old in DEFAULT_CASE_TOML
    path = tmp_path / "case.toml"
    path.write_text(DEFAULT_CASE_TOML.replace(old, new, 1))
    out = tmp_path / "out"
    done = run("free", "--case", path, "--backend", "inprocess", "--out", out)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert field in lines[0] and allowed in lines[0], lines[0]
    assert not out.exists() or not any(out.iterdir()), "partial results written"


@pytest.mark.parametrize("args,needle", [(["--packing", "1.5"], "--packing = 1.5"),
                                         (["--particles", "sand"], "--particles = 'sand'"),
                                         (["--step", "-1"], "--step = -1.0")])
def test_bad_options_exit_2(tmp_path, args, needle):
    done = run("modes", *args)
    assert done.returncode == 2 and needle in done.stderr, done.stderr


@pytest.mark.parametrize("args,needle", [
    (["--dwell", "forever"], "--dwell = 'forever'"),
    (["--workers", "0"], "--workers = 0"),
    (["--method", "hb", "--dwell", "continue"], "only with --method cosim"),
    (["--method", "hb", "--workers", "2"], "only with --method cosim")])
def test_bad_frf_options_exit_2_and_write_nothing(tmp_path, args, needle):
    done = run("frf", "--backend", "inprocess", "--fmin", "10", "--fmax", "11", *args,
               "--out", tmp_path / "out")
    assert done.returncode == 2 and needle in done.stderr, done.stderr
    assert not (tmp_path / "out").exists(), "partial results written"


def test_fmu_rejection_names_the_hole_variable_and_range(fmu_path):
    """A bank's parameters are typed (DamperParameters refuses 1.7 itself); what reaches
    the FMU is refused there too, naming the instance (the bank's hole2)."""
    from damper_fmu.importer.fmi import ExtractedFmu, FmuError, FmuInstance

    params = default_case().damper_parameters(0)
    params["restitution"] = 1.7
    with ExtractedFmu(fmu_path) as x, FmuInstance(x, "hole2") as inst, \
            pytest.raises(FmuError) as info:
        inst.initialize(0.0, frequency=12.0, **params)
    text = str(info.value)
    # the FMU's binary refuses it at fmi2SetReal, by the model description's min/max
    assert "hole2" in text and "restitution = 1.7" in text and "[0, 1]" in text, text


def test_explicit_instability_ends_the_command_without_files(tmp_path):
    text = DEFAULT_CASE_TOML.replace("diameter = 0.010", "diameter = 0.030") \
        .replace("depth = 0.012", "depth = 0.014").replace("packing_ratio = 0.4",
                                                           "packing_ratio = 0.9")
    path = tmp_path / "big.toml"
    path.write_text(text)
    out = tmp_path / "out"
    done = run("free", "--case", path, "--coupling", "explicit", "--step", "0.01",
               "--backend", "inprocess", "--out", out)
    assert done.returncode not in (0, 2) and "implicit" in done.stderr, done.stderr
    assert not out.exists() or not any(out.iterdir()), "results written after divergence"


def test_a_case_file_holds_only_what_it_changes(tmp_path):
    """A partial file merges over the embedded default; `case` prints the merged case."""
    path = tmp_path / "partial.toml"
    path.write_text("[damper]\nstrain_rate_invariant = 1e4\n\n[particles]\npacking_ratio = 0.7\n")
    done = run("case", "--case", path)
    assert done.returncode == 0, done.stderr
    merged = parse_case(tomllib.loads(done.stdout))
    assert merged.damper.strain_rate_invariant == 1e4, merged.damper
    assert merged.packing_ratio == 0.7 and merged.particle_set == "tungsten", merged
    default = default_case()
    assert merged.with_options(packing_ratio=default.packing_ratio,
                               damper=default.damper) == default, \
        "every field the file does not name is the default's"
    # arrays replace: one hole instead of four
    path.write_text("[[holes]]\nposition = 0.98\ndiameter = 0.01\ndepth = 0.012\n")
    done = run("case", "--case", path)
    assert done.returncode == 0, done.stderr
    assert len(parse_case(tomllib.loads(done.stdout)).holes) == 1, done.stdout
    # and a wrong merged value is still named
    path.write_text("[particles]\npacking_ratio = 1.4\n")
    done = run("case", "--case", path)
    assert done.returncode == 2 and "particles.packing_ratio = 1.4" in done.stderr, done.stderr


def test_a_corrupt_fmu_file_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "broken.fmu"
    bad.write_bytes(b"PK\x03\x04 this is not a zip archive")
    for args in (["free", "--duration", "0.1"], ["frf", "--method", "hb", "--fmax", "5"]):
        done = run(*args, "--fmu", bad, "--out", tmp_path / "out")
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, done.stderr
        assert str(bad) in lines[0] and "not an FMU" in lines[0], lines[0]
        assert not (tmp_path / "out").exists(), "results written"


@pytest.mark.parametrize("integrator", ["exact-modal", "generalized-alpha"])
def test_transient_writes_the_apis_time_history(tmp_path, integrator):
    import numpy as np

    from beam_host.experiments.time_history import transient

    done = run("transient", "--backend", "inprocess", "--integrator", integrator,
               "--stop-time", "0.03", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "transient.csv") as fh:
        rows = [r for r in csv.reader(fh) if not r[0].startswith("#")]
    holes = [f"H{k}" for k in range(1, 5)]
    forces = [f"F_{h}" for h in holes] if integrator == "exact-modal" else []
    assert rows[0] == ["time"] + [f"a_{p}" for p in POINTS] + [f"v_{h}" for h in holes] \
        + forces, rows[0]
    got = np.array(rows[1:], dtype=float)
    api = transient(default_case().with_options(backend="inprocess"), 11.5, 0.03,
                    integrator=integrator)
    want = np.column_stack([api.time, api.acceleration, api.hole_velocity]
                           + ([api.damper_force] if forces else []))
    # the same computation, written with repr: equal
    np.testing.assert_array_equal(got, want, err_msg="transient.csv against the API's run")
    assert np.max(np.abs(got[:, 6])) > 0.1, "the tip did not move"
    assert_figure(tmp_path / "transient.png", min_size=(600, 250))
