"""One subcommand of ``python -m beam_host``: its options, what it needs before any
work, and where its ``run`` is. Each command's module states its :class:`Command`
as ``COMMAND`` beside its option builder and its ``run``."""

from __future__ import annotations

from dataclasses import dataclass

from beam_host.case import COUPLINGS

__all__ = ["Command", "POSITIVE_HZ"]

#: The allowed range of an option in Hz, as the messages word it.
POSITIVE_HZ = "> 0 [Hz]"


@dataclass(frozen=True)
class Command:
    """One subcommand.

    name, help : its name and one line.
    add : adds its own options to its parser (besides the common ones).
    writes : it writes files into --out (checked before any work).
    fmu : "steps" (it steps the damper FMU: the default one is built on first use),
        "ssp" (only ``--kind ssp``, which ships it), "" (never).
    jobs : its independent jobs' count for the default --workers, from the parsed
        options (None: no --workers; 0: serial unless --workers says otherwise).
    common : it takes the common options (a case); ssp-check does not.
    couplings : the --coupling choices.
    prepare : called with the parsed options before the case is made.
    """

    name: str
    help: str
    add: object = None
    writes: bool = False
    fmu: str = "steps"
    jobs: object = None
    common: bool = True
    couplings: tuple = COUPLINGS
    prepare: object = None

    @property
    def module(self) -> str:
        return "beam_host.commands." + self.name.replace("-", "_")
