"""``python -m beam_host COMMAND``: parse the command line and dispatch.

Each command's computation and its files live with the computation
(``free``, ``frf``, ``studies``, ``paper``); this module only turns options
into a case and calls them. Bad options, case files or damper parameters end
the command with status 2 and one line naming the field, its value and what
is allowed; results are written only when the whole computation has
succeeded, each file atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import warnings
from pathlib import Path

from beam_host.case import BACKENDS, COUPLINGS, case_to_toml, load_case
from beam_host.experiments.time_history import INTEGRATORS
from beam_host.errors import InputError

__all__ = ["main", "build_parser", "effective_case"]


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, status 2."""

    def error(self, message):
        if message.startswith("argument ") and ": " in message:
            head, rest = message.split(": ", 1)
            if rest.startswith(head.split()[-1].split("/")[0]):   # our own "NAME = value: ..."
                message = rest
        self.exit(2, f"{self.prog}: error: {message}\n")


def _choice(flag: str, choices):
    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: one of {', '.join(choices)}")
        return text
    return parse


def _number(flag: str, ok, allowed: str, kind=float):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: {allowed}") from None
        if not (math.isfinite(value) and ok(value)):
            raise argparse.ArgumentTypeError(f"{flag} = {value!r}: {allowed}")
        return value
    return parse


_POSITIVE_HZ = "> 0 [Hz]"


