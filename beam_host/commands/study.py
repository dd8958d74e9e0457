"""``study``: a parameter study (paper Figs. 11-13) by harmonic balance."""

from __future__ import annotations

from beam_host.experiments.studies import DEFAULT_VALUES, STUDIES, check_study, run_study
from beam_host.reports.study_report import write_study
from beam_host.commands.command import Command
from beam_host.commands.options import choice as _choice, number as _number, point as _point, values as _values


def add(p) -> None:
    p.add_argument("kind", type=_choice("study", STUDIES), help=" | ".join(STUDIES))
    p.add_argument("--values", type=_values,
                   help="comma-separated values of the studied parameter")
    p.add_argument("--point", type=_point,
                   help="measurement point: its number or name (default: the last, P6 on the "
                   "beam)")
    p.add_argument("--modes", type=_number("--modes", lambda n: 1 <= n <= 6, "1..6", int),
                   default=3, help="number of first modes (3)")


COMMAND = Command("study", "parameter study (paper Figs. 11-13), harmonic balance", add,
    writes=True, jobs=lambda a: len(a.values or DEFAULT_VALUES[a.kind]))


def run(args, runtime) -> int:
    case = args.case_
    point = len(case.point_names) if args.point is None else args.point
    values = DEFAULT_VALUES[args.kind] if args.values is None else args.values
    check_study(case, args.kind, values, point)    # before any work and any progress bar
    with runtime.bar(total=len(values), desc=f"study {args.kind}", unit="value") as bar:
        result = run_study(case, args.kind, values, point, args.modes, runtime, bar)
    print("wrote " + ", ".join(map(str, write_study(args.out, result, case))))
    return 0
