"""Speed measurements, side by side, one run each: ``python benchmarks/run.py``.

(a) the same forced run with the ``fmu`` and the ``inprocess`` backend (the
    cost of the FMU layer);
(b) stepped-sine co-simulation (the rig's dwell and the seeded one) vs
    harmonic balance on the same sweep: time and tip-peak difference;
(c) how wall time grows with the number of holes, of steps and of
    elements, with the fitted exponent of each (log-log slope);
(d) the full stepped-sine FRF, 1-450 Hz at 1 Hz, P1..P6, empty and loaded,
    through the FMU, serially and with its pieces on a process pool;
(e) the portable FMU (the trampoline that finds Python and forwards every
    fmi2 call) against pythonfmu's plain binary, the FMU as it was before:
    the same forced run, per step;
(f) the bouncing bed (bed_model = 1): the cost of a step, through the FMU and
    in process, resting (Gamma < 1) and impacting, against the paper's model;
    its harmonic-balance FRF 1-450 Hz against the paper's model's;
(g) calibration through the FMU: two knobs (I_2D, kappa) fitted to two force
    levels x 40 frequencies around modes 1 and 2 at P4 and P6 (synthetic data
    with 2 % noise); wall time, model evaluations, and the time of one
    evaluation;
(h) an imported structure at the scale of a real part: a simply supported
    plate 1.2 m x 0.8 m x 20 mm as finite-difference matrices (20 000 DOFs,
    200 x 100 nodes) with 50 holes: reading and reducing it, harmonic balance
    1-450 Hz at 1 Hz through the FMU against the built-in beam's sweep in the
    same run, a co-simulation step with 50 FMU instances split into structure
    and FMU work, peak memory (in a subprocess), and how the costs grow with
    DOFs (5 000 to 40 000) and holes (10 to 50), as fitted exponents.

``--only a,c`` runs a subset. Prints a Markdown table (``--write FILE`` also
writes it). These are measurements, not tests: nothing here asserts a time.
Like the CLI, it runs with one BLAS thread.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # measure this checkout

from beam_host.case import Hole, default_case                  # noqa: E402
from beam_host.solvers.cosim import Master                             # noqa: E402
from beam_host.dampers import hole_parameters, open_bank       # noqa: E402
from beam_host.experiments.frf import compute_frf, sweep_frequencies       # noqa: E402
from beam_host.solvers.harmonic import DampingCurve, harmonic_balance  # noqa: E402
from beam_host.runtime import Runtime                          # noqa: E402
from beam_host.experiments.stepped import Protocol, stepped_sine           # noqa: E402
from beam_host.structures.structure import assemble                       # noqa: E402
from damper_fmu.packaging.fmu_file import ensure_fmu                     # noqa: E402


def forced_run(case, backend, duration, h=1e-4, f=30.0, fmu=None) -> float:
    """Wall time [s] of a forced run of ``duration`` [s] with the dampers of ``case``."""
    with open_bank(backend, hole_parameters(case), f, fmu) as bank:
        s = assemble(case, "loaded", bank.particle_masses)
        master = Master(s, bank, "implicit", rho_inf=case.rho_inf)
        start = time.perf_counter()
        master.advance(int(round(duration / h)), h, s.force_vector(6), 1.0, f)
        return time.perf_counter() - start


def with_holes(case, n):
    xs = np.linspace(0.90, 0.98, n) if n > 1 else [0.98]
    return dataclasses.replace(case, holes=tuple(Hole(float(x), 0.008, 0.012) for x in xs))


def with_elements(case, n):
    return dataclasses.replace(case, beam=dataclasses.replace(case.beam, elements=n))


def slope(xs, ts) -> float:
    return float(np.polyfit(np.log(xs), np.log(ts), 1)[0])


def fmu_layer(case, fmu, dur) -> list:
    """(a) three interleaved pairs (this shared machine is noisy); the ratio of the
    fastest of each, and the spread of the pairs'."""
    pairs = [(forced_run(case, "inprocess", dur), forced_run(case, "fmu", dur, fmu=fmu))
             for _ in range(3)]
    t_in, t_fmu = min(p[0] for p in pairs), min(p[1] for p in pairs)
    ratios = sorted(b / a for a, b in pairs)
    steps = int(round(dur / 1e-4))
    return [(f"(a) forced run, 4 holes, {steps} steps: fmu / inprocess (fastest of 3)",
             f"{t_fmu:.2f} s / {t_in:.2f} s",
             f"{t_fmu / t_in:.2f}× (pairs {ratios[0]:.2f}–{ratios[-1]:.2f}×)"),
            ("(a) per step: fmu / inprocess",
             f"{1e6 * t_fmu / steps:.0f} µs / {1e6 * t_in / steps:.0f} µs", "")]


