"""``run``: the paper's cases into --out, with report.md."""

from __future__ import annotations

from beam_host.errors import InputError
from beam_host.reports.paper_report import run_paper
from beam_host.commands.command import Command


def add(p) -> None:
    p.add_argument("--quick", action="store_true",
                   help="shorter runs and coarser sweeps (a smoke test of the job)")


COMMAND = Command("run", "the paper's cases into --out with report.md", add, writes=True,
    jobs=lambda a: 15)


def run(args, runtime) -> int:
    case = args.case_
    if case.imported:
        raise InputError("run", case.structure.kind, "run reproduces the paper's beam; for an "
                         "imported structure use modes, free, frf, study and calibrate")
    report = run_paper(case, args.out, args.quick, runtime)
    print(f"results in {args.out}/ ; report: {report}")
    return 0
