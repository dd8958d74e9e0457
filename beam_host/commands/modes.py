"""``modes``: natural frequencies of the bare, empty and loaded structure."""

from __future__ import annotations

import json

from beam_host.case.imported import FILE_KINDS
from beam_host.errors import InputError
from beam_host.structures.structure import CONFIGURATIONS, assemble
from beam_host.commands.command import Command
from beam_host.commands.options import number as _number


def add(p) -> None:
    p.add_argument("--count", type=_number("--count", lambda n: n >= 1, "an integer >= 1", int),
                   default=5, help="number of modes (5)")
    p.add_argument("--json", action="store_true", help="JSON on stdout")


COMMAND = Command("modes", "natural frequencies: bare, empty, loaded", add)


def run(args, runtime) -> int:
    case = args.case_
    ndof = assemble(case, "empty").ndof
    if args.count > ndof:
        raise InputError("--count", args.count, f"at most {ndof} for this structure")
    masses = runtime.bank(case).particle_masses.copy()
    result = {config: [float(f) for f in assemble(case, config, masses)
                       .natural_frequencies(args.count)[0]] for config in CONFIGURATIONS}
    from_file = case.imported and case.structure.kind in FILE_KINDS
    if from_file:              # the file's own numbers (1/its time unit), beside the import
        result["file"] = list(case.structure.file_modes().file_frequencies[:args.count])
    if args.json:
        print(json.dumps(result))
        return 0
    extra = f" {'in the file':>12}" if from_file else ""
    print(f"{'mode':>4} {'bare [Hz]':>12} {'empty [Hz]':>12} {'loaded [Hz]':>12}{extra}")
    for k in range(args.count):
        extra = f" {result['file'][k]:12.6g}" if from_file else ""
        print(f"{k + 1:>4} {result['bare'][k]:12.4f} {result['empty'][k]:12.4f} "
              f"{result['loaded'][k]:12.4f}{extra}")
    return 0