def _timed(fn, *args, **kwargs):
    start = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - start


def time_vs_frequency_domain(case, fmu, quick) -> list:
    """(b) the same sweep three ways, and the full harmonic-balance FRF."""
    freqs = np.arange(9.0, 15.01, 1.0 if quick else 0.5)
    with Runtime(fmu) as runtime:
        td, t_td = _timed(stepped_sine, case, "loaded", freqs, Protocol("continue"),
                          runtime=runtime)
    with Runtime(fmu) as runtime:
        seeded, t_seeded = _timed(stepped_sine, case, "loaded", freqs, Protocol("seeded"),
                                  runtime=runtime)
    start = time.perf_counter()
    with DampingCurve.open("fmu", hole_parameters(case), fmu) as curve:
        hb = harmonic_balance(assemble(case, "loaded", curve.particle_masses), freqs, 6,
                              curve=curve)
    t_hb = time.perf_counter() - start
    tip_hb = np.max(np.abs(hb.H[:, 5]))
    what = f"(b) loaded FRF {freqs[0]:g}–{freqs[-1]:g} Hz, {len(freqs)} frequencies, FMU"
    full = np.arange(1.0, 451.0, 1.0)
    t_full = [_timed(compute_frf, case, full, "hb", fmu)[1] for _ in range(3)]
    t_sweep = [_timed(_hb_sweep_only, case, full, fmu)[1] for _ in range(3)]
    return [(f"{what}: cosim continue / cosim seeded / hb",
             f"{t_td:.1f} s / {t_seeded:.1f} s / {t_hb:.3f} s",
             f"{t_td / t_seeded:.1f}× / {t_seeded / t_hb:.0f}×"),
            ("(b) tip peak vs hb: cosim continue, cosim seeded",
             f"{100 * abs(np.max(np.abs(td.H[:, 5])) / tip_hb - 1):.3f} %, "
             f"{100 * abs(np.max(np.abs(seeded.H[:, 5])) / tip_hb - 1):.3f} %", ""),
            ("(b) periods co-simulated: continue / seeded",
             f"{td.periods.sum()} / {seeded.periods.sum()}", ""),
            ("(b) hb, 1–450 Hz at 1 Hz, P1…P6, empty + loaded, FMU (fastest of 3): the "
             "command (refined peaks) / the sweep alone",
             f"{min(t_full):.2f} s / {min(t_sweep):.2f} s",
             f"slowest {max(t_full):.2f} s / {max(t_sweep):.2f} s")]


def _hb_sweep_only(case, freqs, fmu):
    """The two harmonic-balance sweeps of ``frf --method hb``, without its peak
    refinement and files."""
    with DampingCurve.open("fmu", hole_parameters(case), fmu) as curve:
        harmonic_balance(assemble(case, "empty"), freqs, case.excite_point,
                         case.force_amplitude)
        harmonic_balance(assemble(case, "loaded", curve.rigid_masses), freqs,
                         case.excite_point, case.force_amplitude, curve)


def scaling(case, fmu, dur) -> list:
    """(c) wall time against holes, steps and elements, with fitted exponents."""
    rows = []
    holes = [1, 2, 4, 8]
    for backend in ("inprocess", "fmu"):
        t = [forced_run(with_holes(case, n), backend, dur / 2, fmu=fmu) for n in holes]
        rows.append((f"(c) holes 1, 2, 4, 8 ({backend})", ", ".join(f"{x:.2f}" for x in t)
                     + " s", f"exponent {slope(holes, t):.2f}"))
    durations = [dur / 4, dur / 2, dur]
    t = [forced_run(case, "fmu", d, fmu=fmu) for d in durations]
    n_steps = [int(round(d / 1e-4)) for d in durations]
    rows.append((f"(c) steps {', '.join(map(str, n_steps))} (fmu)",
                 ", ".join(f"{x:.2f}" for x in t) + " s", f"exponent {slope(n_steps, t):.2f}"))
    elements = [20, 40, 80, 160]
    t = [forced_run(with_elements(case, n), "inprocess", dur / 2) for n in elements]
    rows.append(("(c) elements 20, 40, 80, 160 (inprocess)",
                 ", ".join(f"{x:.2f}" for x in t) + " s", f"exponent {slope(elements, t):.2f}"))
    return rows


