"""``python -m beam_host COMMAND``: case, modes, free, frf.

Bad options, case files or damper parameters end the command with status 2
and one line naming the field, its value and what is allowed; results are
written only when the whole computation has succeeded, each file atomically.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from damper_fmu.results import write_csv, write_json

from .case import MEASUREMENT_POINTS, POINT_NAMES as POINTS, CaseError, case_to_toml, \
    load_case



class UsageError(Exception):
    """An error of the user's input; printed as one line, exit status 2."""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--case", type=Path, help="case file (TOML); default: the paper's rig")
    p.add_argument("--particles", help="particle set: tungsten | steel (or one of the case's)")
    p.add_argument("--packing", type=float, help="packing ratio, 0 < A < 1")
    p.add_argument("--backend", help="damper backend: fmu | inprocess")
    p.add_argument("--coupling", help="implicit | explicit")
    p.add_argument("--step", type=float, help="communication step H [s]")
    p.add_argument("--fmu", type=Path, help="the damper FMU (default: dist/ParticleDamper.fmu, "
                   "built on first use)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory")


def _parallel(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, help="local processes for the independent jobs "
                   "(default: one per core); results equal the serial run's")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the jobs on a dask.distributed cluster (tcp://host:port); the "
                   "FMU travels to the workers as bytes")


def effective_case(args):
    """The case with the command-line options applied, validated."""
    case = load_case(args.case)
    changes = {}
    if args.particles is not None:
        if args.particles not in case.particle_sets:
            raise CaseError("--particles", args.particles,
                            f"one of {', '.join(case.particle_sets)}")
        changes["particle_set"] = args.particles
    if args.packing is not None:
        if not (math.isfinite(args.packing) and 0 < args.packing < 1):
            raise CaseError("--packing", args.packing, "0 < packing < 1")
        changes["packing_ratio"] = args.packing
    if args.backend is not None:
        if args.backend not in ("fmu", "inprocess"):
            raise CaseError("--backend", args.backend, "one of fmu, inprocess")
        changes["backend"] = args.backend
    if args.coupling is not None:
        if args.coupling not in ("implicit", "explicit"):
            raise CaseError("--coupling", args.coupling, "one of implicit, explicit")
        changes["coupling"] = args.coupling
    if args.step is not None:
        if not (math.isfinite(args.step) and 0 < args.step <= 0.01):
            raise CaseError("--step", args.step, "0 < step <= 0.01 [s]")
        changes["step"] = args.step
    return case.with_options(**changes) if changes else case


def cmd_case(args) -> int:
    sys.stdout.write(case_to_toml(effective_case(args)))
    return 0


def cmd_modes(args) -> int:
    from .beam import build_beam, natural_frequencies
    from .experiments import particle_masses

    case = effective_case(args)
    if args.count < 1:
        raise CaseError("--count", args.count, "an integer >= 1")
    masses = particle_masses(case, case.backend, args.fmu)
    result = {}
    for config in ("bare", "empty", "loaded"):
        beam = build_beam(case, config, masses if config == "loaded" else None)
        if args.count > beam.ndof:
            raise CaseError("--count", args.count, f"at most {beam.ndof} for this mesh")
        result[config] = [float(f) for f in natural_frequencies(beam, args.count)[0]]
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{'mode':>4} {'bare [Hz]':>12} {'empty [Hz]':>12} {'loaded [Hz]':>12}")
        for k in range(args.count):
            print(f"{k + 1:>4} {result['bare'][k]:12.4f} {result['empty'][k]:12.4f} "
                  f"{result['loaded'][k]:12.4f}")
    return 0


def _describe(case) -> str:
    return (f"{case.particle_set}, packing {case.packing_ratio:g}, {len(case.holes)} holes, "
            f"{case.backend}/{case.coupling}, h={case.step:g} s")


def compute_free(case, duration: float, fmu_path=None) -> tuple:
    """Free vibration, empty and loaded: (empty, loaded, summary); writes nothing."""
    from .beam import build_beam, natural_frequencies
    from .experiments import decay_fit, free_vibration, loaded_first_frequency

    empty = free_vibration(case, False, duration)
    loaded = free_vibration(case, True, duration, fmu_path=fmu_path)
    f_empty = float(natural_frequencies(build_beam(case, "empty"), 1)[0][0])
    f_loaded = loaded_first_frequency(case, loaded.particle_masses)
    f1e, ze = decay_fit(empty.time, empty.acceleration[:, 5], f_empty)
    f1l, zl = decay_fit(loaded.time, loaded.acceleration[:, 5], f_loaded)
    summary = {
        "f1_empty": f1e, "f1_loaded": f1l, "zeta_empty": ze, "zeta_loaded": zl,
        "f1_modes_empty": f_empty, "f1_modes_loaded": f_loaded,
        "particle_mass": float(np.sum(loaded.particle_masses)),
        "energy": {"initial": loaded.initial_energy, "final": loaded.final_energy,
                   "structural_dissipation": loaded.structural_dissipation,
                   "damper_dissipation": float(np.sum(loaded.damper_energy))},
        "case": _describe(case),
    }
    return empty, loaded, summary


