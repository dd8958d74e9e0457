"""The FMU on "another machine": the build installation hidden, other CPythons, none.

The binary the importer loads is a trampoline with no dependency on any
libpython: it uses the importer's interpreter, or finds one (NOPD_PYTHON,
the build interpreter, python3 on PATH, the standard sonames), and forwards
the fmi2 calls to pythonfmu's export library. These tests hide the build
installation for one process (unshare -m, a tmpfs over it; root only) and
check that the same FMU file gives the unhidden run's numbers, digit for
digit, from fmpy under every other CPython >= 3.9 of the machine, from a
plain C importer and from Ecos in env -i; and that without any Python it
loads and fails cleanly. What cannot run here skips and says why.
"""

import ast
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import other_pythons
from damper_fmu.component import read_table
from damper_fmu.importer.fmi import ExtractedFmu

HERE = Path(__file__).resolve().parent
OTHERS = other_pythons.others()
NO_HIDE = other_pythons.can_hide()
STEPS, STEP, AMPLITUDE, FREQUENCY = 200, 5e-4, 0.05, 30.0
OUTPUTS = ("force", "damping", "velocity_amplitude", "power", "energy")


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300,
                          **kw)


@pytest.fixture(scope="module")
def unpacked(fmu_path):
    with ExtractedFmu(fmu_path) as fmu:
        yield fmu


@pytest.fixture(scope="module")
def importer(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler to build the test's C importer")
    exe = tmp_path_factory.mktemp("importer") / "importer"
    done = _run([cc, "-O2", "-o", exe, HERE / "native" / "importer.c", "-ldl", "-lm"])
    assert done.returncode == 0, done.stderr
    return exe


def importer_cmd(importer, fmu):
    md = fmu.model_description
    vr = fmu.variables
    return [importer, Path(fmu.unzipdir, "binaries", "linux64", "ParticleDamper.so"),
            Path(fmu.unzipdir, "resources").as_uri(), md.guid, STEPS, STEP, vr["velocity"][0],
            vr["frequency"][0], AMPLITUDE, FREQUENCY] + [vr[o][0] for o in OUTPUTS]


def step_lines(stdout: str) -> list:
    return [line for line in stdout.splitlines() if line.startswith("step ")]


@pytest.fixture(scope="module")
def reference(importer, unpacked):
    """The C importer from env -i with the build installation in place (halfway it
    rolls a step back through the FMU's state calls: a restored and a deserialized
    state continue bit for bit, bytes that are no state are refused)."""
    done = _run(["env", "-i", *importer_cmd(importer, unpacked)])
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"^state \d+ ok$", done.stdout, re.M), \
        f"the rollback (get, serialize, set, deserialize) did not run: {done.stdout[-2000:]}"
    assert "state garbage refused" in done.stdout, done.stdout[-2000:]
    rows = step_lines(done.stdout)
    assert len(rows) == STEPS, done.stdout
    assert float(rows[-1].split()[-1]) > 0, "nothing dissipated: inputs not applied?"
    return rows


def readelf_dynamic(path) -> str:
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf is not installed (binutils)")
    return _run([readelf, "-d", path]).stdout


def test_the_binary_needs_no_libpython_and_no_build_file(unpacked):
    linux64 = Path(unpacked.unzipdir, "binaries", "linux64")
    for name in ("ParticleDamper.so", "libnopd_pythonfmu.so"):
        dynamic = readelf_dynamic(linux64 / name)
        needed = re.findall(r"\(NEEDED\).*\[(.+)\]", dynamic)
        assert needed and not [n for n in needed if "python" in n], f"{name}: NEEDED {needed}"
        assert "RPATH" not in dynamic and "RUNPATH" not in dynamic, f"{name}: {dynamic}"
    trampoline = readelf_dynamic(linux64 / "ParticleDamper.so")
    needed = set(re.findall(r"\(NEEDED\).*\[(.+)\]", trampoline))
    assert needed <= {"libc.so.6", "libdl.so.2", "libpthread.so.0", "libm.so.6"}, needed
    assert "[libnopd_pythonfmu.so]" in readelf_dynamic(linux64 / "libnopd_pythonfmu.so"), \
        "the export library keeps a soname of its own"


