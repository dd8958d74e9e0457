"""The 50-hole plate as an SSP in Ecos, against the host: ``python benchmarks/ssp_plate.py``.

The simply supported plate of benchmarks/run.py (h), 1.2 m x 0.8 m x 20 mm,
as finite-difference matrices (``--grid``, default 100 x 50 nodes) with 50
holes, exported with ``export --kind ssp`` (Structure.fmu and one damper per
hole: 51 FMU instances). Ecos's command line runs it twice, for N and 2N
steps; the difference of the two wall times over N is the cost of a step
without the start (unzip, 51 instantiations, exp(G h) once). The host runs the
same scheme (exact modal step, Jacobi coupling) and its default
(generalized-alpha, implicit coupling) the same way, through the FMU. Ecos
runs with its CSV of every variable and with ``--noCsv``. One run each; a
measurement, not a test. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # measure this checkout
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from beam_host.case import load_case                           # noqa: E402
from beam_host.runtime import Runtime                          # noqa: E402
from beam_host.interop.ssp import write_ssp                            # noqa: E402
from beam_host.interop.masters import ecos_binary, read_ssp          # noqa: E402
from beam_host.experiments.time_history import transient                      # noqa: E402

FREQUENCY, STEP = 110.0, 1e-4


def _ecos(exe: Path, ssp: Path, steps: int, work: Path, *extra) -> float:
    """Wall time [s] of one Ecos run of ``steps`` steps."""
    run = work / f"ecos-{steps}-{len(extra)}"
    run.mkdir()
    start = time.perf_counter()
    done = subprocess.run([str(exe), "simulate", "--path", str(ssp), "--stepSize", repr(STEP),
                           "--stopTime", repr(STEP * (steps + 0.5)), "--parameterSet", "rig",
                           *extra], cwd=run, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"Ecos failed: {(done.stdout + done.stderr)[-2000:]}")
    return seconds


def _host(case, integrator: str, steps: int, runtime) -> float:
    start = time.perf_counter()
    coupling = "jacobi" if integrator == "exact-modal" else None
    transient(case, FREQUENCY, STEP * steps, STEP, integrator, coupling, runtime)
    return time.perf_counter() - start


def main() -> int:
    import plate

    from damper_fmu.packaging.fmu_file import ensure_fmu

    ensure_fmu()                        # the default damper FMU, built on first use
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default="100x50", help="nodes, NXxNY (100x50)")
    parser.add_argument("--steps", type=int, default=200, help="N (200)")
    args = parser.parse_args()
    nx, ny = map(int, args.grid.lower().split("x"))
    n = args.steps
    with tempfile.TemporaryDirectory(prefix="nopd_plate_ssp_") as tmp:
        work = Path(tmp)
        case = load_case(plate.write_matrices_case(work / "plate", nx, ny, 50))
        t0 = time.perf_counter()
        ssp = write_ssp(case, work / "plate.ssp", frequency=FREQUENCY, stop_time=STEP * n)
        t_export = time.perf_counter() - t0
        system = read_ssp(ssp)
        r = len(system.structure["omega2"])
        exe = ecos_binary(work)
        ecos = [_ecos(exe, ssp, k, work) for k in (n, 2 * n)]
        quiet = [_ecos(exe, ssp, k, work, "--noCsv") for k in (n, 2 * n)]
        with Runtime() as runtime:
            exact = [_host(case, "exact-modal", k, runtime) for k in (n, 2 * n)]
            alpha = [_host(case, "generalized-alpha", k, runtime) for k in (n, 2 * n)]
    per = {name: (t[1] - t[0]) / n for name, t in
           (("ecos", ecos), ("quiet", quiet), ("exact", exact), ("alpha", alpha))}
    print(f"plate {nx} x {ny} nodes ({nx * ny} DOFs), 50 holes; Structure.fmu: {r} basis "
          f"vectors, a state of {2 * r + 53}; {platform.python_version()}, "
          f"{os.cpu_count()} cores; h = {STEP:g} s at {FREQUENCY:g} Hz\n")
    print("| run | N steps [s] | 2N steps [s] | per step [ms] |")
    print("|---|---|---|---|")
    print(f"| export --kind ssp | {t_export:.1f} | | |")
    for name, label, t in (("ecos", "Ecos CLI, the SSP (51 FMU instances), CSV of all", ecos),
                           ("quiet", "Ecos CLI, the SSP, --noCsv", quiet),
                           ("exact", "host: exact modal step, Jacobi, fmu", exact),
                           ("alpha", "host: generalized-alpha, implicit, fmu", alpha)):
        print(f"| {label} | {t[0]:.1f} | {t[1]:.1f} | {1e3 * per[name]:.2f} |")
    print(f"\nEcos (--noCsv) per step / host exact per step: {per['quiet'] / per['exact']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
