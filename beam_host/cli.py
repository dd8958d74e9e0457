"""``python -m beam_host COMMAND``: parse the command line and dispatch.

Every command is one :class:`Command` of :data:`COMMANDS`: its options, whether it
writes into ``--out``, whether it steps the damper FMU, how many jobs it runs in
parallel. Its work is in its own module of :mod:`beam_host.commands`, imported only
when it runs. Before any work this module checks the output folder and the FMU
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
from dataclasses import dataclass
from pathlib import Path

from threadpoolctl import threadpool_limits

from damper_fmu.tools.cluster import ClusterUnreachable, check_scheduler
from damper_fmu.component import BED_MODELS, PARAMETER_INFO, ParameterError
from damper_fmu.packaging.fmu_file import FmuError, ensure_fmu

from beam_host.case import BACKENDS, COUPLINGS, load_case
from beam_host.dampers.bank import DamperError
from beam_host.errors import InputError
from beam_host.experiments.design import PICKS
from beam_host.experiments.frf import DWELLS, METHODS
from beam_host.experiments.random_response import DEFAULT_SEEDS, RANDOM_INPUTS, RANDOM_METHODS
from beam_host.experiments.studies import DEFAULT_VALUES, STUDIES
from beam_host.experiments.time_history import INTEGRATORS
from beam_host.commands.options import band as _band, choice as _choice, fit_names as _fit_names, \
    masters as _masters, modes as _modes, number as _number, point as _point, values as _values
from beam_host.files import OutputError, check_output_dir
from beam_host.runtime import Runtime, default_workers
from beam_host.solvers.coupling import CouplingError

__all__ = ["main", "build_parser", "effective_case", "option_name", "COMMANDS", "Command"]


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, status 2."""

    def error(self, message):
        if message.startswith("argument ") and ": " in message:
            head, rest = message.split(": ", 1)
            if rest.startswith(head.split()[-1].split("/")[0]):   # our own "NAME = value: ..."
                message = rest
        self.exit(2, f"{self.prog}: error: {message}\n")


_POSITIVE_HZ = "> 0 [Hz]"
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


# ---------------------------------------------------------------------------
# The commands' options
# ---------------------------------------------------------------------------

def _add_modes(p) -> None:
    p.add_argument("--count", type=_number("--count", lambda n: n >= 1, "an integer >= 1", int),
                   default=5, help="number of modes (5)")
    p.add_argument("--json", action="store_true", help="JSON on stdout")


def _add_free(p) -> None:
    p.add_argument("--duration", type=_number("--duration", lambda x: 0 < x <= 100,
                                              "0 < duration <= 100 [s]"),
                   default=2.0, help="simulated time [s] (2)")


def _add_frf(p) -> None:
    p.add_argument("--excite", type=_point,
                   help="excitation point: 1..6 or P1..P6 on the beam, a location name of an "
                   "imported structure (default: the case's)")
    p.add_argument("--fmin", type=_number("--fmin", lambda x: x > 0, _POSITIVE_HZ),
                   default=1.0, help="first frequency [Hz] (1)")
    p.add_argument("--fmax", type=_number("--fmax", lambda x: x > 0, _POSITIVE_HZ),
                   default=450.0, help="last frequency [Hz] (450)")
    p.add_argument("--df", type=_number("--df", lambda x: x > 0, _POSITIVE_HZ), default=1.0,
                   help="frequency step [Hz] (1)")
    p.add_argument("--method", type=_choice("--method", METHODS), default="cosim",
                   help="cosim (stepped sine, time domain) | hb (harmonic balance)")
    p.add_argument("--dwell", type=_choice("--dwell", DWELLS),
                   help="the stepped sine's start at each frequency: seeded (on its predicted "
                   "steady state, frequencies independent and run in parallel) | continue "
                   "(from the previous frequency's state, as the rig; serial). Default: seeded")


def _add_study(p) -> None:
    p.add_argument("--values", type=_values,
                   help="comma-separated values of the studied parameter")
    p.add_argument("--point", type=_point,
                   help="measurement point: its number or name (default: the last, P6 on the "
                   "beam)")
    p.add_argument("--modes", type=_number("--modes", lambda n: 1 <= n <= 6, "1..6", int),
                   default=3, help="number of first modes (3)")


