"""``frf``: the FRF at the measurement points, empty and loaded, by either method."""

from __future__ import annotations

from beam_host.errors import InputError
from beam_host.experiments.frf import check_frf, compute_frf, sweep_frequencies
from beam_host.reports.frf_report import write_frf
from beam_host.commands.command import Command, POSITIVE_HZ as _POSITIVE_HZ
from beam_host.commands.options import choice as _choice, number as _number, point as _point
from beam_host.experiments.frf import DWELLS, METHODS


def excitation(case, excite):
    """The case excited at ``excite`` (a point's number or name, a location name)."""
    if excite is None:
        return case
    if not case.imported:
        excite = case.point_index(excite, "excite")
    elif excite not in case.structure.location_names:
        excite = case.point_names[case.point_index(excite, "excite") - 1]
    return case.with_options(excite_point=excite)


def check_fmax(case, fmax: float) -> None:
    """An imported matrix model is reduced for frequencies up to its [structure] fmax.

    Parameters
    ----------
    fmax : float
        --fmax [Hz].
    """
    if case.imported and case.structure.kind == "matrices" and fmax > case.structure.fmax:
        raise InputError("--fmax", fmax, f"<= structure.fmax = {case.structure.fmax:g} Hz, "
                         "the frequency the imported matrices were reduced for (raise fmax "
                         "in the case file)")


def add(p) -> None:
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


COMMAND = Command("frf", "FRF at the measurement points, empty and loaded", add, writes=True,
    jobs=lambda a: 6 if a.method == "cosim" else 0)


def run(args, runtime) -> int:
    case = excitation(args.case_, args.excite)
    check_fmax(case, args.fmax)
    if args.fmax < args.fmin:
        raise InputError("--fmax", args.fmax, f">= --fmin = {args.fmin}")
    check_frf(args.method, args.dwell, runtime)         # before any work and any bar
    freqs = sweep_frequencies(args.fmin, args.fmax, args.df)
    desc = "stepped sine" if args.method == "cosim" else "harmonic balance"
    with runtime.bar(total=2 * len(freqs), desc=desc, unit="freq") as bar:
        result = compute_frf(case, freqs, args.method, runtime, args.dwell, progress=bar)
    print("wrote " + ", ".join(map(str, write_frf(args.out, result))))
    return 0
