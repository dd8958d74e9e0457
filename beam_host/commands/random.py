"""``random``: the RMS response to a random excitation's PSD, empty and loaded."""

from __future__ import annotations

from beam_host.errors import InputError
from beam_host.experiments.psd import Psd
from beam_host.experiments.random_response import compute_random
from beam_host.reports.random_report import write_random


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