def _common(p: argparse.ArgumentParser, couplings=COUPLINGS) -> None:
    p.add_argument("--case", type=Path, help="case file (TOML, merged over the paper's rig; "
                   "it needs to hold only what it changes)")
    p.add_argument("--particles", help="particle set: tungsten | steel (or one of the case's)")
    p.add_argument("--packing", type=_number("--packing", lambda x: 0 < x < 1,
                                             "0 < packing < 1"), help="packing ratio, 0 < A < 1")
    p.add_argument("--backend", type=_choice("--backend", BACKENDS), help="fmu | inprocess")
    p.add_argument("--coupling", type=_choice("--coupling", couplings),
                   help=" | ".join(couplings))
    p.add_argument("--step", type=_number("--step", lambda x: 0 < x <= 0.01,
                                          "0 < step <= 0.01 [s]"),
                   help="communication step H [s]")
    p.add_argument("--bed-model", type=_number("--bed-model", lambda n: n in (0, 1, 2),
                                               "0, 1 or 2", int),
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


def _bar(args, **kwargs):
    """A tqdm progress bar, shown on a terminal or with --progress (never in a log)."""
    from tqdm import tqdm

    show = getattr(args, "progress", False) or sys.stderr.isatty()
    return tqdm(disable=not show, **kwargs)


#: The library's parameter names and the options that set them: an error the
#: library raises about a parameter is reported under its option's name.
FLAGS = {"duration": "--duration", "values": "--values", "point": "--point",
         "excite": "--excite", "fmax": "--fmax", "fmin": "--fmin", "df": "--df",
         "dwell": "--dwell", "workers": "--workers", "scheduler": "--scheduler",
         "fit": "--fit", "measurement": "--measured", "count": "--count", "step": "--step",
         "packing_ratio": "--packing",
         "particle_set": "--particles", "out": "--out", "modes": "--modes",
         "kind": "study", "method": "--method", "force": "--force",
         "mass_budget": "--mass-budget", "evaluations": "--evaluations", "pick": "--pick",
         "seed": "--seed", "population": "--population", "masters": "--masters",
         "stop_time": "--stop-time", "ssp": "ssp", "integrator": "--integrator",
         "coupling": "--coupling", "frequency": "--frequency"}

#: Commands that write files into --out (checked before any work).
WRITERS = ("free", "frf", "study", "calibrate", "export", "run", "design", "transient")
#: Commands that open a :class:`beam_host.rig.Rig` before any work (it checks --fmu).
OPENS_A_RIG = ("modes", "free", "frf", "study", "calibrate", "design", "transient")


#: Commands that step the damper FMU (export only with --kind ssp, which ships it).
USES_THE_FMU = ("modes", "free", "frf", "study", "calibrate", "design", "run", "transient")


def _needs_default_fmu(args) -> bool:
    """Whether the command runs the default damper FMU (so builds it on first use)."""
    if getattr(args, "fmu", None) is not None or getattr(args, "backend", None) == "inprocess":
        return False
    return args.command in USES_THE_FMU or (args.command == "export" and args.kind == "ssp")


def _parallel(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=_number("--workers", lambda n: n >= 1, "an integer >= 1",
                                             int),
                   help="local processes for the independent jobs (default: one per core); "
                   "results equal the serial run's")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the jobs on a dask.distributed cluster (tcp://host:port); the "
                   "FMU travels to the workers as bytes")


def effective_case(args):
    """The case with the command-line options applied, validated."""
    case = load_case(args.case)
    changes = {name: value for name, value in (
        ("packing_ratio", args.packing), ("backend", args.backend),
        ("coupling", args.coupling), ("step", args.step)) if value is not None}
    if args.particles is not None:
        if args.particles not in case.particle_sets:
            raise InputError("--particles", args.particles,
                             f"one of {', '.join(case.particle_sets)}")
        changes["particle_set"] = args.particles
    damper = dict(case.damper)
    if args.bed_model is not None:
        damper["bed_model"] = args.bed_model
    if args.table is not None:
        damper["table"] = str(args.table.resolve())
    if damper != case.damper:
        changes["damper"] = damper
    return case.with_options(**changes) if changes else case


def _jobs(args, count: int):
    """Where the command's independent jobs run (--workers, --scheduler)."""
    from beam_host.parallel import Jobs, default_workers

    workers = default_workers(count) if args.workers is None else args.workers
    return Jobs(workers, args.scheduler)


def cmd_case(args) -> int:
    sys.stdout.write(case_to_toml(effective_case(args)))
    return 0


def cmd_modes(args) -> int:
    from beam_host.dampers import hole_parameters
    from beam_host.rig import Rig
    from beam_host.structures.structure import CONFIGURATIONS, assemble

    case = effective_case(args)
    ndof = assemble(case, "empty").ndof
    if args.count > ndof:
        raise InputError("--count", args.count, f"at most {ndof} for this structure")
    with Rig(case.backend, args.fmu) as rig:
        masses = rig.bank(hole_parameters(case), 10.0).particle_masses.copy()
    result = {}
    for config in CONFIGURATIONS:
        structure = assemble(case, config, masses)
        result[config] = [float(f) for f in structure.natural_frequencies(args.count)[0]]
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{'mode':>4} {'bare [Hz]':>12} {'empty [Hz]':>12} {'loaded [Hz]':>12}")
    for k in range(args.count):
        print(f"{k + 1:>4} {result['bare'][k]:12.4f} {result['empty'][k]:12.4f} "
              f"{result['loaded'][k]:12.4f}")
    return 0


def cmd_free(args) -> int:
    from beam_host.experiments.free import compute_free
    from beam_host.reports.free_report import write_free
    from beam_host.rig import Rig

    case = effective_case(args)
    with Rig(case.backend, args.fmu) as rig:         # checks the FMU, opens nothing yet
        r = compute_free(case, args.duration, rig=rig)  # checks the duration first
    paths = write_free(args.out, case, r)
    print(f"f1 empty {r.f1_empty:.4f} Hz, zeta {r.zeta_empty:.5f}; loaded "
          f"{r.f1_loaded:.4f} Hz, zeta {r.zeta_loaded:.5f}")
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def cmd_frf(args) -> int:
    from beam_host.experiments.frf import check_frf, compute_frf, sweep_frequencies
    from beam_host.reports.frf_report import write_frf
    from beam_host.rig import Rig

    case = effective_case(args)
    if args.excite is not None:
        excite = args.excite
        if not case.imported:
            excite = case.point_index(excite, "excite")
        elif excite not in case.structure.location_names:
            excite = case.point_names[case.point_index(excite, "excite") - 1]
        case = case.with_options(excite_point=excite)
    _check_fmax(case, args.fmax)
    if args.fmax < args.fmin:
        raise InputError("--fmax", args.fmax, f">= --fmin = {args.fmin}")
    jobs = _jobs(args, 6) if args.method == "cosim" or args.workers or args.scheduler \
        else None
    check_frf(args.method, args.dwell, jobs)         # before any work and any bar
    freqs = sweep_frequencies(args.fmin, args.fmax, args.df)
    desc = "stepped sine" if args.method == "cosim" else "harmonic balance"
    with contextlib.ExitStack() as stack:
        if jobs is not None:
            stack.enter_context(jobs)
        rig = stack.enter_context(Rig(case.backend, args.fmu))   # the FMU opened once
        bar = stack.enter_context(_bar(args, total=2 * len(freqs), desc=desc, unit="freq"))
        result = compute_frf(case, freqs, args.method, progress=bar, jobs=jobs,
                             dwell=args.dwell, rig=rig)
    print("wrote " + ", ".join(map(str, write_frf(args.out, result))))
    return 0


def _check_fmax(case, fmax: float) -> None:
    """An imported matrix model is reduced for frequencies up to its [structure] fmax."""
    if case.imported and case.structure.kind == "matrices" and fmax > case.structure.fmax:
        raise InputError("--fmax", fmax, f"<= structure.fmax = {case.structure.fmax:g} Hz, "
                         "the frequency the imported matrices were reduced for (raise fmax "
                         "in the case file)")


def _values(text: str) -> list:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--values = {text!r}: comma-separated numbers") \
            from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"--values = {text!r}: one or more numbers > 0")
    return values


def cmd_study(args) -> int:
    from beam_host.rig import Rig
    from beam_host.experiments.studies import DEFAULT_VALUES, check_study, run_study
    from beam_host.reports.study_report import write_study

    case = effective_case(args)
    point = len(case.point_names) if args.point is None else args.point
    values = DEFAULT_VALUES[args.kind] if args.values is None else args.values
    check_study(case, args.kind, values, point)    # before any work and any progress bar
    with _jobs(args, len(values)) as jobs, Rig(case.backend, args.fmu) as rig, \
            _bar(args, total=len(values), desc=f"study {args.kind}", unit="value") as bar:
        result = run_study(case, args.kind, values, point, args.modes,
                           fmu_path=rig.fmu_path, progress=bar, jobs=jobs, rig=rig)
    print("wrote " + ", ".join(map(str, write_study(args.out, result, case))))
    return 0


def _fit_names(text: str) -> tuple:
    from beam_host.experiments.calibration import check_fit_names

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    try:
        check_fit_names(names)
    except InputError as err:
        raise argparse.ArgumentTypeError(f"--fit = {text!r}: {err.allowed}") from None
    return names


def cmd_calibrate(args) -> int:
    from beam_host.experiments.calibration import calibrate, check_calibration, default_fit, read_measurement
    from beam_host.reports.calibration_report import write_calibration
    from beam_host.rig import Rig

    case = effective_case(args)
    measurement = read_measurement(args.measured, case.point_names)
    fit = args.fit or default_fit(case)
    check_calibration(case, measurement, fit)     # before the bar
    with Rig(case.backend, args.fmu) as rig, _bar(args, desc="calibrate", unit="model") as bar:
        cal = calibrate(case, measurement, fit, progress=bar, rig=rig)
    for name, (value, rel) in cal.fitted.items():
        print(f"{name} = {value:.6g} (relative std {100 * rel:.2g} %)")
    print(f"residual rms {cal.residual_rms:.4g} in log10|H| over {measurement.count} values; "
          f"{'converged' if cal.converged else 'NOT converged: ' + cal.message}")
    print("wrote " + ", ".join(map(str, write_calibration(args.out, cal))))
    return 0


def cmd_export(args) -> int:
    from beam_host.structures.export import export_structure

    case = effective_case(args)
    if args.kind == "ssp":
        from beam_host.structures.ssp import write_ssp

        print(f"wrote {write_ssp(case, args.out, args.frequency, args.stop_time, args.fmu)}")
        return 0
    print("wrote " + ", ".join(map(str, export_structure(case, args.kind, args.out))))
    return 0


def cmd_transient(args) -> int:
    from beam_host.rig import Rig
    from beam_host.structures.structure_fmu import hole_names
    from beam_host.experiments.time_history import transient
    from beam_host.reports.transient_report import write_transient

    coupling = args.coupling
    if coupling == "jacobi" or args.integrator == "exact-modal":
        args.coupling = None                 # the exact step's couplings are not the case's
    case = effective_case(args)
    if args.integrator == "exact-modal":
        coupling = coupling or "jacobi"
    with Rig(case.backend, args.fmu) as rig:
        run = transient(case, args.frequency, args.stop_time, None, args.integrator,
                        coupling, rig=rig)
    print(f"{len(run.time) - 1} steps of {run.step:g} s ({run.integrator}, {run.coupling})")
    print("wrote " + ", ".join(map(str, write_transient(args.out, run, hole_names(case)))))
    return 0


def _masters(text: str) -> tuple:
    from beam_host.experiments.ssp_masters import MASTERS

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in MASTERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--masters = {text!r}: a comma list out of "
                                         f"{', '.join(MASTERS)}")
    return names


