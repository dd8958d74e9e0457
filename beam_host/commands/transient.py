"""``transient``: the loaded rig from rest under the sine, a time history."""

from __future__ import annotations

from beam_host.experiments.time_history import transient
from beam_host.reports.transient_report import write_transient
from beam_host.structures.structure_fmu import hole_names


def run(args, runtime) -> int:
    case = args.case_
    run_ = transient(case, args.frequency, args.stop_time, None, args.integrator,
                     args.transient_coupling, runtime)
    print(f"{len(run_.time) - 1} steps of {run_.step:g} s ({run_.integrator}, {run_.coupling})")
    print("wrote " + ", ".join(map(str, write_transient(args.out, run_, hole_names(case)))))
    return 0
