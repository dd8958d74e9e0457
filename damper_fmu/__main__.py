"""Damper tools: ``python -m damper_fmu build [--out DIR]``,
``python -m damper_fmu characterize [--fmu PATH] --out DIR`` and
``python -m damper_fmu dem --out DIR --frequencies F,... --amplitudes V,...`` and
``python -m damper_fmu measured --out DIR --dwells PATH [--empty PATH]``.

Errors end with status 2 and one line naming what is wrong.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import sys
from pathlib import Path

from tqdm import tqdm

from damper_fmu.packaging.build import BuildError, build
from damper_fmu.tools.cluster import ClusterUnreachable, check_scheduler
from damper_fmu.component.interface import SWITCHES
from damper_fmu.component.model import DamperParameters, ParameterError
from damper_fmu.dem import DemError, DemSettings, check_engine, check_grains
from damper_fmu.dem.table import run_table
from damper_fmu.packaging.fmu_file import FmuError, default_fmu_path, ensure_fmu
from damper_fmu.tools.results import OutputError, check_output_dir


def _parameter(text: str) -> tuple:
    name, sep, value = text.partition("=")
    if not sep or name not in DamperParameters.names():
        raise argparse.ArgumentTypeError(
            f"--set {text!r}: expected NAME=VALUE with NAME one of "
            f"{', '.join(DamperParameters.names())}")
    try:
        return name, (int(value) if name in SWITCHES else float(value))
    except ValueError:
        kind = "an integer" if name in SWITCHES else "a number"
        raise argparse.ArgumentTypeError(f"--set {text!r}: {value!r} is not {kind}")


def _positive(flag: str, unit: str = ""):
    """A finite number > 0 for ``flag`` (its unit in the message)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not 0.0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: a finite number > 0"
                                             + (f" [{unit}]" if unit else ""))
        return value
    return parse


def _count(flag: str):
    """An integer >= 1 for ``flag``."""
    return _at_least(flag, 1)


def cmd_build(args) -> int:
    out = args.out if args.out is not None else default_fmu_path().parent
    try:
        check_output_dir(out)
        path = build(out, table=args.table)
    except (BuildError, OutputError, OSError) as err:
        print(f"python -m damper_fmu build: error: {err}", file=sys.stderr)
        return 2
    print(path)
    return 0


def cmd_characterize(args, parser) -> int:
    from damper_fmu.importer.characterize import geomspace, run          # fmpy: only when characterizing

    for lo, hi, what in ((args.fmin, args.fmax, "frequency"), (args.vmin, args.vmax, "velocity")):
        if lo > hi:
            parser.error(f"{what} range: minimum {lo} is above maximum {hi}")
    params = dict(args.parameters)
    for fixed in ("amplitude_mode", "frequency_source"):
        if fixed in params:
            parser.error(f"--set {fixed}: characterize always uses envelope mode with the "
                         "frequency input (amplitude_mode=0, frequency_source=0)")
    try:
        DamperParameters(**params)
        check_output_dir(args.out)
        fmu = ensure_fmu(args.fmu)
        csv_path, png = run(fmu, args.out, geomspace(args.fmin, args.fmax, args.nf),
                            geomspace(args.vmin, args.vmax, args.nv), params)
    except (ParameterError, FmuError, OutputError) as err:
        print(f"python -m damper_fmu characterize: error: {err}", file=sys.stderr)
        return 2
    print(csv_path)
    print(png)
    return 0


def _numbers(flag: str, unit: str = ""):
    allowed = "comma-separated finite numbers > 0" + (f" [{unit}]" if unit else "")

    def parse(text: str) -> list:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: {allowed}") from None
        if not values or not all(v > 0 and v < float("inf") for v in values):
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: {allowed}")
        return values
    return parse


def cmd_dem(args) -> int:
    prefix = "python -m damper_fmu dem: error:"
    try:
        params = dict(args.parameters)
        settings = _settings(args)
        p = DamperParameters(**params)
        diameters = args.grain_diameter or [p.particle_diameter]
        for d in diameters:
            check_grains(p, DemSettings(grain_diameter=d))
        check_output_dir(args.out)
        check_engine()
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        workers = args.workers or max(1, os.cpu_count() or 1)
        show = args.progress or sys.stderr.isatty()
        # run_table sets the total: the runs its grid, sizes, pours and modulus ladder ask
        with tqdm(total=None, desc="dem", unit="run", disable=not show) as bar:
            paths = run_table(args.out, params, args.frequencies, args.amplitudes, settings,
                              diameters, args.gammas, workers, args.scheduler, progress=bar,
                              command="python -m damper_fmu " + shlex.join(args.argv),
                              warn=lambda text: bar.write(f"warning: {text}", file=sys.stderr),
                              moduli=args.modulus, anchors=args.anchor)
    except ClusterUnreachable as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 3
    except (ParameterError, DemError, OutputError) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("python -m damper_fmu dem: interrupted; the runs done are in dem.json (a "
              "rerun keeps them)", file=sys.stderr)
        return 130
    except OSError as err:
        print(f"{prefix} '{err.filename or args.out}' could not be written "
              f"({err.strerror or err}); the runs done are in dem.json (a rerun keeps "
              "them)", file=sys.stderr)
        return 3
    for path in paths:
        print(path)
    return 0