def cmd_ssp_check(args) -> int:
    from beam_host.experiments.ssp_masters import MASTERS, TOLERANCE, ssp_check

    check = ssp_check(args.ssp, args.step, args.stop_time, args.masters or MASTERS)
    print(f"{args.ssp}: {len(check.time)} steps of {check.step:g} s; the host's exact modal "
          "step with the masters' Jacobi coupling is the reference")
    print(f"{'master':<10} {'deviation':>10} {'time [s]':>9}  result (allowed: "
          f"{TOLERANCE:g} of each output's largest value; ecos: its 6 printed decimals besides)")
    for run in check.runs:
        if run.values is None:
            why = f"skipped: {run.skipped}" if run.failed is None else f"FAILED: {run.failed}"
            print(f"{run.master:<10} {'':>10} {run.seconds:>9.1f}  {why}")
            continue
        print(f"{run.master:<10} {check.deviation(run):>10.2e} {run.seconds:>9.1f}  "
              f"{'same' if check.same(run) else 'DIFFERENT'}")
    return 0 if check.passed() else 1


def cmd_run(args) -> int:
    from beam_host.reports.paper_report import run_paper

    case = effective_case(args)
    if case.imported:
        raise InputError("run", case.structure.kind, "run reproduces the paper's beam; for an "
                         "imported structure use modes, free, frf, study and calibrate")
    with _jobs(args, 15) as jobs:
        report = run_paper(case, args.out, args.fmu, quick=args.quick, jobs=jobs)
    print(f"results in {args.out}/ ; report: {report}")
    return 0


