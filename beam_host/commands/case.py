"""``case``: the effective case as TOML on stdout."""

from __future__ import annotations

import sys

from beam_host.case import case_to_toml


def run(args, runtime) -> int:
    sys.stdout.write(case_to_toml(args.case_))
    return 0
