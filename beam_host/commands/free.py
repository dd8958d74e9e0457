"""``free``: free vibration from a static tip deflection, empty and loaded."""

from __future__ import annotations

from beam_host.experiments.free import compute_free
from beam_host.reports.free_report import write_free
from beam_host.commands.command import Command
from beam_host.commands.options import number as _number


def add(p) -> None:
    p.add_argument("--duration", type=_number("--duration", lambda x: 0 < x <= 100,
                                              "0 < duration <= 100 [s]"),
                   default=2.0, help="simulated time [s] (2)")


COMMAND = Command("free", "free vibration from a static tip deflection", add, writes=True)


def run(args, runtime) -> int:
    case = args.case_
    r = compute_free(case, args.duration, runtime)     # checks the duration first
    paths = write_free(args.out, case, r)
    print(f"f1 empty {r.f1_empty:.4f} Hz, zeta {r.zeta_empty:.5f}; loaded "
          f"{r.f1_loaded:.4f} Hz, zeta {r.zeta_loaded:.5f}")
    print("wrote " + ", ".join(map(str, paths)))
    return 0