def full_stepped_sine(case, fmu, quick) -> list:
    """(d) the full stepped-sine FRF (seeded), serially and over the local pool."""
    sweep = sweep_frequencies(1.0, 450.0, 10.0 if quick else 1.0)
    times = {}
    for workers in (1, os.cpu_count() or 1):
        with Runtime(fmu, workers) as runtime:
            times[workers] = _timed(compute_frf, case, sweep, "cosim", runtime)[1]
    label = (f"(d) stepped sine 1–450 Hz at {sweep[1] - sweep[0]:g} Hz, P1…P6, "
             "empty + loaded, FMU")
    return [(f"{label}: 1 / {max(times)} processes",
             " / ".join(f"{t:.1f} s" for t in times.values()),
             f"{times[1] / times[max(times)]:.2f}× speed-up")]


def portable_vs_plain(case, dur) -> list:
    """(e) three interleaved pairs, trampoline FMU vs plain pythonfmu FMU."""
    import tempfile

    from damper_fmu.packaging.build import build

    with tempfile.TemporaryDirectory() as tmp:
        portable = build(Path(tmp) / "portable")
        plain = build(Path(tmp) / "plain", portable=False)
        forced_run(case, "fmu", 0.01, fmu=portable)
        forced_run(case, "fmu", 0.01, fmu=plain)
        pairs = [(forced_run(case, "fmu", dur, fmu=plain),
                  forced_run(case, "fmu", dur, fmu=portable)) for _ in range(3)]
    t_plain, t_port = min(p[0] for p in pairs), min(p[1] for p in pairs)
    ratios = sorted(b / a for a, b in pairs)
    steps = int(round(dur / 1e-4))
    return [(f"(e) forced run, 4 holes, {steps} steps: portable FMU / plain pythonfmu FMU "
             "(fastest of 3)", f"{1e6 * t_port / steps:.0f} µs / {1e6 * t_plain / steps:.0f} "
             "µs per step", f"{t_port / t_plain:.3f}× (pairs {ratios[0]:.3f}–{ratios[-1]:.3f}×)")]


def bed_model(case, fmu, dur) -> list:
    """(f) per-step cost of the bed (resting at 0.05 N and 30 Hz; impacting at 1 N
    and 11.8 Hz) and its harmonic-balance sweep, each beside the paper's model."""
    bed = case.with_options(bed_model=1)
    steps = int(round(dur / 1e-4))
    rows = []
    for what, amplitude, f in (("resting, 0.05 N at 30 Hz", 0.05, 30.0),
                               ("impacting, 1 N at 11.8 Hz", 1.0, 11.8)):
        times = {}
        for name, c in (("paper", case), ("bed", bed)):
            for backend in ("fmu", "inprocess"):
                with open_bank(backend, hole_parameters(c), f, fmu) as bank:
                    s = assemble(c, "loaded", bank.rigid_masses)
                    master = Master(s, bank, "implicit", rho_inf=c.rho_inf)
                    times[(name, backend)] = _timed(master.advance, steps, 1e-4,
                                                    s.force_vector(6), amplitude, f)[1]
        rows.append((f"(f) step, 4 holes, {what}: bed / paper's model, fmu",
                     f"{1e6 * times[('bed', 'fmu')] / steps:.0f} µs / "
                     f"{1e6 * times[('paper', 'fmu')] / steps:.0f} µs",
                     f"{times[('bed', 'fmu')] / times[('paper', 'fmu')]:.2f}×"))
        rows.append((f"(f) step, 4 holes, {what}: bed / paper's model, inprocess",
                     f"{1e6 * times[('bed', 'inprocess')] / steps:.0f} µs / "
                     f"{1e6 * times[('paper', 'inprocess')] / steps:.0f} µs",
                     f"{times[('bed', 'inprocess')] / times[('paper', 'inprocess')]:.2f}×"))
    full = np.arange(1.0, 451.0, 1.0)
    t_paper = _timed(compute_frf, case, full, "hb", fmu)[1]
    res, t_bed = _timed(compute_frf, bed, full, "hb", fmu)
    rows.append(("(f) hb FRF 1–450 Hz at 1 Hz, P1…P6, empty + loaded, refined peaks: bed / "
                 "paper's model", f"{t_bed:.1f} s / {t_paper:.1f} s",
                 f"{t_bed / t_paper:.1f}× ({len(res.notes['unconverged'])} unconverged)"))
    return rows


