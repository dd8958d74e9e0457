"""``ssp-check``: an SSP of ``export --kind ssp`` in every FMI master installed."""

from __future__ import annotations

from beam_host.experiments.ssp_masters import MASTERS, TOLERANCE, ssp_check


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