def test_every_python_file_of_the_fmu_parses_as_python_3_9(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        sources = {n: zf.read(n).decode() for n in zf.namelist() if n.endswith(".py")}
    assert len(sources) > 5, sorted(sources)
    for name, text in sources.items():
        try:
            ast.parse(text, filename=name, feature_version=(3, 9))
        except SyntaxError as err:
            pytest.fail(f"{name} is not Python 3.9 syntax: {err}")


def test_win64_binary_is_shipped_as_pythonfmu_ships_it(fmu_path):
    from importlib import metadata

    # the installed pythonfmu (sys.modules may hold an FMU's bundled copy by now)
    shipped = Path(metadata.distribution("pythonfmu").locate_file(
        "pythonfmu/resources/binaries/win64/pythonfmu-export.dll"))
    with zipfile.ZipFile(fmu_path) as zf:
        assert zf.read("binaries/win64/ParticleDamper.dll") == shipped.read_bytes(), \
            "binaries/win64/ParticleDamper.dll is not pythonfmu's win64 library"


@pytest.fixture(scope="module")
def table_fmu(tmp_path_factory):
    """The FMU with a describing-function table embedded (bed_model 2)."""
    from damper_fmu.packaging.build import build

    folder = tmp_path_factory.mktemp("portable_table")
    rows = ["frequency,velocity_amplitude,damping,added_mass"]
    rows += [f"{f},{v},{0.2 + 3 * v},{0.006 / (1 + v)}" for f in (10.0, 50.0)
             for v in (0.001, 0.01, 0.1)]
    (folder / "table.csv").write_text("\n".join(rows) + "\n")
    return build(folder / "fmu", table=folder / "table.csv")


@pytest.mark.parametrize("model", ["paper", "table"])
@pytest.mark.parametrize("info", OTHERS, ids=[i["name"] for i in OTHERS])
def test_fmpy_under_another_python_with_the_build_hidden(info, model, fmu_path, request):
    if NO_HIDE:
        pytest.skip(NO_HIDE)
    python = other_pythons.venv_python(info)
    if not other_pythons.has_fmpy(python):
        pytest.skip(f"no fmpy for {info['exe']}: run python tests/other_pythons.py --prepare")
    fmu = fmu_path if model == "paper" else request.getfixturevalue("table_fmu")
    driver = [HERE / "native" / "fmpy_driver.py", fmu, STEPS, STEP, AMPLITUDE, FREQUENCY] \
        + ([] if model == "paper" else [2])
    here = _run([sys.executable, *driver])
    assert here.returncode == 0, here.stderr
    there = _run(other_pythons.hidden([python, *driver]))
    assert there.returncode == 0, there.stderr[-3000:]
    a, b = json.loads(here.stdout), json.loads(there.stdout)
    assert b["python"][:2] == info["version"], f"ran under {b['python']}, not {info['name']}"
    assert b["rows"] == a["rows"], f"{info['name']}: outputs differ from the build's"
    assert b["state"]["repeated"] and b["state"]["garbage_refused"], b["state"]
    assert not [m for s, m in b["log"] if s >= 3 and "state" not in m], b["log"]
    if model == "table":          # the embedded table's c at the FMU's own V estimate
        damping, amplitude = (float(x) for x in b["rows"][-1][1:3])
        expected = read_table(Path(fmu).parent.parent / "table.csv").lookup(amplitude, FREQUENCY)[0]
        assert damping == pytest.approx(expected, rel=1e-12), \
            f"damping {damping} N s/m: not the embedded table's {expected} at V = {amplitude} m/s"


def _heap_errors(report: str) -> list:
    """valgrind's reports of an access to freed or unowned memory, or a bad
    free (one string each), that pass through the FMU's binaries: the
    trampoline or pythonfmu's export library. (CPython's own reads of
    uninitialised bytes, which valgrind also reports, are not heap errors.)"""
    blocks = re.split(r"\n==\d+== \n", report)
    return [b for b in blocks if re.search(r"^==\d+== (Invalid|Mismatched)", b, re.M)
            and ("ParticleDamper.so" in b or "libnopd_pythonfmu.so" in b)]


@pytest.mark.slow
@pytest.mark.parametrize("importer_kind", ["fmpy", "C"])
def test_the_importer_exits_without_a_heap_error(importer_kind, fmu_path, importer, unpacked):
    """pythonfmu 0.7.0 resets its interpreter state after that state's static
    destructor ran (at exit): a write into freed memory that now and then
    aborted the importer at exit. The trampoline resets it first; valgrind
    must see no invalid access through the FMU's binaries, at exit or before."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed")
    steps = 20
    if importer_kind == "fmpy":
        cmd = [sys.executable, HERE / "native" / "fmpy_driver.py", fmu_path, steps, STEP,
               AMPLITUDE, FREQUENCY]
    else:
        cmd = importer_cmd(importer, unpacked)
        cmd[4] = steps
    done = _run(["env", "PYTHONMALLOC=malloc", valgrind, "--error-limit=no",
                 "--num-callers=40", *cmd])
    assert done.returncode == 0, done.stderr[-3000:]
    assert "ERROR SUMMARY" in done.stderr, done.stderr[-3000:]
    errors = _heap_errors(done.stderr)
    assert not errors, f"{importer_kind} importer: {len(errors)} heap error(s) in the FMU's " \
        f"binaries, the first:\n{errors[0]}"


@pytest.mark.parametrize("info", OTHERS, ids=[i["name"] for i in OTHERS])
def test_c_importer_in_env_i_with_another_python_on_path(info, importer, unpacked,
                                                         reference):
    if NO_HIDE:
        pytest.skip(NO_HIDE)
    path = str(Path(info["exe"]).parent)
    done = _run(other_pythons.hidden(["env", "-i", f"PATH={path}",
                                      *importer_cmd(importer, unpacked)]))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr
    used = [line for line in done.stdout.splitlines() if "using Python" in line]
    assert used and info["lib"].split("/")[-1] in used[0], (used, info)
    assert step_lines(done.stdout) == reference, f"{info['name']}: differs from the build's"


@pytest.mark.parametrize("how", ["executable", "library"])
def test_nopd_python_chooses_the_interpreter(how, importer, unpacked, reference):
    if not OTHERS:
        pytest.skip("no other CPython >= 3.9 with a shared libpython on this machine")
    info = OTHERS[0]
    chosen = info["exe"] if how == "executable" else info["lib"]
    done = _run(["env", "-i", f"NOPD_PYTHON={chosen}", *importer_cmd(importer, unpacked)])
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr
    used = [line for line in done.stdout.splitlines() if "using Python" in line]
    assert used and info["lib"] in used[0], used
    assert step_lines(done.stdout) == reference


def _all_pythons() -> tuple:
    """Folders and files that hold a CPython on this machine, to hide them all."""
    folders = {str(Path.home() / ".pyenv")} if (Path.home() / ".pyenv").is_dir() else set()
    folders.add(str(other_pythons.build_installation()))
    files = []
    for pattern in ("/usr/lib/x86_64-linux-gnu/libpython3*", "/usr/lib/libpython3*",
                    "/usr/local/lib/libpython3*", "/usr/bin/python3*", "/usr/local/bin/python3*",
                    "/bin/python3*"):
        files += [p for p in Path("/").glob(pattern.lstrip("/")) if p.is_file()]
    outer = [f for f in sorted(folders)
             if not any(f != g and f.startswith(g.rstrip("/") + "/") for g in folders)]
    return outer, sorted({str(f.resolve()) for f in files if not any(
        str(f.resolve()).startswith(g.rstrip("/") + "/") for g in outer)})


def test_without_any_python_instantiation_fails_cleanly(importer, unpacked):
    if NO_HIDE:
        pytest.skip(NO_HIDE)
    folders, files = _all_pythons()
    done = _run(other_pythons.hidden(["env", "-i", "PATH=/usr/bin:/bin",
                                      *importer_cmd(importer, unpacked)],
                                     hide=folders, bind_null=files))
    assert done.returncode == 3, f"status {done.returncode}\n{done.stdout}\n{done.stderr}"
    assert "instantiate returned NULL" in done.stdout, done.stdout
    log = [line for line in done.stdout.splitlines() if line.startswith("LOG 3")]
    assert len(log) == 1, done.stdout
    for looked_for in ("NOPD_PYTHON", "the build interpreter", "python3 on PATH",
                       "libpython3.13.so.1.0", "libpython3.9.so.1.0"):
        assert looked_for in log[0], f"the message does not say it tried {looked_for}: {log[0]}"
    assert "version 2.0" in done.stdout, "the FMU must load (fmi2GetVersion) without Python"
