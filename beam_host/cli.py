"""``python -m beam_host COMMAND``: parse the command line and dispatch.

Every command is one module of :mod:`beam_host.commands`, registered in its
``NAMES``: its :class:`~beam_host.commands.command.Command` (its options, whether
it writes into ``--out``, whether it steps the damper FMU, how many jobs it runs
in parallel), its options' builder and its ``run``; a run builds and imports only
its own. Before any work this module checks the output folder and the FMU
(building the default FMU on first use), turns the options into a case and opens
the :class:`beam_host.runtime.Runtime`. Bad options, case files or damper
parameters end the command with status 2 and one line naming the field, its value
and what is allowed; an unreachable cluster, or a disk that cannot take the
results (full, read-only), with status 3; results are written only when the
whole computation has succeeded, each file atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import sys
import warnings
from pathlib import Path

from threadpoolctl import threadpool_limits

from damper_fmu.tools.cluster import ClusterUnreachable, check_scheduler
from damper_fmu.component import BED_MODELS, PARAMETER_INFO, ParameterError
from damper_fmu.packaging.fmu_file import FmuError, ensure_fmu

from beam_host.case import BACKENDS, COUPLINGS, load_case
from beam_host.dampers.bank import DamperError
from beam_host.errors import InputError
from beam_host.commands import NAMES, command_of, commands
from beam_host.commands.command import Command
from beam_host.commands.options import choice as _choice, number as _number
from beam_host.files import OutputError, check_output_dir
from beam_host.runtime import Runtime, default_workers
from beam_host.solvers.coupling import CouplingError

__all__ = ["main", "build_parser", "effective_case", "option_name", "Command"]


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, status 2."""

    def error(self, message):
        if message.startswith("argument ") and ": " in message:
            head, rest = message.split(": ", 1)
            if rest.startswith(head.split()[-1].split("/")[0]):   # our own "NAME = value: ..."
                message = rest
        self.exit(2, f"{self.prog}: error: {message}\n")


_PACKING = PARAMETER_INFO["packing_ratio"]


def _common(p: argparse.ArgumentParser, couplings=COUPLINGS) -> None:
    p.add_argument("--case", type=Path, help="case file (TOML, merged over the paper's rig; "
                   "it needs to hold only what it changes)")
    p.add_argument("--particles", help="particle set: tungsten | steel (or one of the case's)")
    p.add_argument("--packing", type=_number("--packing", _PACKING.ok,
                                             _PACKING.allowed.replace("packing_ratio",
                                                                      "packing")),
                   help="packing ratio, 0 < A < 1")
    p.add_argument("--backend", type=_choice("--backend", BACKENDS), help=" | ".join(BACKENDS))
    p.add_argument("--coupling", type=_choice("--coupling", couplings),
                   help=" | ".join(couplings))
    p.add_argument("--step", type=_number("--step", lambda x: 0 < x <= 0.01,
                                          "0 < step <= 0.01 [s]"),
                   help="communication step H [s]")
    models = ", ".join(map(str, BED_MODELS[:-1])) + f" or {BED_MODELS[-1]}"
    p.add_argument("--bed-model", type=_number("--bed-model", lambda n: n in BED_MODELS, models,
                                               int),
                   help="0: the paper's dashpot model; 1: the bouncing bed (rests, flies, "
                   "strikes bottom and lid); 2: a describing-function table (--table)")
    p.add_argument("--table", type=Path, metavar="CSV", help="the describing-function "
                   "table of --bed-model 2 (python -m damper_fmu dem's table.csv, or a "
                   "measured one)")
    p.add_argument("--fmu", type=Path, help="the damper FMU (default: the built one, built on "
                   "first use)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    p.add_argument("--progress", action="store_true", help="show progress bars also when "
                   "stderr is not a terminal (by default only on a terminal)")


def _parallel(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=_number("--workers", lambda n: n >= 1, "an integer >= 1",
                                             int),
                   help="local processes for the independent jobs (default: one per core); "
                   "results equal the serial run's")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the jobs on a dask.distributed cluster (tcp://host:port); the "
                   "FMU travels to the workers as bytes")



#: Library parameter names whose option is named otherwise (the rest are --<name>).
_OPTION_OF = {"packing_ratio": "--packing", "particle_set": "--particles",
              "measurement": "--measured", "kind": "study", "ssp": "ssp"}


