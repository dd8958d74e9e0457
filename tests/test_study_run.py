"""`study` and `run`: files, report, interruption."""

import csv
import math
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import scipy.optimize

from beam_host.case import default_case
from beam_host.structures.structure import assemble
from damper_fmu.component.model import DamperParameters, particle_mass
from figures import assert_figure
from reference import direct_inertance

STUDY_COLUMNS = ["value", "mode", "point", "particle_mass", "a_f", "a_p", "delta_a",
                 "delta_a_per_mass"]


def empty_peak(case, point: int, f_guess: float) -> float:
    """The empty beam's resonance peak at P<point> near f_guess by an independent
    search on the direct solve."""
    s = assemble(case, "empty")
    res = scipy.optimize.minimize_scalar(
        lambda f: -abs(direct_inertance(s, [f], 6)[0, point - 1]),
        bounds=(0.99 * f_guess, 1.01 * f_guess), method="bounded",
        options={"xatol": 1e-9 * f_guess})
    return -res.fun


def beam_host(*args, **kw):
    return subprocess.run([sys.executable, "-m", "beam_host", *map(str, args)],
                          capture_output=True, text=True, timeout=900, **kw)


@pytest.mark.parametrize("kind,values,rows", [("packing", "0.4,0.7", 2),
                                              ("density", "7858,17000", 2),
                                              ("aspect", "0.5,1.0", 1)])
def test_study_writes_csv_and_figure(tmp_path, kind, values, rows):
    done = beam_host("study", kind, "--values", values, "--modes", "1", "--backend",
                     "inprocess", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "study.csv") as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == STUDY_COLUMNS, list(table[0])
    assert len(table) == rows, table
    base = default_case()
    f1 = assemble(base, "empty").natural_frequencies(1)[0][0]
    for r in table:
        if kind == "packing":
            variant = base.with_options(packing_ratio=float(r["value"]))
        elif kind == "density":
            sets = dict(base.particle_sets)
            sets["tungsten"] = dict(sets["tungsten"], particle_density=float(r["value"]))
            variant = base.with_options(particle_sets=sets, packing_ratio=0.9)
        else:
            variant = None                       # the hole's shape changes the beam
        if variant is not None:
            mp = sum(particle_mass(DamperParameters(**variant.damper_parameters(j)))
                     for j in range(4))
            assert float(r["particle_mass"]) == pytest.approx(mp, rel=1e-15), r
            # the refined empty peak: the same maximum an independent search finds
            assert float(r["a_f"]) == pytest.approx(empty_peak(variant, 6, f1), rel=1e-7), r
    if kind == "aspect":
        assert "no longer fits" in done.stderr, "D/h = 0.5 makes a 16.9 mm deep hole"
    assert_figure(tmp_path / "study.png", min_size=(1000, 400))


@pytest.mark.slow
def test_study_trends(tmp_path):
    """Higher packing and density lower the loaded peak; a larger D/h raises it."""
    for kind, values, falls in (("packing", "0.4,0.7", True), ("density", "7858,17000", True),
                                ("aspect", "1.0,2.0", False)):
        out = tmp_path / kind
        done = beam_host("study", kind, "--values", values, "--modes", "1", "--backend",
                         "inprocess", "--out", out)
        assert done.returncode == 0, done.stderr
        with open(out / "study.csv") as fh:
            a_p = [float(r["a_p"]) for r in csv.DictReader(fh)]
        assert (a_p[1] < a_p[0]) == falls, (kind, a_p)