def write_free(out: Path, case, empty, loaded, summary: dict) -> None:
    """The files of ``free``: free.csv, free_empty.csv, free.png, summary.json."""
    from .experiments import TIP_DEFLECTION
    from .plots import free_vibration_figure

    header = ["time", *POINTS]
    write_csv(out / "free_empty.csv", header, np.column_stack([empty.time, empty.acceleration]))
    write_csv(out / "free.csv", header, np.column_stack([loaded.time, loaded.acceleration]))
    free_vibration_figure(out / "free.png", empty, loaded,
                          f"Free vibration from {1000 * TIP_DEFLECTION:g} mm tip deflection "
                          f"({_describe(case)})")
    write_json(out / "summary.json", summary)


def cmd_free(args) -> int:
    case = effective_case(args)
    if not (math.isfinite(args.duration) and 0 < args.duration <= 100):
        raise CaseError("--duration", args.duration, "0 < duration <= 100 [s]")
    empty, loaded, s = compute_free(case, args.duration, args.fmu)
    write_free(args.out, case, empty, loaded, s)
    print(f"f1 empty {s['f1_empty']:.4f} Hz, zeta {s['zeta_empty']:.5f}; loaded "
          f"{s['f1_loaded']:.4f} Hz, zeta {s['zeta_loaded']:.5f}")
    print(f"wrote {args.out / 'free.csv'}, {args.out / 'free_empty.csv'}, "
          f"{args.out / 'free.png'}, {args.out / 'summary.json'}")
    return 0


def cmd_frf(args) -> int:
    from tqdm import tqdm

    from .frf import compute_frf, sweep_frequencies, write_frf

    case = effective_case(args)
    if args.excite is not None:
        if args.excite not in range(1, MEASUREMENT_POINTS + 1):
            raise CaseError("--excite", args.excite, f"a point 1..{MEASUREMENT_POINTS}")
        case = case.with_options(excite_point=args.excite)
    freqs = sweep_frequencies(args.fmin, args.fmax, args.df)
    from .frf import DWELLS, METHODS

    if args.method not in METHODS:
        raise CaseError("--method", args.method, f"one of {', '.join(METHODS)}")
    if args.method == "hb":
        # harmonic balance runs in one process and has no dwell: refuse, not ignore
        for name, value in (("--dwell", args.dwell), ("--workers", args.workers),
                            ("--scheduler", args.scheduler)):
            if value is not None:
                raise CaseError(name, value, "only with --method cosim")
    dwell = "seeded" if args.dwell is None else args.dwell
    if dwell not in DWELLS:
        raise CaseError("--dwell", dwell, f"one of {', '.join(DWELLS)}")
    desc = "stepped sine" if args.method == "cosim" else "harmonic balance"
    # the seeded stepped sine's pieces are jobs; about three per worker
    with _jobs(args, 6) as jobs, tqdm(total=2 * len(freqs), desc=desc, unit="freq") as bar:
        result = compute_frf(case, freqs, args.method, args.fmu, progress=bar, jobs=jobs,
                             dwell=dwell)
    paths = write_frf(args.out, result)
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def cmd_study(args) -> int:
    from tqdm import tqdm

    from .studies import DEFAULT_VALUES, STUDIES, run_study

    case = effective_case(args)
    if args.kind not in STUDIES:
        raise CaseError("study", args.kind, f"one of {', '.join(STUDIES)}")
    if args.values is None:
        values = DEFAULT_VALUES[args.kind]
    else:
        try:
            values = [float(v) for v in args.values.split(",") if v.strip()]
        except ValueError:
            raise CaseError("--values", args.values, "comma-separated numbers") from None
        if not values or not all(math.isfinite(v) and v > 0 for v in values):
            raise CaseError("--values", args.values, "one or more numbers > 0")
    if args.point not in range(1, MEASUREMENT_POINTS + 1):
        raise CaseError("--point", args.point, f"a point 1..{MEASUREMENT_POINTS}")
    if not 1 <= args.modes <= 6:
        raise CaseError("--modes", args.modes, "1..6")
    with _jobs(args, len(values)) as jobs, \
            tqdm(total=len(values), desc=f"study {args.kind}", unit="value") as bar:
        rows, warnings = run_study(case, args.kind, values, args.point, args.modes,
                                   fmu_path=args.fmu, progress=bar, jobs=jobs)
    if not rows:
        raise CaseError("--values", args.values, "no value gave a hole that fits in the beam")
    write_study(args.out, args.kind, rows, case)
    print(f"wrote {args.out / 'study.csv'}, {args.out / 'study.png'}")
    return 0


