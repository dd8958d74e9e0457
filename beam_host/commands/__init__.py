"""The commands: what ``python -m beam_host COMMAND`` runs once its options are a case.

One module per command, each with its :class:`~beam_host.commands.command.Command`
(``COMMAND``: its name, help and flags), its option builder (``add``) and
``run(args, runtime) -> int``: it computes the typed result
(:mod:`beam_host.experiments`), has its report module write the files
(:mod:`beam_host.reports`) and prints what the user reads. :data:`NAMES` is the
registry: a new command is one new module and one line here. The CLI
(:mod:`beam_host.cli`) parses, checks what must be checked before any work, opens
the runtime and runs the command.
"""

from __future__ import annotations

import importlib

__all__ = ["NAMES", "command_of", "commands"]

#: The commands, in the order ``--help`` lists them.
NAMES = (
    "case",
    "modes",
    "free",
    "frf",
    "study",
    "calibrate",
    "export",
    "transient",
    "ssp-check",
    "run",
    "design",
    "random",
)


def command_of(name: str):
    """The :class:`~beam_host.commands.command.Command` of ``name`` (its module imported)."""
    return importlib.import_module(f"beam_host.commands.{name.replace('-', '_')}").COMMAND


def commands() -> tuple:
    """Every command's :class:`~beam_host.commands.command.Command`, in NAMES' order."""
    return tuple(command_of(name) for name in NAMES)
