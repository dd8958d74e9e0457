"""`study` and `run`: files, report, interruption (issue 4, criteria 3-4)."""

import csv
import re
import signal
import subprocess
import sys
import time

import pytest

STUDY_COLUMNS = ["value", "mode", "point", "particle_mass", "a_f", "a_p", "delta_a",
                 "delta_a_per_mass"]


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
    assert list(table[0]) == STUDY_COLUMNS
    assert len(table) == rows, table
    for r in table:
        assert float(r["delta_a"]) == pytest.approx(float(r["a_f"]) - float(r["a_p"]))
        assert float(r["delta_a_per_mass"]) == pytest.approx(
            float(r["delta_a"]) / float(r["particle_mass"]))
    if kind == "aspect":
        assert "no longer fits" in done.stderr, "D/h = 0.5 makes a 16.9 mm deep hole"
    assert (tmp_path / "study.png").stat().st_size > 20_000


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


def test_run_quick_writes_a_complete_report(tmp_path, fmu_path):
    start = time.perf_counter()
    done = beam_host("run", "--quick", "--fmu", fmu_path, "--out", tmp_path)
    elapsed = time.perf_counter() - start
    assert done.returncode == 0, done.stderr[-3000:]
    report = (tmp_path / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", report)
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    # free 0.4, 0.8; FRFs: 5 at P6, 2 at P5, 2 steel; the cosim check; 3 studies
    assert len(images) == 2 + 9 + 1 + 3, f"{len(images)} figures"
    for link in links:
        assert (tmp_path / link).is_file(), f"report links a missing file {link}"
    for image in images:
        assert (tmp_path / image).read_bytes()[:4] == b"\x89PNG", image
    for heading in ("Free vibration", "Frequency response", "Co-simulation against",
                    "Parameter studies", "findings against the model"):
        assert heading in report, heading
    assert not list(tmp_path.rglob("*.partial")), "temporary files left"
    print(f"run --quick took {elapsed:.0f} s")


def test_interrupted_run_leaves_no_report_and_no_truncated_file(tmp_path, fmu_path):
    proc = subprocess.Popen([sys.executable, "-m", "beam_host", "run", "--quick", "--fmu",
                             str(fmu_path), "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(12)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0, "the run finished before it was interrupted"
    assert not (tmp_path / "report.md").exists(), "a report after an interrupted run"
    assert not list(tmp_path.rglob("*.partial")), "temporary files left"
    for path in tmp_path.rglob("*.csv"):
        with open(path) as fh:
            rows = list(csv.reader(fh))
        assert len(rows) > 1 and len({len(r) for r in rows}) == 1, f"{path} is truncated"


def test_study_over_a_process_pool_equals_the_serial_run(tmp_path):
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        done = beam_host("study", "packing", "--values", "0.35,0.57,0.8", "--modes", "1",
                         "--backend", "inprocess", "--workers", workers, "--out", out)
        assert done.returncode == 0, done.stderr
        outs[workers] = (out / "study.csv").read_text()
    assert outs[1] == outs[2], "parallel study differs from the serial one"