@pytest.mark.slow
def test_run_quick_writes_a_complete_report(tmp_path, fmu_path, monkeypatch, capsys):
    """In this process, serially, so that the damping curves can be counted: one
    per distinct damper configuration (the runtime keeps them)."""
    from beam_host import cli
    from beam_host.solvers.harmonic import DampingCurve

    built = []
    real = DampingCurve.__init__

    def counting(self, shared, params, discretization=None, bed_steps=None):
        built.append((tuple(params), repr(discretization and vars(discretization)),
                      bed_steps))
        real(self, shared, params, discretization, bed_steps)

    monkeypatch.setattr(DampingCurve, "__init__", counting)
    start = time.perf_counter()
    status = cli.main(["run", "--quick", "--workers", "1", "--fmu", str(fmu_path), "--out",
                       str(tmp_path)])
    elapsed = time.perf_counter() - start
    assert status == 0, capsys.readouterr().err[-3000:]
    assert built, "no damping curve was built"
    assert len(built) == len(set(built)), \
        f"{len(built)} damping curves for {len(set(built))} distinct configurations"
    report = (tmp_path / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", report)
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    # the first screen's three-model FRFs at P6 and P5; free 0.4, 0.8 (each decay and
    # damping against amplitude); FRFs: 5 at P6, 2 at P5, 2 steel; the cosim check;
    # 3 studies; the bed map
    assert len(images) == 2 + 2 * 2 + 9 + 1 + 3 + 1, f"{len(images)} figures"
    assert sum(image.endswith("/decay.png") for image in images) == 2, images
    for link in links:
        assert (tmp_path / link).is_file(), f"report links a missing file {link}"
    for image in images:
        assert_figure(tmp_path / image)
    for heading in ("How much the resonances drop", "Reading the results", "Free vibration",
                    "Frequency response", "Co-simulation against",
                    "Parameter studies", "findings against the model",
                    "Two readings of the packing ratio", "How far to trust a prediction"):
        assert heading in report, heading
    assert report.index("How much the resonances drop") < report.index("Free vibration"), \
        "the drops are not the first thing the report says"
    check_first_screen(report, tmp_path)
    check_peak_shift_trend(report)
    # every FRF peak row names Gamma and eta_bed against the bounds
    frf_rows = [line for line in report.splitlines()
                if line.startswith("| tungsten |") or line.startswith("| steel |")]
    assert len(frf_rows) == 9 * 3, len(frf_rows)
    for line in frf_rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        gamma, eta = float(cells[13]), float(cells[14].split()[0])
        assert gamma > 0 and eta > 0, line
        assert ("(> 4/π)" in cells[14]) == (eta > 4 / math.pi), line
        # P6: a_f -> a_p, drop in % and dB from the same two numbers (to print precision)
        a_f, a_p = (float(x) for x in cells[9].split("→"))
        assert float(cells[10]) == pytest.approx(100 * (1 - a_p / a_f), abs=0.06), line
        assert float(cells[11]) == pytest.approx(20 * math.log10(a_f / a_p), abs=0.06), line
    assert not list(tmp_path.rglob("*.partial")), "temporary files left"
    print(f"run --quick took {elapsed:.0f} s")


def _table_after(report: str, heading: str) -> list:
    """The cells of the first markdown table after ``heading``, a list per row."""
    lines = report[report.index(heading):].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def check_first_screen(report: str, folder) -> None:
    """The first table per excitation: drops in % and dB from the refined peaks of
    the same row and of the run's own FRF files; verdicts from Γ and η_bed."""
    import json

    from beam_host.case import default_case
    from beam_host.dampers.dem_tables import matching_table
    from beam_host.experiments.reading import dem_reason, dem_verdict
    from damper_fmu.component import read_table

    table = read_table(matching_table(default_case()))
    assert "Outside the DEM table" not in report, "a rig peak outside the shipped table"
    for excited in ("P6", "P5"):
        rows = _table_after(report, f"### Excited at {excited}")
        # the default rig has a shipped DEM table: all three models
        assert {r[2] for r in rows} == {"paper's model", "bouncing bed", "DEM table"}, rows
        assert {int(r[0]) for r in rows} >= {1, 2, 3}, "modes 1-3 in the first table"
        peaks = {}
        section = report[report.index(f"### Excited at {excited}"):]
        assert "Against the DEM table:" in section.split("###")[1], \
            "no sentence on which model the DEM supports"
        assert (folder / f"headline_{excited.lower()}.png").stat().st_size > 0
        for model, name in (("paper's model", "paper"), ("bouncing bed", "bed"),
                            ("DEM table", "dem")):
            summary = json.loads((folder / f"headline_{excited.lower()}_{name}" /
                                  "summary.json").read_text())
            assert summary["peaks_refined"], "the first table's peaks are the refined ones"
            for p in summary["peaks"]:
                peaks[(model, p["mode"], f"P{p['point']}")] = p
        for r in rows:
            mode, point, model = int(r[0]), r[1], r[2]
            a_f, f_f, a_p, f_p = map(float, r[3:7])
            percent, db, gamma, eta = map(float, r[7:11])
            pk = peaks[(model, mode, point)]
            # the table prints the refined peaks (to its printed digits)
            assert a_f == pytest.approx(pk["a_f"], abs=0.006), (r, pk)
            assert a_p == pytest.approx(pk["a_p"], abs=6e-4), (r, pk)
            assert f_p == pytest.approx(pk["frequency_loaded"], abs=6e-4), (r, pk)
            # % and dB are 100 (1 - a_p/a_f) and 20 log10(a_f/a_p) of the refined peaks
            assert percent == pytest.approx(100 * (1 - pk["a_p"] / pk["a_f"]), abs=0.006), r
            assert db == pytest.approx(20 * math.log10(pk["a_f"] / pk["a_p"]), abs=0.006), r
            # the verdict follows from the same row's Gamma and eta_bed
            if model == "DEM table":      # inside the table, its error small: reference
                want = dem_verdict(table, gamma, f_p)
                assert want != "extrapolated", f"a rig peak outside the shipped table: {r}"
                reason = dem_reason(table, gamma, f_p)
                if want == "not converged":       # the report says why, beside it
                    want = f"{want} ({reason})"
                else:
                    assert reason == "", (r, reason)
            elif model == "paper's model":
                want = "locked bed" if gamma < 1 else \
                    ("outside the bound" if eta > 0.5 else "trusted")
            else:
                want = "locked bed" if gamma < 1 or eta == 0 else \
                    ("outside the bound" if eta > 4 / math.pi else "trusted")
            assert r[11] == want, f"verdict {r[11]!r}, Γ {gamma}, η_bed {eta}: {want!r}"
            # the gas's share of the bed's damping: none in the paper's dashpot
            if model == "paper's model":
                assert r[12] == "–", r
            else:
                assert 0 <= float(r[12]) <= 100, r


def check_peak_shift_trend(report: str) -> None:
    """Reading the results: the mode-1 peak sits above the loaded natural frequency
    by more as the damping the drop implies grows (the one-mode law
    w_n / sqrt(1 - 2 zeta^2)), for the tungsten packing series."""
    rows = [r for r in _table_after(report, "Why the damped peak moves up")
            if r[0].startswith("tungsten")]
    assert len(rows) == 5, rows
    ratio = [float(r[3]) for r in rows]
    zeta = [float(r[4]) if not r[4].startswith(">") else math.inf for r in rows]
    assert all(x > 1 for x in ratio), f"every damped peak above f_n: {ratio}"
    order = sorted(range(len(rows)), key=lambda i: zeta[i])
    assert all(ratio[a] <= ratio[b] for a, b in zip(order, order[1:])), \
        f"peak / f_n {ratio} does not grow with zeta {zeta}"


def _as_from_a_terminal() -> None:
    """The child's Ctrl-C as a shell gives it: SIGINT handled by default and not
    blocked. A test worker's own state (after the native libraries other tests
    loaded into it) is inherited through exec otherwise: an ignored or blocked
    SIGINT stays so, and the run never hears the test's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@pytest.mark.slow
def test_interrupted_run_leaves_no_report_and_no_truncated_file(tmp_path, fmu_path):
    """Interrupted while it writes its files: the files written are whole, none is
    half-written, and there is no report: an earlier run's report.md in the folder
    is gone too (the new files must not sit under an old report)."""
    (tmp_path / "report.md").write_text("# an earlier run's report\n")
    proc = subprocess.Popen([sys.executable, "-m", "beam_host", "run", "--quick", "--fmu",
                             str(fmu_path), "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_as_from_a_terminal)
    deadline = time.monotonic() + 600
    while not list(tmp_path.rglob("*.csv")) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.02)
    # Python drops a KeyboardInterrupt raised inside a __del__ or a ctypes callback
    # (an FMU's logger), so a single Ctrl-C can be lost: press it until the run stops
    while proc.poll() is None and time.monotonic() < deadline:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=0.5)
        except subprocess.TimeoutExpired:
            pass
    _, err = proc.communicate(timeout=120)
    mine = [line.strip() for line in open("/proc/self/status")
            if line.startswith(("SigBlk", "SigIgn"))]
    assert proc.returncode != 0, \
        f"the run finished before it was interrupted (the test's {mine}): {err[-2000:]}"
    assert "interrupted" in err, err[-2000:]
    assert not (tmp_path / "report.md").exists(), "a report after an interrupted run"
    assert not list(tmp_path.rglob("*.partial")), "temporary files left"
    written = list(tmp_path.rglob("*.csv"))
    assert written, "the run was interrupted before it wrote anything: nothing was checked"
    for path in written:
        with open(path) as fh:
            rows = list(csv.reader(fh))
        assert len(rows) > 1 and len({len(r) for r in rows}) == 1, f"{path} is truncated"


@pytest.mark.slow
def test_study_over_a_process_pool_equals_the_serial_run(tmp_path):
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        done = beam_host("study", "packing", "--values", "0.35,0.57,0.8", "--modes", "1",
                         "--backend", "inprocess", "--workers", workers, "--out", out)
        assert done.returncode == 0, done.stderr
        outs[workers] = (out / "study.csv").read_text()
    assert outs[1] == outs[2], "parallel study differs from the serial one"


@pytest.mark.slow
@pytest.mark.parametrize("method,fmax,modes", [("hb", 450.0, 3), ("cosim", 14.0, 1)])
def test_frf_and_study_report_the_same_refined_peaks(method, fmax, modes):
    # a zeta0 = 0.003 mode is 0.07 Hz wide: on a 1 Hz grid only a refined peak is its top
    from beam_host.experiments.frf import compute_frf, sweep_frequencies
    from beam_host.experiments.studies import run_study

    case = default_case().with_options(backend="inprocess")
    result = compute_frf(case, sweep_frequencies(10.0 if method == "cosim" else 1.0, fmax, 1.0),
                         method)
    rows = [r.peak for r in run_study(case, "packing", [case.packing_ratio], point=6,
                                      modes=modes).rows]
    assert len(rows) == modes, rows
    for row in rows:
        peak = next(p for p in result.peaks if p.point_name == "P6" and p.mode == row.mode)
        # both refine to a maximum; the study's on the continuous response, the
        # stepped sine's on its discrete one (Newmark's phase error: (w h)^2 / 12 ~ 5e-6)
        np.testing.assert_allclose(peak.a_f, row.a_f, rtol=5e-3,
                                   err_msg=f"{method} a_f of mode {row.mode} at P6")
        if method == "hb":
            np.testing.assert_allclose(peak.a_p, row.a_p, rtol=5e-3,
                                       err_msg=f"hb a_p of mode {row.mode} at P6")
