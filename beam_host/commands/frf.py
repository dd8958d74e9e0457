"""``frf``: the FRF at the measurement points, empty and loaded, by either method."""

from __future__ import annotations

from beam_host.errors import InputError
from beam_host.experiments.frf import check_frf, compute_frf, sweep_frequencies
from beam_host.reports.frf_report import write_frf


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
    """An imported matrix model is reduced for frequencies up to its [structure] fmax."""
    if case.imported and case.structure.kind == "matrices" and fmax > case.structure.fmax:
        raise InputError("--fmax", fmax, f"<= structure.fmax = {case.structure.fmax:g} Hz, "
                         "the frequency the imported matrices were reduced for (raise fmax "
                         "in the case file)")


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