def _modes(text: str) -> tuple:
    try:
        modes = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--modes = {text!r}: comma-separated mode numbers "
                                         "1..6") from None
    if not modes or len(set(modes)) != len(modes) or not all(1 <= k <= 6 for k in modes):
        raise argparse.ArgumentTypeError(f"--modes = {text!r}: distinct mode numbers 1..6")
    return modes


def cmd_design(args) -> int:
    from beam_host.experiments.design import DesignSettings, check_design, check_pick, design_space, \
        parse_design, run_design
    from beam_host.reports.design_report import write_design
    from beam_host.rig import Rig

    case = effective_case(args)
    space = parse_design(design_space(args.case), case)
    settings = DesignSettings(modes=args.modes, force=args.force, mass_budget=args.mass_budget)
    check_design(case, space, settings)            # before any work and any bar
    check_pick(args.pick, settings.modes)
    with _jobs(args, args.population or 8) as jobs, Rig(case.backend, args.fmu) as rig, \
            _bar(args, total=args.evaluations, desc="design", unit="design") as bar:
        result = run_design(case, space, settings, args.evaluations, args.seed,
                            args.population, fmu_path=rig.fmu_path, jobs=jobs, rig=rig,
                            archive_path=args.out / "evaluations.jsonl", progress=bar)
    paths = write_design(args.out, result, args.pick)
    print(f"{len(result.front)} designs on the Pareto front of {result.evaluations} "
          f"({result.computed} computed, {result.reused} from an earlier run)")
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def _add_design(sub) -> None:
    from beam_host.experiments.design import PICKS

    p = sub.add_parser("design", help="a Pareto front of layouts: peaks of the target modes "
                       "against added mass (NSGA-II over the case's [design] table)")
    _common(p)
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
    _parallel(p)
    p.set_defaults(func=cmd_design)


