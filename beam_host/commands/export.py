"""``export``: the structure as a modal model, FE matrices, Structure.fmu, or the rig as
an SSP."""

from __future__ import annotations

from beam_host.structures.export import export_structure
from beam_host.structures.ssp import write_ssp


def run(args, runtime) -> int:
    case = args.case_
    if args.kind == "ssp":
        print(f"wrote {write_ssp(case, args.out, args.frequency, args.stop_time, args.fmu)}")
        return 0
    print("wrote " + ", ".join(map(str, export_structure(case, args.kind, args.out))))
    return 0
