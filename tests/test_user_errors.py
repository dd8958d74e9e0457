"""Every user error: exit status 2, one line on stderr naming the thing, no
traceback, nothing written, and all of it before any computation.

The commands run in this process (``beam_host.cli.main``,
``damper_fmu.__main__.main``) in an empty working folder, so that the default
``--out results`` would show up as a written file; each case names the text
its line must hold.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.sparse

import damper_fmu.__main__ as damper_cli
from beam_host import cli
from beam_host.case import DEFAULT_CASE_TOML
from small_structures import MODAL_CASE, SHAPES as SHAPE_ROWS

MODAL = MODAL_CASE.replace("FREQS", "[10.0, 30.0]").replace("EXC", "B")
SHAPES = "\n".join(SHAPE_ROWS) + "\n"


def _files(folder: Path) -> set:
    return {p for p in folder.rglob("*")}


def _inputs(tmp: Path, fmu_path: Path) -> dict:
    """The files the cases refer to, made in ``tmp`` before the command runs."""
    (tmp / "a_file.txt").write_text("not a folder\n")
    (tmp / "a_folder").mkdir()
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(tmp / "nobinary.fmu", "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                dst.writestr(item, src.read(item.filename))
    with zipfile.ZipFile(tmp / "nomd.fmu", "w") as dst:
        dst.writestr("resources/x.txt", "no modelDescription.xml")
    (tmp / "notzip.fmu").write_bytes(b"PK\x03\x04 not a zip")
    # an imported modal structure, good and with one mode column missing
    (tmp / "modal").mkdir()
    (tmp / "modal" / "case.toml").write_text(MODAL)
    (tmp / "modal" / "shapes.csv").write_text(SHAPES)
    (tmp / "short").mkdir()
    (tmp / "short" / "case.toml").write_text(MODAL)
    (tmp / "short" / "shapes.csv").write_text(
        "\n".join(r.rsplit(",", 1)[0] for r in SHAPES.strip().splitlines()) + "\n")
    # matrices whose M is the wrong size
    (tmp / "mtx").mkdir()
    n = 6
    K = scipy.sparse.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    scipy.io.mmwrite(tmp / "mtx" / "K.mtx", (1e4 * K).tocoo())
    scipy.io.mmwrite(tmp / "mtx" / "M.mtx", scipy.sparse.identity(n - 1).tocoo())
    (tmp / "mtx" / "locations.csv").write_text("location,dof\nH1,1\nA,3\nB,5\n")
    (tmp / "mtx" / "case.toml").write_text(MODAL.replace(
        'kind = "modal"\nfrequencies = [10.0, 30.0]\nshapes = "shapes.csv"',
        'kind = "matrices"\nmass = "M.mtx"\nstiffness = "K.mtx"\nlocations = "locations.csv"'
        '\nfmax = 10.0'))
    (tmp / "bad_toml.toml").write_text("[beam\nlength = 1\n")
    (tmp / "unknown.toml").write_text("[damping]\nmystery = 1\n")
    (tmp / "negative.toml").write_text("[beam]\nlength = -2.0\n")
    (tmp / "tiny_hole.toml").write_text(DEFAULT_CASE_TOML.replace("diameter = 0.010",
                                                                  "diameter = 0.0001", 1))
    (tmp / "measured_header.csv").write_text("force,freq,P6\n1,10,1\n1,11,1\n1,12,1\n")
    (tmp / "measured_value.csv").write_text("force,frequency,P6\n1,10,1\n1,11,x\n1,12,1\n")
    (tmp / "measured_few.csv").write_text("force,frequency,P6\n1,10,1\n1,11,2\n")
    (tmp / "measured_ok.csv").write_text("force,frequency,P6\n1,10,1\n1,11,2\n1,12,3\n")
    (tmp / "table_ok.csv").write_text("frequency,velocity_amplitude,damping,added_mass\n"
                                      "10,0.1,1,0.001\n10,1,2,0.001\n")
    table = "frequency,velocity_amplitude,damping,added_mass\n10,0.1,1,0.001\n"
    for name, header in BAD_TABLE_HEADERS.items():
        (tmp / f"table_{name}.csv").write_text(header + "\n" + table)
    (tmp / "gas_viscosity.toml").write_text("[damper]\ngas_viscosity = 100\n")
    (tmp / "gas_density.toml").write_text("[damper]\ngas_density = 1e10\n")
    for name, table in DESIGN_TABLES.items():
        (tmp / f"design_{name}.toml").write_text(f"[design]\n{table}\n")
    return {"fmu": fmu_path}


FAST = ["--backend", "inprocess"]
#: Tables whose header lines must stop a reader (issue: nothing silently partial).
BAD_TABLE_HEADERS = {
    "setup_json": '# setup: {"parameters": {"hole_diameter": 0.008',
    "setup_list": "# setup: [1, 2]",
    "setup_parameters": '# setup: {"parameters": "hole_diameter=0.008"}',
    "partial": "# partial: 1 of 4 points",
}
RANDOM_TIME = ["random", "--method", "time", *FAST]

#: [design] tables that cannot be designed (design_<name>.toml)
DESIGN_TABLES = {"packing": "packing = [0.1, 1.2]", "depth": "depth = [0.005, 0.02]",
                 "both": "packing = [0.2, 0.5]\nheadspace = [0.001, 0.002]",
                 "unknown": "colour = 1", "powders": 'powders = ["sand"]',
                 "locations": "locations = [0.5, 0.6]",
                 "reversed": "packing = [0.6, 0.3]"}

#: (id, command line with {tmp} and {fmu} placeholders, text the line must hold)
CASES = [
    # the ten of the issue
    ("free-duration-0.05", ["free", "--duration", "0.05", *FAST], "--duration = 0.05"),
    ("free-duration-0.3", ["free", "--duration", "0.3", *FAST], "--duration = 0.3"),
    ("export-out-file", ["export", "--kind", "modal", "--out", "{tmp}/a_file.txt"],
     "a file, not a folder"),
    ("frf-out-file", ["frf", "--method", "hb", "--fmax", "20", *FAST, "--out",
                      "{tmp}/a_file.txt"], "a file, not a folder"),
    ("frf-out-proc", ["frf", "--method", "hb", "--fmax", "20", *FAST, "--out", "/proc/x"],
     "--out = '/proc/x': cannot be written"),
    ("export-out-proc", ["export", "--kind", "modal", "--out", "/proc/x"], "cannot be written"),
    ("free-out-proc", ["free", *FAST, "--out", "/proc/x/y"], "cannot be written"),
    ("study-out-proc", ["study", "packing", *FAST, "--out", "/proc/x"], "cannot be written"),
    ("run-out-proc", ["run", "--quick", *FAST, "--out", "/proc/x"], "cannot be written"),
    ("calibrate-out-proc", ["calibrate", "--measured", "{tmp}/measured_few.csv", *FAST,
                            "--out", "/proc/x"], "cannot be written"),
    ("out-under-a-file", ["frf", "--method", "hb", *FAST, "--out", "{tmp}/a_file.txt/sub"],
     "is a file, not a folder"),
    ("frf-fmu-nobinary", ["frf", "--method", "hb", "--fmax", "20", "--fmu",
                          "{tmp}/nobinary.fmu"], "no binary for this platform"),
    ("modes-fmu-nobinary", ["modes", "--json", "--fmu", "{tmp}/nobinary.fmu"],
     "binaries/linux64/ParticleDamper.so"),
    ("frf-fmu-devnull", ["frf", "--method", "hb", "--fmu", "/dev/null"], "not a regular file"),
    ("free-fmu-devnull", ["free", "--fmu", "/dev/null"], "not a regular file"),
    ("frf-fmu-folder", ["frf", "--method", "hb", "--fmu", "{tmp}/a_folder"],
     "a folder, not an FMU file"),
    ("modes-fmu-folder", ["modes", "--fmu", "{tmp}/a_folder"], "a folder, not an FMU file"),
    ("shapes-missing-column", ["modes", "--case", "{tmp}/short/case.toml"],
     "missing column mode_2"),
    ("matrices-wrong-size", ["modes", "--case", "{tmp}/mtx/case.toml"], "M.mtx: 5 x 5"),
    ("study-values-1.5", ["study", "packing", "--values", "1.5", *FAST], "--values = 1.5"),
    # FMU files
    ("fmu-missing", ["frf", "--method", "hb", "--fmu", "{tmp}/none.fmu"], "no such file"),
    ("fmu-not-zip", ["frf", "--method", "hb", "--fmu", "{tmp}/notzip.fmu"], "not a zip"),
    ("fmu-no-model-description", ["free", "--fmu", "{tmp}/nomd.fmu"],
     "no modelDescription.xml"),
    # common options
    ("packing-1.5", ["modes", "--packing", "1.5"], "--packing = 1.5"),
    ("packing-text", ["modes", "--packing", "lots"], "--packing = 'lots'"),
    ("packing-0", ["modes", "--packing", "0"], "--packing = 0.0"),
    ("particles-sand", ["modes", "--particles", "sand"], "--particles = 'sand'"),
    ("step-negative", ["modes", "--step", "-1"], "--step = -1.0"),
    ("step-too-long", ["free", "--step", "0.5"], "--step = 0.5"),
    ("bed-model-3", ["modes", "--bed-model", "3"], "--bed-model = 3"),
    ("backend-x", ["modes", "--backend", "gpu"], "--backend = 'gpu'"),
    ("coupling-x", ["modes", "--coupling", "sideways"], "--coupling = 'sideways'"),
    # case files
    ("case-missing", ["modes", "--case", "{tmp}/nothere.toml"], "nothere.toml"),
    ("case-bad-toml", ["modes", "--case", "{tmp}/bad_toml.toml"], "bad_toml.toml"),
    ("case-unknown-field", ["modes", "--case", "{tmp}/unknown.toml"], "damping.mystery"),
    ("case-negative-length", ["free", "--case", "{tmp}/negative.toml", *FAST],
     "beam.length = -2.0"),
    ("case-hole-smaller-than-grain", ["free", "--case", "{tmp}/tiny_hole.toml", *FAST],
     "hole_diameter"),
    # frf
    ("frf-fmin-0", ["frf", "--fmin", "0", *FAST], "--fmin = 0.0"),
    ("frf-fmax-negative", ["frf", "--fmax", "-1", *FAST], "--fmax = -1.0"),
    ("frf-fmax-below-fmin", ["frf", "--fmin", "10", "--fmax", "5", *FAST], "--fmax = 5.0"),
    ("frf-df-0", ["frf", "--df", "0", *FAST], "--df = 0.0"),
    ("frf-method-x", ["frf", "--method", "fast", *FAST], "--method = 'fast'"),
    ("frf-dwell-x", ["frf", "--dwell", "forever", *FAST], "--dwell = 'forever'"),
    ("frf-hb-dwell", ["frf", "--method", "hb", "--dwell", "continue", *FAST],
     "only with --method cosim"),
    ("frf-hb-workers", ["frf", "--method", "hb", "--workers", "2", *FAST],
     "only with --method cosim"),
    ("frf-workers-0", ["frf", "--workers", "0", *FAST], "--workers = 0"),
    ("frf-excite-9", ["frf", "--excite", "9", *FAST], "--excite = 9"),
    ("frf-excite-name", ["frf", "--excite", "Q7", *FAST], "--excite = 'Q7'"),
    ("frf-imported-excite", ["frf", "--case", "{tmp}/modal/case.toml", "--excite", "C",
                             *FAST], "--excite = 'C'"),
    # study
    ("study-kind-x", ["study", "stiffness", *FAST], "study = 'stiffness'"),
    ("study-values-text", ["study", "packing", "--values", "a,b", *FAST], "--values = 'a,b'"),
    ("study-values-negative", ["study", "density", "--values", "-3", *FAST],
     "--values = '-3'"),
    ("study-values-empty", ["study", "packing", "--values", ",", *FAST], "--values = ','"),
    ("study-aspect-no-fit", ["study", "aspect", "--values", "9,10", *FAST],
     "no value gave a hole that fits"),
    ("study-point-9", ["study", "packing", "--point", "9", *FAST], "--point = 9"),
    ("study-modes-0", ["study", "packing", "--modes", "0", *FAST], "--modes = 0"),
    ("study-aspect-imported", ["study", "aspect", "--case", "{tmp}/modal/case.toml", *FAST],
     "not for an imported structure"),
    # free, modes, export, run
    ("free-duration-negative", ["free", "--duration", "-1", *FAST], "--duration = -1.0"),
    ("free-duration-huge", ["free", "--duration", "1000", *FAST], "--duration = 1000.0"),
    ("modes-count-0", ["modes", "--count", "0"], "--count = 0"),
    ("modes-count-huge", ["modes", "--count", "100000", *FAST], "--count = 100000"),
    ("export-kind-x", ["export", "--kind", "stl"], "--kind = 'stl'"),
    ("run-imported", ["run", "--case", "{tmp}/modal/case.toml", *FAST],
     "for an imported structure use"),
    ("export-ssp-name", ["export", "--kind", "ssp", "--out", "{tmp}/rig.zip"],
     "rig.zip': a file name ending in .ssp"),
    # transient, ssp-check
    ("transient-jacobi-alpha", ["transient", "--coupling", "jacobi", *FAST],
     "--coupling = 'jacobi': with the generalized-alpha integrator one of"),
    ("transient-implicit-exact", ["transient", "--integrator", "exact-modal", "--coupling",
                                  "implicit", *FAST],
     "--coupling = 'implicit': with the exact-modal integrator one of explicit, jacobi"),
    ("transient-integrator-x", ["transient", "--integrator", "rk4"], "--integrator = 'rk4'"),
    ("transient-stop-0", ["transient", "--stop-time", "0", *FAST], "--stop-time = 0.0"),
    ("ssp-check-missing", ["ssp-check", "{tmp}/none.ssp"],
     "none.ssp': an archive of export --kind ssp"),
    ("ssp-check-not-ssp", ["ssp-check", "{tmp}/a_file.txt"],
     "a_file.txt': an archive of export --kind ssp"),
    ("ssp-check-masters", ["ssp-check", "{tmp}/a_file.txt", "--masters", "omsimulator"],
     "--masters = 'omsimulator': a comma list out of ecos, ecospy, libcosim, container"),
    # design
    ("design-packing-1.2", ["design", "--case", "{tmp}/design_packing.toml", *FAST],
     "design.packing = [0.1, 1.2]: [low, high] with 0 < low < high < 1"),
    ("design-packing-reversed", ["design", "--case", "{tmp}/design_reversed.toml", *FAST],
     "design.packing = [0.6, 0.3]"),
    ("design-depth-over-thickness", ["design", "--case", "{tmp}/design_depth.toml", *FAST],
     "design.depth = [0.005, 0.02]: [low, high] with 0 < low < high < beam.thickness"),
    ("design-packing-and-headspace", ["design", "--case", "{tmp}/design_both.toml", *FAST],
     "design.headspace"),
    ("design-unknown-key", ["design", "--case", "{tmp}/design_unknown.toml", *FAST],
     "design.colour"),
    ("design-powder-unknown", ["design", "--case", "{tmp}/design_powders.toml", *FAST],
     "design.powders = ['sand']"),
    ("design-too-few-locations", ["design", "--case", "{tmp}/design_locations.toml", *FAST],
     "4 or more distinct positions"),
    ("design-budget-below-lightest", ["design", "--mass-budget", "0.0001", *FAST],
     "--mass-budget = 0.0001: >= "),
    ("design-modes-9", ["design", "--modes", "1,9", *FAST], "--modes = '1,9'"),
    ("design-force-0", ["design", "--force", "0", *FAST], "--force = 0.0"),
    ("design-pick-x", ["design", "--pick", "best", *FAST], "--pick = 'best'"),
    ("design-evaluations-0", ["design", "--evaluations", "0", *FAST], "--evaluations = 0"),
    ("design-out-proc", ["design", *FAST, "--out", "/proc/x"], "cannot be written"),
    ("design-packing-with-a-table", ["design", "--bed-model", "2", "--table",
                                     "{tmp}/table_ok.csv", *FAST], "not with bed_model = 2"),
    # calibrate
    ("calibrate-missing-file", ["calibrate", "--measured", "{tmp}/nothere.csv", *FAST],
     "nothere.csv"),
    ("calibrate-bad-header", ["calibrate", "--measured", "{tmp}/measured_header.csv", *FAST],
     "frequency"),
    ("calibrate-bad-value", ["calibrate", "--measured", "{tmp}/measured_value.csv", *FAST],
     "row 3"),
    ("calibrate-few-rows", ["calibrate", "--measured", "{tmp}/measured_few.csv", *FAST],
     "at least 3 are needed"),
    ("calibrate-fit-x", ["calibrate", "--measured", "{tmp}/measured_few.csv", "--fit", "nope",
                         *FAST], "--fit = 'nope'"),
    ("calibrate-too-few-values", ["calibrate", "--measured", "{tmp}/measured_ok.csv", "--fit",
                                  "strain_rate_invariant,damping_scale,zeta", *FAST],
     "--measured = "),
    ("calibrate-restitution-paper", ["calibrate", "--measured", "{tmp}/measured_ok.csv",
                                     "--fit", "bed_restitution", *FAST], "bed_restitution"),
    ("random-band-above-nyquist", [*RANDOM_TIME, "--band", "20000,30000", "--level", "0.1",
                                   "--duration", "0.0128", "--seeds", "1"],
     "--band = '20000,30000': a band below the step's Nyquist frequency 5000 Hz"),
    ("random-step-under-band", [*RANDOM_TIME, "--band", "10,450", "--level", "0.1",
                                "--step", "1e-2"], "Nyquist frequency 50 Hz (--step 0.01 s)"),
    ("random-duration-huge", [*RANDOM_TIME, "--band", "10,450", "--level", "0.1",
                              "--duration", "1e12"], "--duration = 1000000000000.0: 0 < duration <= 3600"),
    ("random-duration-huge-linearized", ["random", "--band", "10,450", "--level", "0.1",
                                         "--duration", "1e12", *FAST],
     "--duration = 1000000000000.0: 0 < duration <= 3600"),
    ("random-duration-above-the-steps", [*RANDOM_TIME, "--band", "10,450", "--level", "0.1",
                                         "--duration", "3000"],
     "--duration = 3000.0: at most 400 s (4e+06 steps of 0.0001 s)"),
    ("random-band-no-level", ["random", "--band", "10,450", *FAST], "needs --level"),
    ("random-level-text", ["random", "--band", "10,450", "--level", "x", *FAST],
     "--level = 'x'"),
    ("table-setup-not-json", ["case", "--bed-model", "2", "--table",
                              "{tmp}/table_setup_json.csv"], "not valid JSON"),
    ("table-setup-list", ["case", "--bed-model", "2", "--table", "{tmp}/table_setup_list.csv"],
     "not an object"),
    ("table-setup-parameters-text", ["case", "--bed-model", "2", "--table",
                                     "{tmp}/table_setup_parameters.csv"], "not an object"),
    ("table-partial", ["case", "--bed-model", "2", "--table", "{tmp}/table_partial.csv"],
     "1 of 4 points"),
    ("damper-gas-viscosity", ["case", "--case", "{tmp}/gas_viscosity.toml"],
     "gas_viscosity"),
    ("damper-gas-density", ["case", "--case", "{tmp}/gas_density.toml"], "gas_density"),
]

#: The damper tools' errors: (id, command line, text).
DAMPER_CASES = [
    ("build-out-proc", ["build", "--out", "/proc/x"], "--out = '/proc/x': cannot be written"),
    ("build-out-file", ["build", "--out", "{tmp}/a_file.txt"], "a file, not a folder"),
    ("characterize-out-file", ["characterize", "--out", "{tmp}/a_file.txt", "--fmu", "{fmu}"],
     "a file, not a folder"),
    ("characterize-set-x", ["characterize", "--out", "{tmp}/c", "--set", "colour=3"],
     "--set 'colour=3'"),
    ("characterize-set-range", ["characterize", "--out", "{tmp}/c", "--set",
                                "restitution=1.7"], "restitution = 1.7"),
    ("characterize-range", ["characterize", "--out", "{tmp}/c", "--fmin", "10", "--fmax",
                            "5"], "minimum 10.0 is above maximum 5.0"),
    ("dem-frequencies-negative", ["dem", "--out", "{tmp}/d", "--frequencies", "-5",
                                  "--amplitudes", "0.1"], "--frequencies = '-5'"),
    ("dem-amplitudes-text", ["dem", "--out", "{tmp}/d", "--frequencies", "75",
                             "--amplitudes", "fast"], "--amplitudes = 'fast'"),
    ("dem-set-range", ["dem", "--out", "{tmp}/d", "--frequencies", "75", "--amplitudes",
                       "0.1", "--set", "packing_ratio=1.5"], "packing_ratio = 1.5"),
    ("dem-grain-too-big", ["dem", "--out", "{tmp}/d", "--frequencies", "75", "--amplitudes",
                           "0.1", "--grain-diameter", "0.008"], "grain_diameter = 0.008"),
    ("dem-out-file", ["dem", "--out", "{tmp}/a_file.txt", "--frequencies", "75",
                      "--amplitudes", "0.1"], "a file, not a folder"),
    ("dem-cycles-1", ["dem", "--out", "{tmp}/d", "--frequencies", "75", "--amplitudes",
                      "0.1", "--cycles", "1"], "cycles = 1"),
    ("characterize-fmu-folder", ["characterize", "--out", "{tmp}/c", "--fmu",
                                 "{tmp}/a_folder"], "a folder, not an FMU file"),
    ("characterize-fmin-text", ["characterize", "--out", "{tmp}/c", "--fmin", "abc"],
     "--fmin = 'abc': a finite number > 0 [Hz]"),
    ("characterize-nf-text", ["characterize", "--out", "{tmp}/c", "--nf", "many"],
     "--nf = many: an integer >= 1"),
    ("dem-modulus-inf", ["dem", "--out", "{tmp}/d", "--frequencies", "75", "--amplitudes",
                         "0.1", "--modulus", "inf"], "--modulus = 'inf': comma-separated finite numbers > 0 [Pa]"),
    ("dem-max-cycles-below-cycles", ["dem", "--out", "{tmp}/d", "--frequencies", "75",
                                     "--amplitudes", "0.1", "--max-cycles", "4"],
     "--max-cycles = 4: an integer >= --cycles (8)"),
    ("dem-set-gas-viscosity", ["dem", "--out", "{tmp}/d", "--frequencies", "75",
                               "--amplitudes", "0.1", "--set", "gas_viscosity=100"],
     "gas_viscosity = 100.0 is not allowed: 0 <= gas_viscosity <= 0.0001"),
    ("build-table-setup-list", ["build", "--out", "{tmp}/b", "--table",
                                "{tmp}/table_setup_list.csv"], "not an object"),
    ("build-table-partial", ["build", "--out", "{tmp}/b", "--table",
                             "{tmp}/table_partial.csv"], "1 of 4 points"),
]


def _run(main, argv, capsys):
    try:
        status = main(argv)
    except SystemExit as stop:          # argparse's usage errors
        status = stop.code
    captured = capsys.readouterr()
    return status, captured.err


def _no_dampers(monkeypatch):
    """Opening a damper (FMU instances or in-process cores) fails the test: every
    refusal must come before any computation."""
    from beam_host.dampers.fmu_backend import FmuBank
    from beam_host.dampers.inprocess import InProcessBank
    from damper_fmu.importer.fmi import ExtractedFmu

    def refuse(self, *args, **kwargs):
        raise AssertionError(f"{type(self).__name__} opened before the input was refused")

    for cls in (FmuBank, InProcessBank, ExtractedFmu):
        monkeypatch.setattr(cls, "__init__", refuse)


def _check(main, tmp_path, fmu_path, monkeypatch, capsys, argv, needle):
    _no_dampers(monkeypatch)
    work = tmp_path / "work"
    work.mkdir()
    values = _inputs(work, fmu_path)
    monkeypatch.chdir(work)
    before = _files(work)
    argv = [a.format(tmp=work, fmu=values["fmu"]) for a in argv]
    status, err = _run(main, argv, capsys)
    lines = err.strip().splitlines()
    assert status == 2, f"{argv}: status {status}, stderr {err!r}"
    assert len(lines) == 1, f"{argv}: {len(lines)} lines on stderr: {err!r}"
    assert "Traceback" not in err, err
    assert needle in lines[0], f"{needle!r} not in: {lines[0]}"
    after = _files(work)
    assert after == before, f"{argv} wrote {sorted(map(str, after - before))}"
    assert not Path("/proc/x").exists()


@pytest.mark.parametrize("argv,needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_bad_host_input_exits_2_with_one_line_and_writes_nothing(
        tmp_path, fmu_path, monkeypatch, capsys, argv, needle):
    _check(cli.main, tmp_path, fmu_path, monkeypatch, capsys, argv, needle)


@pytest.mark.parametrize("argv,needle", [c[1:] for c in DAMPER_CASES],
                         ids=[c[0] for c in DAMPER_CASES])
def test_a_bad_damper_tool_input_exits_2_with_one_line_and_writes_nothing(
        tmp_path, fmu_path, monkeypatch, capsys, argv, needle):
    _check(damper_cli.main, tmp_path, fmu_path, monkeypatch, capsys, argv, needle)


def test_there_are_at_least_fifty_cases():
    assert len(CASES) + len(DAMPER_CASES) >= 50, len(CASES) + len(DAMPER_CASES)


def test_the_api_refuses_what_the_cli_refuses_with_the_same_message(tmp_path, capsys,
                                                                      monkeypatch):
    """Each rule lives in the function that owns it: called from Python it raises
    InputError naming the parameter, and the CLI's line is that message under the
    option's name."""
    import beam_host as bh
    from beam_host.experiments.calibration import Level, Measurement
    from beam_host.runtime import Runtime

    (tmp_path / "shapes.csv").write_text(SHAPES)
    (tmp_path / "case.toml").write_text(MODAL)
    imported = bh.load_case(tmp_path / "case.toml").with_options(backend="inprocess")
    case = bh.default_case().with_options(backend="inprocess")
    data = Measurement("m.csv", ("P6",), [Level(1.0, [10.0, 11.0, 12.0], [10.0, 11.0, 12.0],
                                                {"P6": [1.0, 2.0, 3.0]})])
    rules = [
        (lambda: bh.run_study(imported, "aspect", [1.0]),
         ["study", "aspect", "--case", str(tmp_path / "case.toml"), *FAST]),
        (lambda: bh.run_study(case, "packing", [1.5]),
         ["study", "packing", "--values", "1.5", *FAST]),
        (lambda: bh.compute_frf(case, [10.0, 11.0], "hb", dwell="continue"),
         ["frf", "--method", "hb", "--dwell", "continue", *FAST]),
        (lambda: bh.compute_frf(case, [10.0, 11.0], "hb", Runtime(workers=2)),
         ["frf", "--method", "hb", "--workers", "2", *FAST]),
        (lambda: bh.compute_free(case, 0.3),
         ["free", "--duration", "0.3", *FAST]),
        (lambda: bh.calibrate(case, data, fit=("bed_restitution",)), None),
    ]
    monkeypatch.chdir(tmp_path)
    for call, argv in rules:
        with pytest.raises(bh.InputError) as info:
            call()
        err = info.value
        if argv is None:
            assert err.name == "fit" and "bed_model = 1" in err.allowed, err
            continue
        status, line = _run(cli.main, argv, capsys)
        assert status == 2, (argv, line)
        assert line.strip().endswith(f": {err.allowed}"), f"API: {err}\nCLI: {line}"
        assert f"{cli.option_name(err.name)} = " in line, (err.name, line)


@pytest.mark.parametrize("changes,name", [
    (dict(dwell="forever"), "dwell"), (dict(tol=0.0), "tol"), (dict(tol=True), "tol"),
    (dict(min_periods=0), "min_periods"), (dict(max_periods=2, min_periods=3), "max_periods"),
    (dict(measure_periods=1.5), "measure_periods"),
    (dict(min_steps_per_period=4), "min_steps_per_period"),
])
def test_a_stepped_sine_protocol_is_checked_once_naming_its_field(changes, name):
    import beam_host as bh

    with pytest.raises(bh.InputError) as info:
        bh.Protocol(**changes)
    assert info.value.name == name and repr(changes[name]) in str(info.value), info.value
    assert bh.Protocol(**{**changes, name: getattr(bh.Protocol(), name)}) is not None, \
        "the other fields are allowed"