def _settings(args) -> DemSettings:
    """The DEM settings of the options; a bad one named by its flag, as typed."""
    try:
        return DemSettings(modulus=min(args.modulus), cycles=args.cycles,
                           max_cycles=args.max_cycles, warmup=args.warmup,
                           max_warmup=args.max_warmup, filling=args.filling,
                           pour_modulus=args.pour_modulus, mpi=args.mpi,
                           steps_per_contact=args.steps_per_contact, fill=args.fill,
                           rel_error=args.rel_error, pours=args.pours, gas=args.gas)
    except DemError as err:
        if err.setting is None:
            raise
        text = str(err)
        for name in DemSettings.__dataclass_fields__:
            text = re.sub(rf"(?<![\w-]){name}(?![\w-])", "--" + name.replace("_", "-"), text)
        raise DemError(text) from None


def cmd_measured(args) -> int:
    from damper_fmu.shaker.measured import MeasurementError, write_measured      # numpy, scipy, pyuff

    prefix = "python -m damper_fmu measured: error:"
    try:
        params = dict(args.parameters)
        DamperParameters(**params)
        check_output_dir(args.out)
        paths = write_measured(args.out, params, args.dwells, args.empty, args.settle,
                               command="python -m damper_fmu " + shlex.join(args.argv))
    except (ParameterError, MeasurementError, OutputError) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"{prefix} '{err.filename or args.out}' could not be written "
              f"({err.strerror or err})", file=sys.stderr)
        return 3
    for path in paths:
        print(path)
    return 0


def _add_measured(sub) -> None:
    ms = sub.add_parser("measured", help="a describing-function table from a damper "
                        "measured on a shaker (effective masses, or force and acceleration "
                        "time histories per dwell)")
    ms.add_argument("--out", type=Path, required=True, help="output directory (table.csv, "
                    "measured.json)")
    ms.add_argument("--dwells", type=Path, required=True, metavar="PATH",
                    help="the container with its powder: a CSV (or UFF 58) of effective "
                    "masses frequency,velocity_amplitude,mass_real,mass_imag, or a folder of "
                    "time histories, one file per dwell (CSV time,force,acceleration, or "
                    "UFF 58)")
    ms.add_argument("--empty", type=Path, metavar="PATH", help="the empty container, "
                    "measured the same way at the same frequencies (subtracted)")
    ms.add_argument("--settle", type=_positive("--settle", "s"), help="the settling time "
                    "skipped in each time history [s] (default: a quarter of the record)")
    ms.add_argument("--set", dest="parameters", type=_parameter, action="append", default=[],
                    metavar="NAME=VALUE", help="the hole's and powder's damper parameter (FMU "
                    "name), as for dem: the table is bound to them")
    ms.set_defaults(func=cmd_measured)


