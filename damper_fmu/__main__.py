"""Damper tools: ``python -m damper_fmu build [--out DIR]``,
``python -m damper_fmu characterize [--fmu PATH] --out DIR`` and
``python -m damper_fmu dem --out DIR --frequencies F,... --amplitudes V,...``.

Errors end with status 2 and one line naming what is wrong.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .model import DamperParameters, ParameterError
from .interface import SWITCHES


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


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def cmd_build(args) -> int:
    from .build import BuildError, build
    from .fmu_file import default_fmu_path

    from .results import OutputError, check_output_dir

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
    from .characterize import geomspace, run
    from .fmu_file import FmuError, ensure_fmu
    from .results import OutputError, check_output_dir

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


def _numbers(flag: str):
    def parse(text: str) -> list:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: comma-separated numbers "
                                             "> 0") from None
        if not values or not all(v > 0 and v < float("inf") for v in values):
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: comma-separated numbers > 0")
        return values
    return parse


def cmd_dem(args) -> int:
    import shlex

    from tqdm import tqdm

    from .dem import DemError, DemSettings, check_grains, find_lammps
    from .dem_table import run_table
    from .results import OutputError, check_output_dir

    prefix = "python -m damper_fmu dem: error:"
    try:
        params = dict(args.parameters)
        settings = DemSettings(grain_diameter=args.grain_diameter, modulus=args.modulus,
                               cycles=args.cycles, warmup=args.warmup, mpi=args.mpi,
                               steps_per_contact=args.steps_per_contact, fill=args.fill)
        check_grains(DamperParameters(**params), settings)
        check_output_dir(args.out)
        find_lammps()
        show = args.progress or sys.stderr.isatty()
        total = len(args.frequencies) * len(args.amplitudes)
        with tqdm(total=total, desc="dem", unit="point", disable=not show) as bar:
            paths = run_table(args.out, params, args.frequencies, args.amplitudes, settings,
                              args.workers, args.scheduler, progress=bar,
                              command="python -m damper_fmu " + shlex.join(args.argv),
                              warn=lambda text: bar.write(f"warning: {text}", file=sys.stderr))
    except (ParameterError, DemError, OutputError) as err:
        print(f"{prefix} {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("python -m damper_fmu dem: interrupted; the points done are in table.csv",
              file=sys.stderr)
        return 130
    for path in paths:
        print(path)
    return 0


def _add_dem(sub) -> None:
    dm = sub.add_parser("dem", help="a describing-function table of one hole's powder by "
                        "DEM (LAMMPS)")
    dm.add_argument("--out", type=Path, required=True, help="output directory (table.csv, "
                    "dem.json, dem.png); points already in its table.csv are kept")
    dm.add_argument("--frequencies", type=_numbers("--frequencies"), required=True,
                    metavar="F[,F...]", help="frequencies [Hz]")
    dm.add_argument("--amplitudes", type=_numbers("--amplitudes"), required=True,
                    metavar="V[,V...]", help="the wall's velocity amplitudes [m/s]")
    dm.add_argument("--set", dest="parameters", type=_parameter, action="append", default=[],
                    metavar="NAME=VALUE", help="a damper parameter (FMU name), e.g. "
                    "packing_ratio=0.57")
    dm.add_argument("--grain-diameter", type=_positive, help="the simulated grains' "
                    "diameter [m] (coarse-graining; default the powder's)")
    dm.add_argument("--modulus", type=_positive, default=5e7,
                    help="Young's modulus of the contacts [Pa] (5e7; overlaps are reported)")
    dm.add_argument("--fill", choices=("mass", "height"), default="mass",
                    help="mass: the powder's mass of grains (default); height: as many "
                    "poured, those above the real powder's bed height removed, the forces "
                    "scaled by the mass removed (coarse grains that do not fit)")
    dm.add_argument("--steps-per-contact", type=_count, default=150,
                    help="time steps per Hertzian impact (150; at least 10)")
    dm.add_argument("--cycles", type=_count, default=8, help="measured cycles (8)")
    dm.add_argument("--warmup", type=int, default=4, help="cycles before measuring (4)")
    dm.add_argument("--workers", type=_count, default=1, help="local processes (1)")
    dm.add_argument("--scheduler", metavar="ADDRESS", help="a dask.distributed scheduler")
    dm.add_argument("--mpi", type=_count, default=1, help="MPI ranks per point (1)")
    dm.add_argument("--progress", action="store_true", help="a progress bar also when "
                    "stderr is not a terminal")
    dm.set_defaults(func=cmd_dem)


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
    ch.add_argument("--fmin", type=_positive, default=5.0, help="lowest frequency [Hz] (5)")
    ch.add_argument("--fmax", type=_positive, default=500.0, help="highest frequency [Hz] (500)")
    ch.add_argument("--nf", type=_count, default=7, help="number of frequencies (7)")
    ch.add_argument("--vmin", type=_positive, default=1e-4,
                    help="lowest velocity amplitude [m/s] (1e-4)")
    ch.add_argument("--vmax", type=_positive, default=1.0,
                    help="highest velocity amplitude [m/s] (1)")
    ch.add_argument("--nv", type=_count, default=25, help="number of amplitudes (25)")
    ch.add_argument("--set", dest="parameters", type=_parameter, action="append", default=[],
                    metavar="NAME=VALUE", help="an FMU parameter, e.g. packing_ratio=0.8")
    _add_dem(sub)
    args = parser.parse_args(argv)
    if args.command == "build":
        return cmd_build(args)
    if args.command == "dem":
        args.argv = list(sys.argv[1:] if argv is None else argv)
        return cmd_dem(args)
    return cmd_characterize(args, parser)


if __name__ == "__main__":
    sys.exit(main())