def _add_calibrate(p) -> None:
    p.add_argument("--measured", type=Path, required=True, metavar="FILE",
                   help="CSV: force [N], frequency [Hz] and one or more of P1..P6 holding "
                   "|H| [(m/s2)/N]")
    p.add_argument("--fit", type=_fit_names, default=None, metavar="NAMES",
                   help="comma list out of strain_rate_invariant, damping_scale, zeta, "
                   "bed_restitution (bed_model = 1 only); default "
                   "strain_rate_invariant,damping_scale (damping_scale with bed_model 2)")


def _add_export(p) -> None:
    p.add_argument("--kind", type=_choice("--kind", ("modal", "matrices", "fmu", "ssp")),
                   required=True, help="modal (frequencies, damping ratios, shapes.csv) | "
                   "matrices (M.mtx, K.mtx, locations.csv) | fmu (Structure.fmu, FMI 2.0 "
                   "co-simulation, any structure) | ssp (--out FILE.ssp: the structure and "
                   "one damper per hole, connected)")
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, "> 0 [Hz]"),
                   default=11.5, help="ssp: the excitation's frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=2.0, help="ssp: the default experiment's stop time [s] (2)")


def _add_transient(p) -> None:
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, _POSITIVE_HZ),
                   default=11.5, help="excitation frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: 0 < x <= 100,
                                               "0 < stop time <= 100 [s]"),
                   default=2.0, help="[s] (2)")
    p.add_argument("--integrator", type=_choice("--integrator", INTEGRATORS),
                   default="generalized-alpha", help="generalized-alpha (the full FE model) | "
                   "exact-modal (Structure.fmu's model: exact for the held forces)")


def _transient_coupling(args) -> None:
    """The exact step's couplings (explicit, jacobi) are not the case's: a coupling the
    case does not know is the transient's own."""
    coupling = args.coupling
    if coupling == "jacobi" or args.integrator == "exact-modal":
        args.coupling = None
    if args.integrator == "exact-modal":
        coupling = coupling or "jacobi"
    args.transient_coupling = coupling


