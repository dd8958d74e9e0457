"""``ssp-check``: an SSP of ``export --kind ssp`` in every FMI master installed."""

from __future__ import annotations

from pathlib import Path

from beam_host.interop.masters import MASTERS, TOLERANCE, ssp_check
from beam_host.commands.command import Command
from beam_host.commands.options import masters as _masters, number as _number


def add(p) -> None:
    p.add_argument("ssp", type=Path, help="the archive (export --kind ssp --out FILE.ssp)")
    p.add_argument("--step", type=_number("--step", lambda x: 0 < x <= 0.01,
                                          "0 < step <= 0.01 [s]"),
                   default=1e-4, help="communication step [s] (1e-4)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=None, help="[s] (default: the archive's default experiment)")
    p.add_argument("--masters", type=_masters, default=None, metavar="NAMES",
                   help="comma list out of ecos, ecospy, libcosim, container (default: all)")


COMMAND = Command("ssp-check", "run an SSP of export --kind ssp in every FMI master installed and "
    "compare each with the host's co-simulation", add, fmu="",
    common=False)


def run(args, runtime) -> int:
    check = ssp_check(args.ssp, args.step, args.stop_time, args.masters or MASTERS)
    print(f"{args.ssp}: {len(check.time)} steps of {check.step:g} s; the host's exact modal "
          "step with the masters' Jacobi coupling is the reference")
    print(f"{'master':<10} {'deviation':>10} {'time [s]':>9}  result (allowed: "
          f"{TOLERANCE:g} of each output's largest value; ecos: its 6 printed decimals besides)")
    for run_ in check.runs:
        if run_.values is None:
            why = f"skipped: {run_.skipped}" if run_.failed is None else f"FAILED: {run_.failed}"
            print(f"{run_.master:<10} {'':>10} {run_.seconds:>9.1f}  {why}")
            continue
        print(f"{run_.master:<10} {check.deviation(run_):>10.2e} {run_.seconds:>9.1f}  "
              f"{'same' if check.same(run_) else 'DIFFERENT'}")
    return 0 if check.passed() else 1
