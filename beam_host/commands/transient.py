"""``transient``: the loaded rig from rest under the sine, a time history."""

from __future__ import annotations

from beam_host.experiments.time_history import transient
from beam_host.reports.transient_report import write_transient
from beam_host.structures.modal_data import hole_names
from beam_host.case import COUPLINGS
from beam_host.commands.command import Command, POSITIVE_HZ as _POSITIVE_HZ
from beam_host.commands.options import choice as _choice, number as _number
from beam_host.experiments.time_history import INTEGRATORS


def add(p) -> None:
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, _POSITIVE_HZ),
                   default=11.5, help="excitation frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: 0 < x <= 100,
                                               "0 < stop time <= 100 [s]"),
                   default=2.0, help="[s] (2)")
    p.add_argument("--integrator", type=_choice("--integrator", INTEGRATORS),
                   default="generalized-alpha", help="generalized-alpha (the full FE model) | "
                   "exact-modal (Structure.fmu's model: exact for the held forces)")


def prepare(args) -> None:
    """The exact step's couplings (explicit, jacobi) are not the case's: a coupling the
    case does not know is the transient's own."""
    coupling = args.coupling
    if coupling == "jacobi" or args.integrator == "exact-modal":
        args.coupling = None
    if args.integrator == "exact-modal":
        coupling = coupling or "jacobi"
    args.transient_coupling = coupling


COMMAND = Command("transient", "the loaded rig from rest under the sine: a time history, with the "
    "host's integrator or the structure FMU's exact step", add, writes=True,
    couplings=COUPLINGS + ("jacobi",), prepare=prepare)


def run(args, runtime) -> int:
    case = args.case_
    run_ = transient(case, args.frequency, args.stop_time, None, args.integrator,
                     args.transient_coupling, runtime)
    print(f"{len(run_.time) - 1} steps of {run_.step:g} s ({run_.integrator}, {run_.coupling})")
    print("wrote " + ", ".join(map(str, write_transient(args.out, run_, hole_names(case)))))
    return 0