def _add_ssp_check(p) -> None:
    p.add_argument("ssp", type=Path, help="the archive (export --kind ssp --out FILE.ssp)")
    p.add_argument("--step", type=_number("--step", lambda x: 0 < x <= 0.01,
                                          "0 < step <= 0.01 [s]"),
                   default=1e-4, help="communication step [s] (1e-4)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=None, help="[s] (default: the archive's default experiment)")
    p.add_argument("--masters", type=_masters, default=None, metavar="NAMES",
                   help="comma list out of ecos, ecospy, libcosim, container (default: all)")


def _add_run(p) -> None:
    p.add_argument("--quick", action="store_true",
                   help="shorter runs and coarser sweeps (a smoke test of the job)")


def _add_design(p) -> None:
    p.add_argument("--modes", type=_modes, default=(1,), help="target modes, e.g. 1,2 (1)")
    p.add_argument("--force", type=_number("--force", lambda x: x > 0, "> 0 [N]"),
                   default=1.0, help="force amplitude at the excitation point [N] (1)")
    p.add_argument("--mass-budget", type=_number("--mass-budget", lambda x: x > 0,
                                                 "> 0 [kg]"),
                   help="the most powder the designs may add [kg] (default: no limit)")
    p.add_argument("--seed", type=_number("--seed", lambda n: n >= 0, "an integer >= 0", int),
                   default=1, help="the optimiser's seed (1); the same seed gives the same "
                   "front, serially or in parallel")
    p.add_argument("--evaluations", type=_number("--evaluations", lambda n: n >= 1,
                                                 "an integer >= 1", int),
                   default=320, help="designs to evaluate (320)")
    p.add_argument("--population", type=_number("--population", lambda n: n >= 4,
                                                "an integer >= 4", int),
                   help="NSGA-II's population (default: 4 per variable, 8..40)")
    p.add_argument("--pick", default="knee", help=f"best.toml's design: {PICKS} (knee)")


def _add_random(p) -> None:
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--band", type=_band, metavar="F1,F2",
                        help="a flat PSD from F1 to F2 [Hz] (with --level)")
    source.add_argument("--psd", type=Path, metavar="CSV", help="the PSD: a CSV of frequency "
                        "[Hz], psd (log-log interpolated, zero outside)")
    p.add_argument("--level", type=_number("--level", lambda x: x > 0,
                                           "> 0 [N²/Hz, or (m/s²)²/Hz with --input base]"),
                   help="the flat band's level [N²/Hz], or "
                   "[(m/s²)²/Hz] with --input base")
    p.add_argument("--input", type=_choice("--input", RANDOM_INPUTS), default="force",
                   help="force (at the excitation point) | base (the clamp's acceleration, "
                   "the built-in beam, --method linearized)")
    p.add_argument("--method", type=_choice("--method", RANDOM_METHODS), default="linearized",
                   help="linearized (statistical linearisation, seconds) | time "
                   "(co-simulated realisations, the reference)")
    p.add_argument("--duration", type=_number("--duration", lambda x: 0 < x <= 3600,
                                              "0 < duration <= 3600 [s]"),
                   help="time: the measured period of each realisation [s] (default: "
                   "1/df, df half the lightest mode's zeta f)")
    p.add_argument("--seeds", type=_number("--seeds", lambda n: n >= 1, "an integer >= 1", int),
                   help=f"time: realisations ({DEFAULT_SEEDS})")


# ---------------------------------------------------------------------------
# The registry
# ---------------------------------------------------------------------------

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


COMMANDS = (
    Command("case", "print the effective case as TOML", fmu=""),
    Command("modes", "natural frequencies: bare, empty, loaded", _add_modes),
    Command("free", "free vibration from a static tip deflection", _add_free, writes=True),
    Command("frf", "FRF at the measurement points, empty and loaded", _add_frf, writes=True,
            jobs=lambda a: 6 if a.method == "cosim" else 0),
    Command("study", "parameter study (paper Figs. 11-13), harmonic balance", _add_study,
            writes=True, jobs=lambda a: len(a.values or DEFAULT_VALUES[a.kind])),
    Command("calibrate", "fit damper knobs to a measured FRF (harmonic balance at each force "
            "level)", _add_calibrate, writes=True),
    Command("export", "the built-in beam as a modal model or as FE matrices, with a case file "
            "that imports it; or the structure as an FMU", _add_export, writes=True, fmu="ssp"),
    Command("transient", "the loaded rig from rest under the sine: a time history, with the "
            "host's integrator or the structure FMU's exact step", _add_transient, writes=True,
            couplings=COUPLINGS + ("jacobi",), prepare=_transient_coupling),
    Command("ssp-check", "run an SSP of export --kind ssp in every FMI master installed and "
            "compare each with the host's co-simulation", _add_ssp_check, fmu="",
            common=False),
    Command("run", "the paper's cases into --out with report.md", _add_run, writes=True,
            jobs=lambda a: 15),
    Command("design", "a Pareto front of layouts: peaks of the target modes against added "
            "mass (NSGA-II over the case's [design] table)", _add_design, writes=True,
            jobs=lambda a: a.population or 8),
    Command("random", "the RMS response to a random excitation's PSD, empty and loaded "
            "(time-domain realisations or statistical linearisation)", _add_random,
            writes=True,
            jobs=lambda a: 2 * (a.seeds or DEFAULT_SEEDS) if a.method == "time" else 0),
)
_BY_NAME = {c.name: c for c in COMMANDS}

#: Library parameter names whose option is named otherwise (the rest are --<name>).
_OPTION_OF = {"packing_ratio": "--packing", "particle_set": "--particles",
              "measurement": "--measured", "kind": "study", "ssp": "ssp"}


def option_name(name: str) -> str:
    """The option (or argument) that sets the library parameter ``name`` (an error the
    library raises about a parameter is reported under it); ``name`` if none does."""
    if name in _OPTION_OF:
        return _OPTION_OF[name]
    flag = "--" + name.replace("_", "-")
    known = {s for c in COMMANDS for s in _parser_options(c)}
    return flag if flag in known else name


def _add_options(p: argparse.ArgumentParser, command: Command) -> argparse.ArgumentParser:
    """``command``'s arguments and options on its parser."""
    if command.name == "study":
        p.add_argument("kind", type=_choice("study", STUDIES), help=" | ".join(STUDIES))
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m beam_host",
                     description="FE cantilever co-simulated with the particle-damper FMU")
    sub = parser.add_subparsers(dest="command", required=True)
    for c in COMMANDS:
        _add_options(sub.add_parser(c.name, help=c.help), c)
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
    args = build_parser().parse_args(argv)
    command = _BY_NAME[args.command]
    prefix = f"python -m beam_host {args.command}: error:"
    try:
        # the matrices are small (a few hundred unknowns): one BLAS thread is
        # faster, and gives the same digits as the runtime's parallel jobs
        with threadpool_limits(limits=1), _warnings_as_lines():
            return _dispatch(command, args)
    except InputError as err:
        flag = option_name(err.name)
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