STUDY_COLUMNS = ["value", "mode", "point", "particle_mass", "a_f", "a_p", "delta_a",
                 "delta_a_per_mass"]


def write_study(out, kind, rows, case):
    from .studies import study_figure

    write_csv(out / "study.csv", STUDY_COLUMNS, [[r[c] for c in STUDY_COLUMNS] for r in rows])
    what = {"packing": "packing ratio", "density": "particle density at packing 0.9",
            "aspect": "hole D/h at constant volume, packing and particle mass"}[kind]
    study_figure(out / "study.png", kind, rows,
                 f"Study of the {what}: peak drop at P{rows[0]['point']} "
                 f"({case.particle_set}, harmonic balance)")


def _jobs(args, count: int):
    """Where the command's independent jobs run (--workers, --scheduler)."""
    from .parallel import Jobs, default_workers

    workers = default_workers(count) if args.workers is None else args.workers
    if workers < 1:
        raise CaseError("--workers", args.workers, "an integer >= 1")
    return Jobs(workers, args.scheduler)


def cmd_run(args) -> int:
    from .paper import run_paper

    case = effective_case(args)
    with _jobs(args, 15) as jobs:
        report = run_paper(case, args.out, args.fmu, quick=args.quick, jobs=jobs)
    print(f"results in {args.out}/ ; report: {report}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m beam_host",
                                     description="FE cantilever co-simulated with the "
                                     "particle-damper FMU")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("case", help="print the effective case as TOML")
    _common(p)
    p.set_defaults(func=cmd_case)
    p = sub.add_parser("modes", help="natural frequencies: bare, empty, loaded")
    _common(p)
    p.add_argument("--count", type=int, default=5, help="number of modes (5)")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("free", help="free vibration from a static tip deflection")
    _common(p)
    p.add_argument("--duration", type=float, default=2.0, help="simulated time [s] (2)")
    p.set_defaults(func=cmd_free)
    p = sub.add_parser("frf", help="stepped-sine FRF at P1..P6, empty and loaded")
    _common(p)
    p.add_argument("--excite", type=int, help="excitation point 1..6 (default: the case's)")
    p.add_argument("--fmin", type=float, default=1.0, help="first frequency [Hz] (1)")
    p.add_argument("--fmax", type=float, default=450.0, help="last frequency [Hz] (450)")
    p.add_argument("--df", type=float, default=1.0, help="frequency step [Hz] (1)")
    p.add_argument("--method", default="cosim",
                   help="cosim (stepped sine, time domain) | hb (harmonic balance)")
    p.add_argument("--dwell",
                   help="the stepped sine's start at each frequency: seeded (on its predicted "
                   "steady state, frequencies independent and run in parallel) | continue "
                   "(from the previous frequency's state, as the rig; serial). Default: seeded")
    _parallel(p)
    p.set_defaults(func=cmd_frf)
    p = sub.add_parser("study", help="parameter study (paper Figs. 11-13), harmonic balance")
    p.add_argument("kind", help="packing | density | aspect")
    _common(p)
    p.add_argument("--values", help="comma-separated values of the studied parameter")
    p.add_argument("--point", type=int, default=6, help="measurement point 1..6 (6)")
    p.add_argument("--modes", type=int, default=3, help="number of first modes (3)")
    _parallel(p)
    p.set_defaults(func=cmd_study)
    p = sub.add_parser("run", help="the paper's cases into --out with report.md")
    _common(p)
    p.add_argument("--quick", action="store_true",
                   help="shorter runs and coarser sweeps (a smoke test of the job)")
    _parallel(p)
    p.set_defaults(func=cmd_run)
    return parser


def main(argv=None) -> int:
    from damper_fmu.model import ParameterError

    from .cosim import CouplingUnstable
    from .dampers import DamperError

    from threadpoolctl import threadpool_limits

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # the matrices are small (a few hundred unknowns): one BLAS thread is
        # faster, and gives the same digits as the jobs of beam_host.parallel
        with threadpool_limits(limits=1):
            return args.func(args)
    except (CaseError, DamperError, ParameterError, FileNotFoundError) as err:
        print(f"python -m beam_host {args.command}: error: {err}", file=sys.stderr)
        return 2
    except CouplingUnstable as err:
        print(f"python -m beam_host {args.command}: error: {err}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"python -m beam_host {args.command}: interrupted; no results written",
              file=sys.stderr)
        return 130