def calibration(case, fmu) -> list:
    """(g) a two-knob fit through the FMU: total time, evaluations, one evaluation."""
    from beam_host.experiments.calibration import COARSE_FREQUENCIES, Level, Measurement, calibrate, forward

    freqs = np.concatenate([np.linspace(11.3, 12.3, 20), np.linspace(73.5, 75.0, 20)])
    truth = case.with_options(strain_rate_invariant=30.0, damping_scale=0.15)
    levels = [Level(F, np.arange(len(freqs)) + 2, freqs, {}) for F in (0.2, 2.0)]
    data = Measurement("synthetic", ("P4", "P6"), levels)
    with DampingCurve.open("fmu", hole_parameters(truth), fmu) as curve:
        model, t_one = _timed(forward, truth, data, curve)
    rng = np.random.default_rng(1)
    for lv, mod in zip(levels, model):
        lv.magnitude = {p: mod[p] * (1 + 0.02 * rng.standard_normal(len(freqs)))
                        for p in data.points}
    with Runtime(fmu) as runtime:
        cal, t_fit = _timed(calibrate, case, data, runtime=runtime)
    fitted = ", ".join(f"{n} {v:.4g} (true {getattr(truth.damper, n):g}, ±{100 * r:.1f} %)"
                       for n, (v, r) in cal.fitted.items())
    return [("(g) calibrate, 2 knobs, 2 levels × 40 frequencies, P4 + P6, fmu: "
             f"total / one model evaluation ({fitted})",
             f"{t_fit:.1f} s / {t_one:.2f} s",
             f"{cal.evaluations} evaluations (the coarse ones on {COARSE_FREQUENCIES} frequencies "
             "a level)")]


def _plate_case(folder, nx, ny, holes):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import plate

    from beam_host.case import load_case
    return load_case(plate.write_matrices_case(folder, nx, ny, holes))


def _plate_costs(folder, nx, ny, holes, fmu, steps=200) -> dict:
    """Reduction, harmonic-balance sweep and per-step costs of one plate [s]."""
    from beam_host.structures import imported

    imported.modal_model.cache_clear()
    case, t_read = _timed(_plate_case, folder, nx, ny, holes)
    empty, t_reduce = _timed(assemble, case, "empty")
    full = np.arange(1.0, 451.0, 1.0)
    with Runtime(fmu) as runtime:
        _, t_hb = _timed(compute_frf, case, full, "hb", runtime, refine=False)
    with open_bank("fmu", hole_parameters(case), 110.0, fmu) as bank:
        s = assemble(case, "loaded", bank.rigid_masses)
        master = Master(s, bank, "implicit", rho_inf=case.rho_inf)
        spent = [0.0]
        step = bank.step

        def timed_step(*args, **kw):
            t0 = time.perf_counter()
            try:
                return step(*args, **kw)
            finally:
                spent[0] += time.perf_counter() - t0

        bank.step = timed_step
        _, t_steps = _timed(master.advance, steps, 1e-4, s.force_vector(case.excite_point),
                            20.0, 110.0)
    return {"read": t_read, "reduce": t_reduce, "hb": t_hb, "step": t_steps / steps,
            "fmu": spent[0] / steps, "reduced": empty.ndof}