def _point(text: str):
    """A measurement point: its number (1..6 on the beam) or a location name; checked
    against the case by :meth:`beam_host.case.Case.point_index`."""
    text = text.strip()
    return int(text) if text.isdigit() else text


def _add_frf(sub) -> None:
    from beam_host.experiments.frf import DWELLS, METHODS

    p = sub.add_parser("frf", help="FRF at the measurement points, empty and loaded")
    _common(p)
    p.add_argument("--excite", type=_point,
                   help="excitation point: 1..6 or P1..P6 on the beam, a location name of an "
                   "imported structure (default: the case's)")
    hz = _number("--fmin", lambda x: x > 0, _POSITIVE_HZ)
    p.add_argument("--fmin", type=hz, default=1.0, help="first frequency [Hz] (1)")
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
    _parallel(p)
    p.set_defaults(func=cmd_frf)


def _add_study(sub) -> None:
    from beam_host.experiments.studies import STUDIES

    p = sub.add_parser("study", help="parameter study (paper Figs. 11-13), harmonic balance")
    p.add_argument("kind", type=_choice("study", STUDIES), help=" | ".join(STUDIES))
    _common(p)
    p.add_argument("--values", type=_values,
                   help="comma-separated values of the studied parameter")
    p.add_argument("--point", type=_point,
                   help="measurement point: its number or name (default: the last, P6 on the "
                   "beam)")
    p.add_argument("--modes", type=_number("--modes", lambda n: 1 <= n <= 6, "1..6", int),
                   default=3, help="number of first modes (3)")
    _parallel(p)
    p.set_defaults(func=cmd_study)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m beam_host",
                     description="FE cantilever co-simulated with the particle-damper FMU")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("case", help="print the effective case as TOML")
    _common(p)
    p.set_defaults(func=cmd_case)
    p = sub.add_parser("modes", help="natural frequencies: bare, empty, loaded")
    _common(p)
    p.add_argument("--count", type=_number("--count", lambda n: n >= 1, "an integer >= 1", int),
                   default=5, help="number of modes (5)")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("free", help="free vibration from a static tip deflection")
    _common(p)
    p.add_argument("--duration", type=_number("--duration", lambda x: 0 < x <= 100,
                                              "0 < duration <= 100 [s]"),
                   default=2.0, help="simulated time [s] (2)")
    p.set_defaults(func=cmd_free)
    _add_frf(sub)
    _add_study(sub)
    p = sub.add_parser("calibrate", help="fit damper knobs to a measured FRF (harmonic "
                       "balance at each force level)")
    _common(p)
    p.add_argument("--measured", type=Path, required=True, metavar="FILE",
                   help="CSV: force [N], frequency [Hz] and one or more of P1..P6 holding "
                   "|H| [(m/s2)/N]")
    p.add_argument("--fit", type=_fit_names, default=None, metavar="NAMES",
                   help="comma list out of strain_rate_invariant, damping_scale, zeta, "
                   "bed_restitution (bed_model = 1 only); default "
                   "strain_rate_invariant,damping_scale (damping_scale with bed_model 2)")
    p.set_defaults(func=cmd_calibrate)
    p = sub.add_parser("export", help="the built-in beam as a modal model or as FE matrices, "
                       "with a case file that imports it; or the structure as an FMU")
    _common(p)
    p.add_argument("--kind", type=_choice("--kind", ("modal", "matrices", "fmu", "ssp")),
                   required=True, help="modal (frequencies, damping ratios, shapes.csv) | "
                   "matrices (M.mtx, K.mtx, locations.csv) | fmu (Structure.fmu, FMI 2.0 "
                   "co-simulation, any structure) | ssp (--out FILE.ssp: the structure and "
                   "one damper per hole, connected)")
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, "> 0 [Hz]"),
                   default=11.5, help="ssp: the excitation's frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=2.0, help="ssp: the default experiment's stop time [s] (2)")
    p.set_defaults(func=cmd_export)
    p = sub.add_parser("transient", help="the loaded rig from rest under the sine: a time "
                       "history, with the host's integrator or the structure FMU's exact step")
    _common(p, COUPLINGS + ("jacobi",))
    p.add_argument("--frequency", type=_number("--frequency", lambda x: x > 0, _POSITIVE_HZ),
                   default=11.5, help="excitation frequency [Hz] (11.5)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: 0 < x <= 100,
                                               "0 < stop time <= 100 [s]"),
                   default=2.0, help="[s] (2)")
    p.add_argument("--integrator", type=_choice("--integrator", INTEGRATORS),
                   default="generalized-alpha", help="generalized-alpha (the full FE model) | "
                   "exact-modal (Structure.fmu's model: exact for the held forces)")
    p.set_defaults(func=cmd_transient)
    p = sub.add_parser("ssp-check", help="run an SSP of export --kind ssp in every FMI master "
                       "installed and compare each with the host's co-simulation")
    p.add_argument("ssp", type=Path, help="the archive (export --kind ssp --out FILE.ssp)")
    p.add_argument("--step", type=_number("--step", lambda x: 0 < x <= 0.01,
                                          "0 < step <= 0.01 [s]"),
                   default=1e-4, help="communication step [s] (1e-4)")
    p.add_argument("--stop-time", type=_number("--stop-time", lambda x: x > 0, "> 0 [s]"),
                   default=None, help="[s] (default: the archive's default experiment)")
    p.add_argument("--masters", type=_masters, default=None, metavar="NAMES",
                   help="comma list out of ecos, ecospy, libcosim, container (default: all)")
    p.set_defaults(func=cmd_ssp_check)
    p = sub.add_parser("run", help="the paper's cases into --out with report.md")
    _common(p)
    p.add_argument("--quick", action="store_true",
                   help="shorter runs and coarser sweeps (a smoke test of the job)")
    _parallel(p)
    p.set_defaults(func=cmd_run)
    _add_design(sub)
    return parser


