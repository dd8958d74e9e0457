"""``random``: the RMS response to a random excitation's PSD, empty and loaded."""

from __future__ import annotations

from pathlib import Path

from beam_host.errors import InputError
from beam_host.random_vibration.psd import Psd
from beam_host.random_vibration.response import compute_random
from beam_host.reports.random_report import write_random
from beam_host.commands.command import Command
from beam_host.commands.options import band as _band, choice as _choice, number as _number
from beam_host.random_vibration.response import DEFAULT_SEEDS, RANDOM_INPUTS, RANDOM_METHODS


def add(p) -> None:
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


COMMAND = Command("random", "the RMS response to a random excitation's PSD, empty and loaded "
    "(time-domain realisations or statistical linearisation)", add,
    writes=True,
    jobs=lambda a: 2 * (a.seeds or DEFAULT_SEEDS) if a.method == "time" else 0)


def run(args, runtime) -> int:
    if args.band is not None:
        if args.level is None:
            raise InputError("--band", ",".join(f"{f:g}" for f in args.band),
                             "needs --level S, the flat band's level > 0 [N²/Hz, or "
                             "(m/s²)²/Hz with --input base]")
        psd = Psd.flat(args.band[0], args.band[1], args.level)
    else:
        if args.level is not None:
            raise InputError("--level", args.level, "only with --band (a --psd file has its "
                             "own levels)")
        psd = Psd.read(args.psd)
    result = compute_random(args.case_, psd, args.method, args.input, args.seeds, args.duration,
                            runtime)
    for name, e, l_, db in zip(result.point_names, result.rms_empty, result.rms_loaded,
                               result.reduction_db):
        print(f"{name}: RMS {e:.4g} -> {l_:.4g} m/s² ({db:.2f} dB)")
    print("wrote " + ", ".join(map(str, write_random(args.out, result))))
    return 0