_MEMORY = """
import resource, sys, tempfile
sys.path.insert(0, {root!r} + "/benchmarks")
from run import _plate_costs
from damper_fmu.packaging.fmu_file import ensure_fmu
with tempfile.TemporaryDirectory() as tmp:
    _plate_costs(tmp, 200, 100, 50, ensure_fmu(None), steps=20)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def scale(case, fmu, quick) -> list:
    """(h) the 20 000-DOF plate with 50 holes, and how costs grow."""
    import subprocess
    import tempfile

    full = np.arange(1.0, 451.0, 1.0)
    t_beam = _timed(compute_frf, case, full, "hb", fmu, refine=False)[1]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        big = _plate_costs(Path(tmp) / "big", 200, 100, 50, fmu)
        rows += [
            ("(h) plate 20 000 DOFs, 50 holes: read + check the files / reduce "
             f"(to {big['reduced']} DOFs)", f"{big['read']:.2f} s / {big['reduce']:.1f} s", ""),
            ("(h) hb FRF 1–450 Hz at 1 Hz, empty + loaded, fmu: plate (50 holes) / built-in "
             "beam (4 holes)", f"{big['hb']:.1f} s / {t_beam:.1f} s",
             f"{big['hb'] / t_beam:.1f}×"),
            ("(h) co-simulation step, 50 FMU instances: total / FMU work / structure",
             f"{1e6 * big['step']:.0f} µs / {1e6 * big['fmu']:.0f} µs / "
             f"{1e6 * (big['step'] - big['fmu']):.0f} µs",
             f"FMU {100 * big['fmu'] / big['step']:.0f} %")]
        dofs = [(50, 100), (100, 100), (200, 100)] + ([] if quick else [(200, 200)])
        per_dof = [_plate_costs(Path(tmp) / f"d{nx}x{ny}", nx, ny, 50, fmu, steps=50)
                   for nx, ny in dofs]
        n = [nx * ny for nx, ny in dofs]
        rows.append(("(h) growth with DOFs (" + ", ".join(f"{k:,}" for k in n) + "), 50 holes: "
                     "reduce / hb sweep / step",
                     " / ".join(f"{c['reduce']:.1f}" for c in per_dof) + " s (reduce)",
                     f"exponents {slope(n, [c['reduce'] for c in per_dof]):.2f} / "
                     f"{slope(n, [c['hb'] for c in per_dof]):.2f} / "
                     f"{slope(n, [c['step'] for c in per_dof]):.2f}"))
        holes = [10, 25, 50]
        per_hole = [_plate_costs(Path(tmp) / f"h{k}", 100, 100, k, fmu, steps=50)
                    for k in holes]
        rows.append(("(h) growth with holes (10, 25, 50), 10 000 DOFs: hb sweep / step / "
                     "its FMU work", " / ".join(f"{c['hb']:.1f}" for c in per_hole)
                     + " s (hb)",
                     f"exponents {slope(holes, [c['hb'] for c in per_hole]):.2f} / "
                     f"{slope(holes, [c['step'] for c in per_hole]):.2f} / "
                     f"{slope(holes, [c['fmu'] for c in per_hole]):.2f}"))
    root = str(Path(__file__).resolve().parents[1])
    done = subprocess.run([sys.executable, "-c", _MEMORY.format(root=root)],
                          capture_output=True, text=True)
    peak = f"{int(done.stdout.split()[-1]) / 1024:.0f} MB" if done.returncode == 0 else \
        "failed: " + done.stderr[-200:]
    rows.append(("(h) peak memory of a process that reads, reduces, sweeps and steps the "
                 "20 000-DOF plate with 50 FMU instances", peak, "limit 1 GB"))
    return rows


SECTIONS = {"a": lambda c, f, q, d: fmu_layer(c, f, d),
            "b": lambda c, f, q, d: time_vs_frequency_domain(c, f, q),
            "c": lambda c, f, q, d: scaling(c, f, d),
            "d": lambda c, f, q, d: full_stepped_sine(c, f, q),
            "e": lambda c, f, q, d: portable_vs_plain(c, d),
            "f": lambda c, f, q, d: bed_model(c, f, d),
            "g": lambda c, f, q, d: calibration(c, f),
            "h": lambda c, f, q, d: scale(c, f, q)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="also write the table to this file")
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    parser.add_argument("--only", default=",".join(SECTIONS),
                        help=f"comma-separated sections out of {', '.join(SECTIONS)}")
    args = parser.parse_args(argv)
    chosen = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        parser.error(f"--only: unknown section(s) {', '.join(unknown)}")
    fmu = ensure_fmu(None)
    case = default_case()
    dur = 0.1 if args.quick else 0.5
    # warm-up, not timed: lazy imports, first factorisations, FMU extraction
    forced_run(case, "inprocess", 0.01)
    forced_run(case, "fmu", 0.01, fmu=fmu)
    rows = [row for s in chosen for row in SECTIONS[s](case, fmu, args.quick, dur)]
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, Python "
               f"{platform.python_version()}, numpy {np.__version__}")
    lines = [f"Machine: {machine}.", "", "| measurement | wall time | ratio / exponent |",
             "|---|---|---|"] + [f"| {a} | {b} | {c} |" for a, b, c in rows]
    table = "\n".join(lines)
    print(table)
    if args.write:
        args.write.write_text(table + "\n")
    return 0


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):      # as the CLI runs
        sys.exit(main())