def _add_dem(sub) -> None:
    dm = sub.add_parser("dem", help="a describing-function table of one hole's powder by "
                        "DEM (LAMMPS)")
    dm.add_argument("--out", type=Path, required=True, help="output directory (table.csv, "
                    "convergence.csv, dem.json, dem.png); the runs already in its dem.json "
                    "are kept")
    dm.add_argument("--frequencies", type=_numbers("--frequencies"), required=True,
                    metavar="F[,F...]", help="frequencies [Hz]")
    grid = dm.add_mutually_exclusive_group(required=True)
    grid.add_argument("--amplitudes", type=_numbers("--amplitudes"), metavar="V[,V...]",
                      help="the wall's velocity amplitudes [m/s], the same at every frequency")
    grid.add_argument("--gammas", type=_numbers("--gammas"), metavar="G[,G...]",
                      help="the wall's acceleration amplitudes over g: each frequency its own "
                      "velocity amplitudes V = G g / (2 pi f)")
    dm.add_argument("--set", dest="parameters", type=_parameter, action="append", default=[],
                    metavar="NAME=VALUE", help="a damper parameter (FMU name), e.g. "
                    "packing_ratio=0.57")
    dm.add_argument("--grain-diameter", type=_numbers("--grain-diameter"),
                    metavar="D[,D...]", help="the simulated grains' diameter [m] "
                    "(coarse-graining; default the powder's); several: a convergence run, "
                    "extrapolated to the powder's diameter")
    dm.add_argument("--modulus", type=_numbers("--modulus", "Pa"), default=[5e9],
                    metavar="E[,E...]", help="Young's modulus of the contacts [Pa] (5e9); "
                    "several: a ladder, the coarsest size run at each and the finer sizes "
                    "at the softest that agrees with the stiffer ones (modulus_error), "
                    "where the bed's contact resonance is below 50 f")
    dm.add_argument("--pour-modulus", type=_positive("--pour-modulus", "Pa"),
                    help="the pour's contact modulus alone [Pa] (default: the softest "
                    "--modulus); softer pours take longer steps, and the bed is then "
                    "stiffened to the softest --modulus in stages of 10x")
    dm.add_argument("--anchor", action="append", default=[], metavar="FOLDER",
                    help="a finished dem --out folder of the same hole, powder and settings "
                    "at other grain sizes (e.g. the powder's own); its runs at this table's "
                    "points join their extrapolation in d/D, or, at another modulus, widen "
                    "its coarse_error to their distance (repeatable)")
    dm.add_argument("--filling", choices=("poured", "settled"), default="poured",
                    help="poured: the grains fall in with their friction (default); "
                    "settled: without it, dense as a tapped powder, then run with it")
    dm.add_argument("--fill", choices=("mass", "height"), default="mass",
                    help="mass: the powder's mass of grains (default); height: as many "
                    "poured, those above the real powder's bed height removed, the forces "
                    "scaled by the mass removed (coarse grains that do not fit)")
    dm.add_argument("--steps-per-contact", type=_at_least("--steps-per-contact", 10), help="time steps per "
                    "Hertzian impact (default: the fewest that keep a wall impact's "
                    "restitution within 2 %%)")
    dm.add_argument("--cycles", type=_at_least("--cycles", 2), default=8,
                    help="the fewest measured cycles (8)")
    dm.add_argument("--max-cycles", type=_at_least("--max-cycles", 2), default=48,
                    help="the most measured cycles, if the error asked is not reached (48)")
    dm.add_argument("--rel-error", type=_fraction("--rel-error"), default=0.02,
                    help="stop a point when its batch-means error is below this fraction of "
                    "|c| (0.02)")
    dm.add_argument("--pours", type=_count("--pours"), default=1,
                    help="independent pours per point: "
                    "std_error includes their spread (1)")
    dm.add_argument("--gas", type=int, choices=(0, 1), help="the gas's porous piston on the "
                    "grains (default: as gas_drag)")
    dm.add_argument("--warmup", type=_at_least("--warmup", 0), default=3,
                    help="cycles before measuring (3)")
    dm.add_argument("--max-warmup", type=_at_least("--max-warmup", 0), default=40,
                    help="a point not steady is warmed up longer, to at most this many "
                    "cycles, then flagged (40)")
    dm.add_argument("--workers", type=_count("--workers"),
                    help="local processes (default: one per core)")
    dm.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler")
    dm.add_argument("--mpi", type=_count("--mpi"), default=1,
                    help="MPI ranks per LAMMPS run (1)")
    dm.add_argument("--progress", action="store_true", help="a progress bar also when "
                    "stderr is not a terminal")
    dm.set_defaults(func=cmd_dem)


def _at_least(flag: str, low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low:
            raise argparse.ArgumentTypeError(f"{flag} = {text}: an integer >= {low}")
        return value
    return parse


def _fraction(flag: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not 0.0 < value < 1.0:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: a number between 0 and 1")
        return value
    return parse


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, status 2."""

    def error(self, message):
        if message.startswith("argument ") and ": --" in message:
            message = message.split(": ", 1)[1]          # our own "--flag ...: ..." text
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv=None) -> int:
    parser = _Parser(prog="python -m damper_fmu")
    sub = parser.add_subparsers(dest="command", required=True)
    bd = sub.add_parser("build", help="build the FMU and print its path")
    bd.add_argument("--out", type=Path, help="directory for ParticleDamper.fmu (default: "
                    "dist/ in a checkout, else the per-user cache)")
    bd.add_argument("--table", type=Path, metavar="CSV", help="embed a describing-function "
                    "table (python -m damper_fmu dem's table.csv, or a measured one) for "
                    "bed_model = 2")
    ch = sub.add_parser("characterize", help="drive the FMU over a V x f grid")
    ch.add_argument("--fmu", type=Path, help="the FMU (default: the built one, built on "
                    "first use)")
    ch.add_argument("--out", type=Path, required=True, help="output directory")
    ch.add_argument("--fmin", type=_positive("--fmin", "Hz"), default=5.0,
                    help="lowest frequency [Hz] (5)")
    ch.add_argument("--fmax", type=_positive("--fmax", "Hz"), default=500.0,
                    help="highest frequency [Hz] (500)")
    ch.add_argument("--nf", type=_count("--nf"), default=7, help="number of frequencies (7)")
    ch.add_argument("--vmin", type=_positive("--vmin", "m/s"), default=1e-4,
                    help="lowest velocity amplitude [m/s] (1e-4)")
    ch.add_argument("--vmax", type=_positive("--vmax", "m/s"), default=1.0,
                    help="highest velocity amplitude [m/s] (1)")
    ch.add_argument("--nv", type=_count("--nv"), default=25, help="number of amplitudes (25)")
    ch.add_argument("--set", dest="parameters", type=_parameter, action="append", default=[],
                    metavar="NAME=VALUE", help="an FMU parameter, e.g. packing_ratio=0.8")
    _add_dem(sub)
    _add_measured(sub)
    args = parser.parse_args(argv)
    if args.command == "build":
        return cmd_build(args)
    if args.command in ("dem", "measured"):
        args.argv = list(sys.argv[1:] if argv is None else argv)
        return cmd_dem(args) if args.command == "dem" else cmd_measured(args)
    return cmd_characterize(args, parser)


if __name__ == "__main__":
    sys.exit(main())
