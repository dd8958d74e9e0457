"""``run``: the paper's cases into --out, with report.md."""

from __future__ import annotations

from beam_host.errors import InputError
from beam_host.reports.paper_report import run_paper


def run(args, runtime) -> int:
    case = args.case_
    if case.imported:
        raise InputError("run", case.structure.kind, "run reproduces the paper's beam; for an "
                         "imported structure use modes, free, frf, study and calibrate")
    report = run_paper(case, args.out, args.quick, runtime)
    print(f"results in {args.out}/ ; report: {report}")
    return 0