@contextlib.contextmanager
def _warnings_as_lines():
    """Python warnings from the library as one 'warning: ...' line each on stderr."""
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = lambda message, *rest, **kw: print(f"warning: {message}",
                                                                  file=sys.stderr)
        yield


def main(argv=None) -> int:
    from threadpoolctl import threadpool_limits

    from damper_fmu.fmu_file import FmuError, check_fmu, ensure_fmu
    from damper_fmu.model import ParameterError
    from damper_fmu.results import OutputError, check_output_dir

    from beam_host.dampers.bank import DamperError
    from beam_host.solvers.coupling import CouplingError

    args = build_parser().parse_args(argv)
    prefix = f"python -m beam_host {args.command}: error:"
    try:
        # the matrices are small (a few hundred unknowns): one BLAS thread is
        # faster, and gives the same digits as the jobs of beam_host.parallel
        with threadpool_limits(limits=1), _warnings_as_lines():
            # before any work (and any progress bar)
            if args.command in WRITERS:
                check_output_dir(args.out)
            if getattr(args, "fmu", None) is not None and args.command not in OPENS_A_RIG:
                check_fmu(args.fmu)
            if _needs_default_fmu(args):
                ensure_fmu()                  # the explicit first-use build (never a library's)
            return args.func(args)
    except InputError as err:
        flag = FLAGS.get(err.name)
        text = f"{flag} = {err.value!r}: {err.allowed}" if flag else str(err)
        print(f"{prefix} {text}", file=sys.stderr)
        return 2
    except (DamperError, ParameterError, FmuError, OutputError, FileNotFoundError) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 2
    except CouplingError as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"python -m beam_host {args.command}: interrupted; no results written",
              file=sys.stderr)
        return 130
