"""``python -m beam_host run``: the paper's cases, figures, tables and report.md.

Free vibration (Fig. 3), FRFs at P6/P4/P5 for the paper's packing ratios
(Figs. 6-8), excitation at P5 (Fig. 9), the steel set (Fig. 10), a
time-domain co-simulation check of the frequency-domain FRF, and the three
parameter studies (Figs. 11-13). Every result is written atomically into its
own folder; report.md is written last, so a run that was interrupted has no
report (and an old report is removed when a run starts).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from damper_fmu.model import DamperParameters, RANDOM_CLOSE_PACKING, evaluate
from damper_fmu.results import atomic_path, save_figure, write_csv, write_json

from .case import Case
from .cosim import assemble
from .frf import compute_frf, describe, sweep_frequencies, write_frf
from .harmonic import DampingCurve, harmonic_balance
from .studies import DEFAULT_VALUES, run_study

FREE_PACKINGS = (0.40, 0.80)
FRF_PACKINGS = (0.35, 0.57, 0.70, 0.80, 0.90)      # Figs. 6-8
P5_PACKINGS = (0.57, 0.80)                           # Fig. 9
STEEL_PACKINGS = (0.57, 0.80)                        # Fig. 10


def _tag(a: float) -> str:
    return f"a{round(100 * a):03d}"


def _progress(message: str) -> None:
    print(message, flush=True)


def _job(kind: str, case: Case, arg, fmu):
    """One independent piece of the main job; returns data, writes nothing."""
    from .cli import compute_free

    if kind == "free":
        return compute_free(case, arg, fmu)
    if kind == "frf":
        return compute_frf(case, arg, "hb", fmu)
    if kind == "check":
        # the rig's protocol, not seeded by a harmonic balance: an independent check
        return compute_frf(case, arg, "cosim", fmu, dwell="continue"), \
            compute_frf(case, arg, "hb", fmu)
    if kind == "study":
        name, values, modes = arg
        return run_study(case, name, values, point=6, modes=modes, fmu_path=fmu,
                         warn=lambda m: None)
    raise ValueError(kind)


def run_paper(case: Case, out: Path, fmu_path=None, quick: bool = False, jobs=None) -> Path:
    """Run the paper's set into ``out``; return the report's path.

    The pieces are independent jobs, run where ``jobs`` says
    (:class:`beam_host.parallel.Jobs`, default serial); the files and the
    report are written here, in a fixed order.
    """
    from .cli import write_free, write_study
    from .parallel import Jobs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report_path = out / "report.md"
    report_path.unlink(missing_ok=True)
    start = time.perf_counter()
    runner = jobs or Jobs()
    fmu = runner.fmu(fmu_path) if case.backend == "fmu" else fmu_path
    duration = 0.5 if quick else 2.0
    freqs = sweep_frequencies(1.0, 450.0, 10.0 if quick else 1.0)
    tungsten = case.with_options(particle_set="tungsten") \
        if "tungsten" in case.particle_sets else case
    frf_sets = [("P6", tungsten.with_options(packing_ratio=a, excite_point=6), a, "tungsten")
                for a in FRF_PACKINGS]
    frf_sets += [("P5", tungsten.with_options(packing_ratio=a, excite_point=5), a, "tungsten")
                 for a in P5_PACKINGS]
    if "steel" in case.particle_sets:
        frf_sets += [("P6", case.with_options(particle_set="steel", packing_ratio=a,
                                              excite_point=6), a, "steel")
                     for a in STEEL_PACKINGS]
    check_case = tungsten.with_options(packing_ratio=0.4)
    check_freqs = np.arange(10.0, 14.01, 1.0) if quick else np.arange(9.0, 15.01, 0.5)
    kinds = ("packing", "density", "aspect")
    job_list = [("free", tungsten.with_options(packing_ratio=a), duration, fmu)
                for a in FREE_PACKINGS]
    job_list += [("frf", c, freqs, fmu) for _, c, _, _ in frf_sets]
    job_list += [("check", check_case, check_freqs, fmu)]
    job_list += [("study", tungsten, (k, DEFAULT_VALUES[k][1::2] if quick else
                                      DEFAULT_VALUES[k], 2 if quick else 3), fmu)
                 for k in kinds]
    _progress(f"{len(job_list)} jobs ({'dask ' + runner.scheduler if runner.scheduler else f'{runner.workers} process(es)'})")
    results = iter(runner.map(_job, job_list))
    sections = []

    # -- free vibration (Fig. 3)
    rows = []
    for a in FREE_PACKINGS:
        empty, loaded, s = next(results)
        folder = out / f"free_{_tag(a)}"
        write_free(folder, tungsten.with_options(packing_ratio=a), empty, loaded, s)
        rows.append((a, s, folder))
    text = ["## Free vibration (paper Fig. 3)", "",
            f"Release from a 5 mm static tip deflection, {duration:g} s, accelerations at "
            "P1…P6; empty = holes without powder. f1 and ζ from the decay of the P6 envelope.",
            "", "| packing | f1 empty [Hz] | ζ empty | f1 loaded [Hz] | ζ loaded | powder [g] | "
            "energy to the powder |", "|---|---|---|---|---|---|---|"]
    for a, s, folder in rows:
        e = s["energy"]
        text.append(f"| {a:g} | {s['f1_empty']:.3f} | {s['zeta_empty']:.4f} | "
                    f"{s['f1_loaded']:.3f} | {s['zeta_loaded']:.4f} | "
                    f"{1000 * s['particle_mass']:.1f} | "
                    f"{100 * e['damper_dissipation'] / e['initial']:.1f} % |")
    text.append("")
    for a, s, folder in rows:
        text += [f"![Free vibration, packing {a:g}]({folder.name}/free.png)", "",
                 f"*Free vibration at P1…P6, tungsten, packing {a:g} ({s['case']}). "
                 f"Data: [{folder.name}/free.csv]({folder.name}/free.csv), "
                 f"[free_empty.csv]({folder.name}/free_empty.csv), "
                 f"[summary.json]({folder.name}/summary.json).*", ""]
    sections.append("\n".join(text))

    # -- FRFs by harmonic balance (Figs. 6-10)
    text = ["## Frequency response (paper Figs. 6–10)", "",
            "Inertance |H| = |A|/F0 at P1…P6 by harmonic balance (c_eq(V, f) from the damper "
            f"FMU in instantaneous mode, V iterated to a fixed point), {freqs[0]:g}–"
            f"{freqs[-1]:g} Hz in steps of {freqs[1] - freqs[0]:g} Hz. Figs. 6–8 of the paper "
            "are the panels P6, P4 and P5 of the P6-excited sets; Fig. 9 the P5-excited "
            "ones; Fig. 10 the steel set. Peak drops Δa (eq 23) and Δa/m_p (eq 24) of the "
            "first three modes at P4, P5, P6, on the sweep's grid:", "",
            "| set | excited | packing | m_p [g] | mode | Δa at P4 | Δa at P5 | Δa at P6 | "
            "Δa/m_p at P6 [1/(N·s²)] |", "|---|---|---|---|---|---|---|---|---|"]
    figures = []
    for where, c, a, name in frf_sets:
        res = next(results)
        folder = out / f"frf_{name}_{where.lower()}_{_tag(a)}"
        write_frf(folder, res)
        for mode in (1, 2, 3):
            pk = {p["point"]: p for p in res.peaks if p["mode"] == mode}
            if 6 in pk:
                text.append(f"| {name} | {where} | {a:g} | {1000 * res.particle_mass:.1f} | "
                            f"{mode} | {pk[4]['delta_a']:.2f} | {pk[5]['delta_a']:.2f} | "
                            f"{pk[6]['delta_a']:.2f} | {pk[6]['delta_a_per_mass']:.0f} |")
        figures += [f"![FRF {name} {where} {a:g}]({folder.name}/frf.png)", "",
                    f"*Inertance at P1…P6, {describe(c)}, harmonic balance. Data: "
                    f"[{folder.name}/frf.csv]({folder.name}/frf.csv), "
                    f"[summary.json]({folder.name}/summary.json).*", ""]
    sections.append("\n".join(text + [""] + figures))

    # -- time domain against frequency domain
    cos, hb = next(results)
    sections.append(_cosim_check(check_case, out, cos, hb))

    # -- studies (Figs. 11-13)
    text = ["## Parameter studies (paper Figs. 11–13)", "",
            "Resonance peaks of the first modes at P6, without powder (a_f) and with it "
            "(a_p), each refined to its maximum; harmonic balance followed upward from "
            "below the resonance, as a stepped sine does.", ""]
    study_rows = {}
    for kind in kinds:
        rows_k, warnings = next(results)
        for w in warnings:
            _progress(f"warning: {w}")
        study_rows[kind] = rows_k
        folder = out / f"study_{kind}"
        write_study(folder, kind, rows_k, tungsten)
        text += [f"### {kind}", "", "| value | mode | m_p [g] | a_f | a_p | Δa | Δa/m_p |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows_k:
            text.append(f"| {r['value']:.4g} | {r['mode']} | {1000 * r['particle_mass']:.1f} | "
                        f"{r['a_f']:.2f} | {r['a_p']:.3f} | {r['delta_a']:.2f} | "
                        f"{r['delta_a_per_mass']:.0f} |")
        for w in warnings:
            text.append(f"\n*Skipped: {w}.*")
        text += ["", f"![study {kind}]({folder.name}/study.png)", "",
                 f"*Study of {kind}, {describe(tungsten)}. Data: "
                 f"[{folder.name}/study.csv]({folder.name}/study.csv).*", ""]
    sections.append("\n".join(text))
    sections.append(_findings(study_rows, tungsten))

    elapsed = time.perf_counter() - start
    head = ["# NOPD particle damping: the paper's cases", "",
            f"Case: {describe(tungsten)}; beam {case.beam.length:g} m × {case.beam.width:g} m "
            f"× {case.beam.thickness:g} m, ζ0 = {case.zeta:g}. "
            f"{'Quick run (coarse sweeps, short records). ' if quick else ''}"
            f"Computed in {elapsed:.0f} s.", "",
            "Units: accelerations m/s², inertance (m/s²)/N, masses as stated. Assumptions "
            "and methods: docs/host.md, docs/damper-model.md, docs/validation.md.", ""]
    with atomic_path(report_path) as tmp:
        tmp.write_text("\n".join(head + sections) + "\n")
    return report_path


def _cosim_check(case: Case, out: Path, cos, hb) -> str:
    """Files and report text of the stepped sine (FMU) vs harmonic balance check."""
    from .plots import _pyplot

    freqs = cos.frequency
    folder = out / "cosim_check"
    header = ["frequency", "cosim_P6", "hb_P6"]
    write_csv(folder / "cosim_check.csv", header,
              np.column_stack([freqs, cos.loaded[:, 5], hb.loaded[:, 5]]))
    diff = np.max(np.abs(cos.loaded[:, 5] / hb.loaded[:, 5] - 1))
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(freqs, hb.loaded[:, 5], "-", label="harmonic balance (FMU, instantaneous V)")
    ax.plot(freqs, cos.loaded[:, 5], "o", label="stepped sine co-simulation (FMU, envelope V)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| at P6 [(m/s²)/N]")
    ax.set_title(f"Time domain vs frequency domain, loaded beam\n({describe(case)})",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, folder / "cosim_check.png", dpi=110)
    plt.close(fig)
    write_json(folder / "summary.json", {"max_relative_difference": float(diff),
                                         "frequencies": freqs.tolist()})
    return "\n".join([
        "## Co-simulation against harmonic balance", "",
        "The loaded tip FRF around mode 1 by the stepped-sine co-simulation (one FMU "
        "instance per hole, implicit coupling, envelope amplitude, each frequency continuing "
        "from the previous one's state as on the rig) and by harmonic balance: "
        f"largest relative difference {100 * diff:.3f} %.", "",
        "![cosim check](cosim_check/cosim_check.png)", "",
        f"*Loaded beam, {describe(case)}. Data: "
        "[cosim_check/cosim_check.csv](cosim_check/cosim_check.csv).*", ""])


def _trend(rows, mode=1):
    sel = sorted((r for r in rows if r["mode"] == mode), key=lambda r: r["value"])
    return [r["value"] for r in sel], [r["delta_a"] for r in sel], \
        [r["delta_a_per_mass"] for r in sel], sel


def validity_at_peak(case: Case, row: dict) -> dict:
    """Series parameters, clamping and eta_bed of hole 4 (the tip's) at a mode-1 peak."""
    params = [case.damper_parameters(i) for i in range(len(case.holes))]
    with DampingCurve("inprocess", params) as curve:
        loaded = assemble(case, "loaded", curve.particle_masses)
        r = harmonic_balance(loaded, [row["frequency_loaded"]], case.excite_point,
                             case.force_amplitude, curve)
    j = len(case.holes) - 1
    p = DamperParameters(**params[j])
    f = row["frequency_loaded"]
    ev = evaluate(p, abs(r.hole_velocity[0, j]), f)
    mp = curve.particle_masses[j]
    return dict(V=abs(r.hole_velocity[0, j]), x_c=ev.series_x_collision,
                x_f=ev.series_x_friction, clamped=ev.collision_clamped or ev.friction_clamped,
                eta_bed=ev.total / (mp * 2 * math.pi * f), valid=ev.in_validity)


def _findings(study_rows: dict, case: Case) -> str:
    text = ["## The paper's findings against the model", "",
            "| finding (paper section 4) | model, mode 1 at P6 | reproduced? |",
            "|---|---|---|"]
    x, da, dam, _ = _trend(study_rows["packing"])
    up = all(b > a for a, b in zip(da, da[1:]))
    spread = max(dam) / min(dam)
    text.append(f"| damping grows with packing ratio | Δa {da[0]:.1f} → {da[-1]:.1f} over "
                f"α_p {x[0]:g}–{x[-1]:g} | {'yes' if up else 'no'} |")
    text.append(f"| …with roughly constant Δa/m_p | Δa/m_p {dam[0]:.0f} → {dam[-1]:.0f} "
                f"(max/min {spread:.2f}) | {'yes' if spread < 1.25 else 'no'} |")
    x, da, _, _ = _trend(study_rows["density"])
    up = all(b > a for a, b in zip(da, da[1:]))
    text.append(f"| higher particle density damps more | Δa {da[0]:.1f} → {da[-1]:.1f} over "
                f"ρ_p {x[0]:g}–{x[-1]:g} kg/m³ | {'yes' if up else 'no'} |")
    x, da, _, sel = _trend(study_rows["aspect"])
    down = all(b < a for a, b in zip(da, da[1:]))
    text.append(f"| a smaller D/h damps more | Δa {da[0]:.2f} → {da[-1]:.2f} over D/h "
                f"{x[0]:.3g}–{x[-1]:g} (a_p {sel[0]['a_p']:.2f} → {sel[-1]['a_p']:.2f}) | "
                f"{'yes' if down else 'no'} |")
    text += ["", "Where the model leaves its validity (hole at the tip, at the loaded mode-1 "
             "peak of each packing ratio; series accurate to ~5 % for x ≤ 1, η_bed ≤ 0.5 for "
             f"any dashpot on a free mass, packing above random close packing "
             f"{RANDOM_CLOSE_PACKING}):", "",
             "| packing | V [m/s] | x_c | x_f | clamped | η_bed | above RCP |",
             "|---|---|---|---|---|---|---|"]
    for row in sorted((r for r in study_rows["packing"] if r["mode"] == 1),
                      key=lambda r: r["value"]):
        v = validity_at_peak(case.with_options(packing_ratio=row["value"]), row)
        text.append(f"| {row['value']:g} | {v['V']:.4f} | {v['x_c']:.3f} | {v['x_f']:.3f} | "
                    f"{'yes' if v['clamped'] else 'no'} | {v['eta_bed']:.2f} | "
                    f"{'yes' if row['value'] > RANDOM_CLOSE_PACKING else 'no'} |")
    return "\n".join(text + [""])
