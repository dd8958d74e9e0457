"""``export``: the structure as a modal model, FE matrices, Structure.fmu, or the rig as
an SSP."""

from __future__ import annotations

from beam_host.interop.export import export_structure
from beam_host.interop.ssp import write_ssp
from beam_host.commands.command import Command
from beam_host.commands.options import choice as _choice, number as _number


def add(p) -> None:
    p.add_argument("--kind", type=_choice("--kind", ("modal", "matrices", "fmu", "ssp")),
                   required=True, help="modal (frequencies, damping ratios, shapes.csv) | "
                   "matrices (M.mtx, K.mtx, locations.csv) | fmu (Structure.fmu, FMI 2.0 "
                   "co-simulation, any structure) | ssp (--out FILE.ssp: the structure and "
                   "one damper per hole, connected)")
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, "> 0 [Hz]"),
                   default=11.5, help="ssp: the excitation's frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=2.0, help="ssp: the default experiment's stop time [s] (2)")


COMMAND = Command("export", "the built-in beam as a modal model or as FE matrices, with a case file "
    "that imports it; or the structure as an FMU", add, writes=True, fmu="ssp")


def run(args, runtime) -> int:
    case = args.case_
    if args.kind == "ssp":
        print(f"wrote {write_ssp(case, args.out, args.frequency, args.stop_time, args.fmu)}")
        return 0
    print("wrote " + ", ".join(map(str, export_structure(case, args.kind, args.out))))
    return 0
