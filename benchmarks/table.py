"""The tabulated damper's cost against the paper model's, measured side by side in
one run: one FMU step (fmpy, one instance), and the rig's harmonic-balance FRF
1-450 Hz. The table is a 4 x 7 grid (frequencies x amplitudes) written here;
its values do not change the cost.

    python benchmarks/table.py [--steps 20000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import tempfile
import time
from pathlib import Path


def _table(path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frequency", "velocity_amplitude", "damping", "added_mass"])
        for f in (11.0, 13.0, 70.0, 80.0):
            for v in (0.02, 0.05, 0.1, 0.2, 0.35, 0.6, 1.0):
                w.writerow([f, v, 0.3 + 0.4 * math.log10(v / 0.02), 0.006 / (1 + v)])
    return path


def _steps(fmu, params: dict, n: int) -> float:
    from damper_fmu.importer.fmi import FmuInstance

    with FmuInstance(fmu, "bench") as inst:
        inst.initialize(frequency=12.0, **params)
        start = time.perf_counter()
        for k in range(n):
            inst.set(velocity=0.2 * math.sin(0.0754 * k), frequency=12.0)
            inst.step(k * 1e-4, 1e-4)
        return (time.perf_counter() - start) / n


def main(argv=None) -> int:
    from damper_fmu.packaging.build import build
    from damper_fmu.importer.fmi import ExtractedFmu

    from beam_host.case import default_case
    from beam_host.experiments.frf import compute_frf, sweep_frequencies
    from beam_host.runtime import Runtime
    from damper_fmu.packaging.fmu_file import ensure_fmu

    ensure_fmu()                    # the default FMU, built on first use

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        table = _table(Path(tmp) / "table.csv")
        fmu_path = build(Path(tmp) / "fmu", table=table)
        paper, tab = dict(bed_model=0), dict(bed_model=2)
        with ExtractedFmu(fmu_path) as fmu:
            ratios = []
            for _ in range(args.repeat):          # pair by pair: the load cancels
                a, b = _steps(fmu, paper, args.steps), _steps(fmu, tab, args.steps)
                ratios.append(b / a)
        print(f"FMU step: paper {1e6 * a:.1f} us, table {1e6 * b:.1f} us (last pair); "
              f"table / paper {statistics.median(ratios):.3f} (median of {args.repeat}, "
              f"range {min(ratios):.3f}..{max(ratios):.3f}); goal <= 1.2")
        freqs = sweep_frequencies(1.0, 450.0, 1.0)
        case = default_case()
        hb = []
        with Runtime(fmu_path) as runtime:
            for _ in range(args.repeat):
                times = []
                for c in (case, case.with_options(bed_model=2, table=str(table))):
                    start = time.perf_counter()
                    compute_frf(c, freqs, "hb", runtime)
                    times.append(time.perf_counter() - start)
                hb.append(times[1] / times[0])
        print(f"harmonic balance 1-450 Hz: paper {times[0]:.2f} s, table {times[1]:.2f} s "
              f"(last pair); table / paper {statistics.median(hb):.3f} (median of "
              f"{args.repeat}); goal <= 2")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
