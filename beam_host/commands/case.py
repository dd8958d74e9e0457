"""``case``: the effective case as TOML on stdout."""

from __future__ import annotations

import sys

from beam_host.case import case_to_toml
from beam_host.commands.command import Command


COMMAND = Command("case", "print the effective case as TOML", fmu="")


def run(args, runtime) -> int:
    sys.stdout.write(case_to_toml(args.case_))
    return 0
