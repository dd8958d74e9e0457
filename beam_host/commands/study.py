"""``study``: a parameter study (paper Figs. 11-13) by harmonic balance."""

from __future__ import annotations

from beam_host.experiments.studies import DEFAULT_VALUES, check_study, run_study
from beam_host.reports.study_report import write_study


def run(args, runtime) -> int:
    case = args.case_
    point = len(case.point_names) if args.point is None else args.point
    values = DEFAULT_VALUES[args.kind] if args.values is None else args.values
    check_study(case, args.kind, values, point)    # before any work and any progress bar
    with runtime.bar(total=len(values), desc=f"study {args.kind}", unit="value") as bar:
        result = run_study(case, args.kind, values, point, args.modes, runtime, bar)
    print("wrote " + ", ".join(map(str, write_study(args.out, result, case))))
    return 0
