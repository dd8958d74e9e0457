"""Faults survived (interfaces.md round 5; host-and-cosim.md section 12): a run
killed with SIGKILL leaves files that say they are partial, or none that look
whole; the rerun resumes; a Dask worker lost mid-sweep changes nothing; a full
disk is one line and status 3 with nothing half-written; two dem runs into one
folder at once are refused.

Each fault is made with the cheapest run that shows it (a 27-grain DEM bed, an
in-process design and study), so that together they cost well under a minute of
CPU.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The DEM points of the kill test: 4 points of 4 mm grains, 2 cycles each.
DEM = ["dem", "--set", "packing_ratio=0.4", "--grain-diameter", "4e-3", "--cycles", "2",
       "--max-cycles", "2", "--warmup", "1", "--frequencies", "75", "--amplitudes",
       "0.01,0.02,0.05,0.1", "--workers", "1"]
DEADLINE = 120.0             # s: the most any one run here may take


def _python(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT, timeout=DEADLINE, **kw)


def _kill_when(proc: subprocess.Popen, ready) -> None:
    """SIGKILL ``proc`` as soon as ``ready()`` holds (it must hold before the run ends)."""
    deadline = time.monotonic() + DEADLINE
    while not ready():
        assert proc.poll() is None, f"the run ended before the fault: {proc.communicate()}"
        assert time.monotonic() < deadline, "the run never reached the fault's point"
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.returncode


def _one_error_line(done: subprocess.CompletedProcess, code: int, *words) -> str:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == code, f"status {done.returncode}, not {code}: {done.stderr}"
    assert len(lines) == 1, f"not one line: {done.stderr}"
    for word in words:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    return lines[0]


def _dem_runs(out: Path) -> list:
    try:
        return json.loads((out / "dem.json").read_text())["runs"]
    except (OSError, ValueError, KeyError):
        return []


@pytest.fixture(scope="module")
def lammps(dem):
    """A usable LAMMPS (conftest's ``dem`` skips without one)."""
    return dem


@pytest.mark.slow
def test_a_dem_killed_after_its_first_point_leaves_a_partial_table_that_is_refused(
        tmp_path, lammps):
    out = tmp_path / "dem"
    proc = subprocess.Popen([sys.executable, "-m", "damper_fmu", *DEM, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    table = out / "table.csv"

    def points_in_table() -> int:
        try:
            return len([line for line in table.read_text().splitlines()
                        if line[:1].isdigit()])
        except OSError:
            return 0

    _kill_when(proc, lambda: points_in_table() >= 1)
    kept = _dem_runs(out)             # dem.json is written first: it has them all
    text = table.read_text()
    done = points_in_table()
    assert len(kept) >= done, f"dem.json holds {len(kept)} runs, the table {done} points"
    assert f"# partial: {done} of 4 points" in text.splitlines(), text[:2000]
    info = json.loads((out / "dem.json").read_text())
    assert (info["partial"], info["points_done"], info["points"]) == (True, len(kept), 4), \
        {k: info.get(k) for k in ("partial", "points_done", "points")}
    assert not list(out.rglob("*.partial")), "a temporary file left"
    # every reader refuses it, in one line naming how much it holds
    fmu_out = tmp_path / "fmu"
    _one_error_line(_python("damper_fmu", "build", "--table", table, "--out", fmu_out), 2,
                    f"{done} of 4 points", str(table))
    assert not fmu_out.exists() or not list(fmu_out.iterdir()), "an FMU was built"
    _one_error_line(_python("beam_host", "case", "--bed-model", "2", "--table", table), 2,
                    f"{done} of 4 points")
    # the rerun keeps the runs done and completes the table
    rerun = _python("damper_fmu", *DEM, "--out", out)
    assert rerun.returncode == 0, rerun.stderr
    text = table.read_text()
    assert not any(line.startswith("# partial") for line in text.splitlines()), text[:2000]
    rows = list(csv.reader(line for line in text.splitlines() if not line.startswith("#")))
    assert len(rows) == 5, rows
    after = {(r["velocity_amplitude"], r["wall_time"]) for r in _dem_runs(out)}
    assert {(r["velocity_amplitude"], r["wall_time"]) for r in kept} <= after, \
        "a run finished before the kill was run again"
    assert json.loads((out / "dem.json").read_text())["partial"] is False


@pytest.mark.slow
def test_a_dem_table_or_dem_json_it_cannot_read_is_one_line_and_left_alone(tmp_path, lammps,
                                                                          capsys):
    """--out holding a corrupt, non-UTF-8 or directory table.csv, or a corrupt
    dem.json: status 2, one line naming the file, the file untouched (in this
    process: the engine is checked once)."""
    import damper_fmu.__main__ as damper_cli

    cases = {"json": ("table.csv", "# setup: {not json\nfrequency\n".encode()),
             "utf8": ("table.csv", b"# setup: \xff\xfe\x00\n"),
             "folder": ("table.csv", None),
             "dem.json": ("dem.json", b"{\"runs\": [")}
    for name, (file, content) in cases.items():
        out = tmp_path / name
        out.mkdir()
        if content is None:
            (out / file).mkdir()
        else:
            (out / file).write_bytes(content)
        status = damper_cli.main([*DEM, "--out", str(out)])
        err = capsys.readouterr().err
        done = subprocess.CompletedProcess([], status, "", err)
        _one_error_line(done, 2, file, "cannot be read")
        if content is not None:
            assert (out / file).read_bytes() == content, f"{name}: {file} was changed"


def test_two_dem_runs_into_one_folder_at_once_the_second_is_refused(tmp_path, lammps):
    """A dem writing into a folder holds its lock (damper_fmu.tools.results.output_lock) for
    the whole run; a second one then stops before any work, in one line, and the
    first's files are untouched. Here this process holds the lock, as a first run
    would, so that the second surely meets it."""
    from damper_fmu.tools.results import output_lock

    out = tmp_path / "dem"
    with output_lock(out):
        (out / "table.csv").write_text("# the first run's\n")
        second = _python("damper_fmu", *DEM, "--out", out)
    _one_error_line(second, 2, "--out", "is writing into it now")
    assert (out / "table.csv").read_text() == "# the first run's\n", "the second wrote"
    assert sorted(p.name for p in out.iterdir()) == [".nopd.lock", "table.csv"]


@pytest.mark.slow
def test_a_design_killed_mid_search_resumes_from_its_evaluations(tmp_path):
    out = tmp_path / "design"
    args = ["design", "--backend", "inprocess", "--evaluations", "32", "--population", "8",
            "--workers", "1", "--out", str(out)]
    log = out / "evaluations.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "beam_host", *args], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _kill_when(proc, lambda: log.exists() and log.stat().st_size > 0)
    assert not (out / "pareto.csv").exists(), "a front written before the search ended"
    before = sum(1 for line in log.read_text().splitlines() if line.endswith("}"))
    rerun = _python("beam_host", *args)
    assert rerun.returncode == 0, rerun.stderr
    reused = int(rerun.stdout.split(" computed, ")[1].split()[0])
    assert 0 < reused <= before, f"{reused} reused of the {before} kept: {rerun.stdout}"
    assert (out / "pareto.csv").exists() and (out / "design.json").exists()


@pytest.mark.slow
def test_a_dask_worker_killed_mid_sweep_changes_nothing(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    args = ["study", "packing", "--values", "0.3,0.4,0.5,0.6,0.7,0.8", "--modes", "1",
            "--backend", "inprocess"]
    serial = _python("beam_host", *args, "--workers", "1", "--out", tmp_path / "serial")
    assert serial.returncode == 0, serial.stderr
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        proc = subprocess.Popen([sys.executable, "-m", "beam_host", *args, "--scheduler",
                                 cluster.scheduler_address, "--out",
                                 str(tmp_path / "dask")], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + DEADLINE
        busy = {}
        while not busy:
            assert proc.poll() is None, f"the sweep ended before the kill: {proc.stderr.read()}"
            assert time.monotonic() < deadline, "no task ever started"
            busy = {w: t for w, t in client.processing().items() if t and w in pids}
            time.sleep(0.01)
        victim = next(iter(busy))
        os.kill(pids[victim], signal.SIGKILL)
        _, err = proc.communicate(timeout=DEADLINE)
    assert proc.returncode == 0, err
    assert (tmp_path / "dask" / "study.csv").read_text() == \
        (tmp_path / "serial" / "study.csv").read_text(), "the sweep differs from the serial one"


def _in_a_small_tmpfs(folder: Path, size: str, command: list) -> tuple:
    """Run ``command`` (its ``{out}`` replaced) with ``folder`` a tmpfs of ``size``
    in a mount namespace of its own; (status, stderr, {file: bytes}) of what it
    left there (the tmpfs is gone with the namespace)."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare (util-linux) to make a small file system")
    script = (f'mount -t tmpfs -o size={size} tmpfs "$1" || exit 99; shift; "$@" 2>"$0.err"; '
              'echo "status=$?"; cat "$0.err" >&2; '
              f'cd "{folder}" && find . -type f -printf "%p %s\\n"')
    err_file = folder.parent / "stderr"
    cmd = [c.replace("{out}", str(folder / "out")) for c in map(str, command)]
    done = subprocess.run(["unshare", "-m", "sh", "-c", script, str(err_file), str(folder),
                           *cmd], capture_output=True, text=True, timeout=DEADLINE, cwd=ROOT)
    if "status=" not in done.stdout:
        pytest.skip(f"a tmpfs cannot be mounted here (needs root): {done.stderr.strip()}")
    lines = done.stdout.splitlines()
    status = int(lines[0].split("=")[1])
    files = dict(line.rsplit(" ", 1) for line in lines[1:])
    return status, done.stderr, {k: int(v) for k, v in files.items()}


def test_a_full_disk_is_one_line_and_status_3_with_nothing_half_written(tmp_path):
    folder = tmp_path / "small"
    folder.mkdir()
    # frf.csv fits in 24 kB, its figure does not
    status, err, files = _in_a_small_tmpfs(folder, "24k", [
        sys.executable, "-m", "beam_host", "frf", "--method", "hb", "--backend", "inprocess",
        "--fmin", "8", "--fmax", "16", "--df", "0.5", "--out", "{out}"])
    lines = err.strip().splitlines()
    assert status == 3, f"status {status}: {err}"
    assert len(lines) == 1 and "No space left on device" in lines[0], err
    assert not [f for f in files if f.endswith(".partial") or "/." in f], files
    for name, size in files.items():
        assert size > 0, f"{name} is empty"


def test_a_run_killed_while_it_computes_leaves_nothing_that_looks_whole(tmp_path, fmu_path):
    """`run` computes everything before it writes (report.md last): killed a few
    seconds in, its folder holds no report, no temporary file and no half-written
    one; an earlier run's report.md, if any, goes only once the new files are being
    written (tests/test_study_run.py's interrupted run checks that side)."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "beam_host", "run", "--quick", "--fmu",
                             str(fmu_path), "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    started = time.monotonic()
    _kill_when(proc, lambda: time.monotonic() - started > 4.0)
    left = sorted(p.name for p in out.rglob("*")) if out.exists() else []
    assert "report.md" not in left, left
    assert not [n for n in left if n.endswith(".partial")], left