def option_name(name: str, among: tuple | None = None) -> str:
    """The option (or argument) that sets the library parameter ``name`` (an error the
    library raises about a parameter is reported under it) among the options of the
    commands ``among`` (default: all); ``name`` if none does."""
    if name in _OPTION_OF:
        return _OPTION_OF[name]
    flag = "--" + name.replace("_", "-")
    known = {s for c in (among if among is not None else commands())
             for s in _parser_options(c)}
    return flag if flag in known else name


def _add_options(p: argparse.ArgumentParser, command: Command) -> argparse.ArgumentParser:
    """``command``'s arguments and options on its parser."""
    if command.common:
        _common(p, command.couplings)
    if command.add is not None:
        command.add(p)
    if command.jobs is not None:
        _parallel(p)
    return p


@functools.lru_cache(maxsize=None)
def _parser_options(command: Command) -> frozenset:
    p = _add_options(_Parser(add_help=False), command)
    return frozenset(s for a in p._actions for s in a.option_strings)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only`` (a command's name) that command's options alone, the
    others named without them (so that a run imports only its own command)."""
    parser = _Parser(prog="python -m beam_host",
                     description="FE cantilever co-simulated with the particle-damper FMU")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in NAMES:
        if only is None or name == only:
            c = command_of(name)
            _add_options(sub.add_parser(c.name, help=c.help), c)
        else:
            sub.add_parser(name)
    return parser


def effective_case(args):
    """The case with the command-line options applied, validated."""
    case = load_case(args.case)
    changes = {name: value for name, value in (
        ("packing_ratio", args.packing), ("backend", args.backend),
        ("coupling", args.coupling), ("step", args.step), ("bed_model", args.bed_model))
        if value is not None}
    if args.particles is not None:
        if args.particles not in case.particle_sets:
            raise InputError("--particles", args.particles,
                             f"one of {', '.join(case.particle_sets)}")
        changes["particle_set"] = args.particles
    if args.table is not None:
        changes["table"] = str(args.table.resolve())
    return case.with_options(**changes) if changes else case


def _workers(command: Command, args) -> int:
    if command.jobs is None:
        return 1
    if args.workers is not None:
        return args.workers
    count = command.jobs(args)
    return default_workers(count) if count else 1


def _uses_default_fmu(command: Command, args) -> bool:
    """Whether the command runs the default damper FMU (so builds it on first use)."""
    if getattr(args, "fmu", None) is not None or getattr(args, "backend", None) == "inprocess":
        return False
    return command.fmu == "steps" or (command.fmu == "ssp" and args.kind == "ssp")


@contextlib.contextmanager
def _warnings_as_lines():
    """Python warnings from the library as one 'warning: ...' line each on stderr."""
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = lambda message, *rest, **kw: print(f"warning: {message}",
                                                                  file=sys.stderr)
        yield


def _dispatch(command: Command, args) -> int:
    if command.writes:
        check_output_dir(args.out)
    if _uses_default_fmu(command, args):
        ensure_fmu()                          # the explicit first-use build (never a library's)
    if command.prepare is not None:
        command.prepare(args)
    if command.common:
        args.case_ = effective_case(args)
    scheduler = getattr(args, "scheduler", None)
    if scheduler is not None:
        check_scheduler(scheduler)
    module = importlib.import_module(command.module)
    # a given FMU is checked here, once (the runtime opens it when a damper needs it)
    with Runtime(getattr(args, "fmu", None), _workers(command, args), scheduler,
                 True if getattr(args, "progress", False) else None) as runtime:
        return module.run(args, runtime)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    named = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(named if named in NAMES else None).parse_args(argv)
    this = command_of(args.command)
    prefix = f"python -m beam_host {args.command}: error:"
    try:
        # the matrices are small (a few hundred unknowns): one BLAS thread is
        # faster, and gives the same digits as the runtime's parallel jobs
        with threadpool_limits(limits=1), _warnings_as_lines():
            return _dispatch(this, args)
    except InputError as err:
        flag = option_name(err.name, (this,))
        text = str(err) if flag == err.name else f"{flag}: {err.allowed}" \
            if err.value is None else f"{flag} = {err.value!r}: {err.allowed}"
        print(f"{prefix} {text}", file=sys.stderr)
        return 2
    except (DamperError, ParameterError, FmuError, OutputError, FileNotFoundError) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 2
    except (CouplingError, ClusterUnreachable) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 3
    except OSError as err:          # the disk, not the input: full, gone, read-only
        where = f"'{err.filename}'" if err.filename else "a result file"
        print(f"{prefix} {where} could not be written ({err.strerror or err}); nothing "
              "half-written is left", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"python -m beam_host {args.command}: interrupted; no results written",
              file=sys.stderr)
        return 130
