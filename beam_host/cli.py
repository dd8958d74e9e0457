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

from .case import MEASUREMENT_POINTS, CaseError, case_to_toml, load_case

POINTS = [f"P{i}" for i in range(1, MEASUREMENT_POINTS + 1)]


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


def cmd_free(args) -> int:
    from .beam import build_beam, natural_frequencies
    from .experiments import TIP_DEFLECTION, decay_fit, free_vibration, loaded_first_frequency
    from .plots import free_vibration_figure

    case = effective_case(args)
    if not (math.isfinite(args.duration) and 0 < args.duration <= 100):
        raise CaseError("--duration", args.duration, "0 < duration <= 100 [s]")
    empty = free_vibration(case, False, args.duration)
    loaded = free_vibration(case, True, args.duration, fmu_path=args.fmu)
    f_empty = float(natural_frequencies(build_beam(case, "empty"), 1)[0][0])
    f_loaded = loaded_first_frequency(case, loaded.particle_masses)
    f1e, ze = decay_fit(empty.time, empty.acceleration[:, 5], f_empty)
    f1l, zl = decay_fit(loaded.time, loaded.acceleration[:, 5], f_loaded)
    out = args.out
    header = ["time"] + POINTS
    write_csv(out / "free_empty.csv", header, np.column_stack([empty.time, empty.acceleration]))
    write_csv(out / "free.csv", header, np.column_stack([loaded.time, loaded.acceleration]))
    free_vibration_figure(out / "free.png", empty, loaded,
                          f"Free vibration from {1000 * TIP_DEFLECTION:g} mm tip deflection "
                          f"({_describe(case)})")
    write_json(out / "summary.json", {
        "f1_empty": f1e, "f1_loaded": f1l, "zeta_empty": ze, "zeta_loaded": zl,
        "f1_modes_empty": f_empty, "f1_modes_loaded": f_loaded,
        "particle_mass": float(np.sum(loaded.particle_masses)),
        "energy": {"initial": loaded.initial_energy, "final": loaded.final_energy,
                   "structural_dissipation": loaded.structural_dissipation,
                   "damper_dissipation": float(np.sum(loaded.damper_energy))},
        "case": _describe(case),
    })
    print(f"f1 empty {f1e:.4f} Hz, zeta {ze:.5f}; loaded {f1l:.4f} Hz, zeta {zl:.5f}")
    print(f"wrote {out / 'free.csv'}, {out / 'free_empty.csv'}, {out / 'free.png'}, "
          f"{out / 'summary.json'}")
    return 0


def sweep_frequencies(fmin: float, fmax: float, df: float) -> np.ndarray:
    for name, value in (("--fmin", fmin), ("--fmax", fmax), ("--df", df)):
        if not (math.isfinite(value) and value > 0):
            raise CaseError(name, value, "> 0 [Hz]")
    if fmax < fmin:
        raise CaseError("--fmax", fmax, f">= --fmin = {fmin}")
    n = int(math.floor((fmax - fmin) / df + 1e-9)) + 1
    return fmin + df * np.arange(n)


def cmd_frf(args) -> int:
    from tqdm import tqdm

    from .beam import build_beam, natural_frequencies
    from .experiments import resonance_peaks, stepped_sine
    from .plots import frf_figure

    case = effective_case(args)
    if args.excite is not None:
        if args.excite not in range(1, MEASUREMENT_POINTS + 1):
            raise CaseError("--excite", args.excite, f"a point 1..{MEASUREMENT_POINTS}")
        case = case.with_options(excite_point=args.excite)
    if args.method != "cosim":
        raise CaseError("--method", args.method,
                        "only cosim is available in this version (hb: not yet implemented)")
    freqs = sweep_frequencies(args.fmin, args.fmax, args.df)
    with tqdm(total=2 * len(freqs), desc="stepped sine", unit="freq") as bar:
        empty = stepped_sine(case, False, freqs, progress=bar)
        loaded = stepped_sine(case, True, freqs, fmu_path=args.fmu, progress=bar)
    masses = _masses(case, args.fmu)
    f_empty = natural_frequencies(build_beam(case, "empty"), 12)[0]
    f_loaded = natural_frequencies(build_beam(case, "loaded", masses), 12)[0]
    mag_e, mag_l = np.abs(empty.H), np.abs(loaded.H)
    peaks = resonance_peaks(freqs, mag_e, mag_l, f_empty, f_loaded, float(masses.sum()))
    out = args.out
    header = ["frequency"] + [f"empty_{p}" for p in POINTS] + [f"loaded_{p}" for p in POINTS]
    write_csv(out / "frf.csv", header, np.column_stack([freqs, mag_e, mag_l]))
    frf_figure(out / "frf.png", freqs, mag_e, mag_l,
               f"Inertance, excitation at P{case.excite_point}, stepped sine ({_describe(case)})")
    write_json(out / "summary.json", {
        "method": "cosim", "particle_mass": float(masses.sum()),
        "excite": case.excite_point, "peaks": peaks,
        "unsettled_empty": empty.unsettled, "unsettled_loaded": loaded.unsettled,
        "case": _describe(case),
    })
    if empty.unsettled or loaded.unsettled:
        print(f"warning: {len(empty.unsettled) + len(loaded.unsettled)} frequencies did not "
              "settle within the dwell limit (listed in summary.json)", file=sys.stderr)
    print(f"wrote {out / 'frf.csv'}, {out / 'frf.png'}, {out / 'summary.json'}")
    return 0


def _masses(case, fmu_path):
    from .experiments import particle_masses

    return particle_masses(case, case.backend, fmu_path)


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
    p.add_argument("--method", default="cosim", help="cosim (time domain)")
    p.set_defaults(func=cmd_frf)
    return parser


def main(argv=None) -> int:
    from damper_fmu.model import ParameterError

    from .cosim import CouplingUnstable
    from .dampers import DamperError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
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
