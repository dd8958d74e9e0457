"""``python -m beam_host run``: the paper's cases, figures, tables and report.md.

Free vibration (Fig. 3), FRFs at P6/P4/P5 for the paper's packing ratios
(Figs. 6-8), excitation at P5 (Fig. 9), the steel set (Fig. 10), a
time-domain co-simulation check of the frequency-domain FRF, and the three
parameter studies (Figs. 11-13). The pieces are named, independent jobs;
each figure group has its section builder, which writes that group's files
atomically into its own folder and returns its part of the report.
report.md is written last, so a run that was interrupted has no report (and
an old report is removed when a run starts).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from damper_fmu.model import DamperParameters, RANDOM_CLOSE_PACKING, evaluate, \
    particle_mass
from damper_fmu.results import atomic_path, save_figure, write_csv, write_json

from .case import Case
from .free import compute_free, write_free
from .frf import compute_frf, sweep_frequencies, write_frf
from .studies import DEFAULT_VALUES, run_study, write_study

__all__ = ["run_paper", "FREE_PACKINGS", "FRF_PACKINGS", "P5_PACKINGS", "STEEL_PACKINGS"]

FREE_PACKINGS = (0.40, 0.80)
FRF_PACKINGS = (0.35, 0.57, 0.70, 0.80, 0.90)      # Figs. 6-8
P5_PACKINGS = (0.57, 0.80)                           # Fig. 9
STEEL_PACKINGS = (0.57, 0.80)                        # Fig. 10
STUDY_KINDS = ("packing", "density", "aspect")


def _tag(a: float) -> str:
    return f"a{round(100 * a):03d}"


def _progress(message: str) -> None:
    print(message, flush=True)


# ---------------------------------------------------------------------------
# Jobs: top-level functions (they travel to worker processes), data only
# ---------------------------------------------------------------------------

def _call(fn, args):
    return fn(*args)


def _check_job(case: Case, freqs, fmu):
    """The rig's protocol, not seeded by a harmonic balance (an independent
    check), and harmonic balance on the same frequencies."""
    return compute_frf(case, freqs, "cosim", fmu, dwell="continue"), \
        compute_frf(case, freqs, "hb", fmu)


def _study_job(case: Case, kind: str, values, modes: int, fmu):
    with warnings.catch_warnings():        # the skipped values are in the result
        warnings.simplefilter("ignore")
        return run_study(case, kind, values, point=6, modes=modes, fmu_path=fmu)


@dataclass(frozen=True)
class _FrfSet:
    name: str          # particle set
    excited: str       # "P6" or "P5"
    packing: float
    case: Case

    @property
    def key(self) -> str:
        return f"frf_{self.name}_{self.excited.lower()}_{_tag(self.packing)}"


@dataclass(frozen=True)
class _Plan:
    """The main job's cases and settings."""

    tungsten: Case
    frf_sets: tuple
    check_case: Case
    check_freqs: np.ndarray
    freqs: np.ndarray
    duration: float
    quick: bool

    @classmethod
    def of(cls, case: Case, quick: bool) -> "_Plan":
        tungsten = case.with_options(particle_set="tungsten") \
            if "tungsten" in case.particle_sets else case
        sets = [_FrfSet("tungsten", "P6", a, tungsten.with_options(packing_ratio=a,
                                                                    excite_point=6))
                for a in FRF_PACKINGS]
        sets += [_FrfSet("tungsten", "P5", a, tungsten.with_options(packing_ratio=a,
                                                                     excite_point=5))
                 for a in P5_PACKINGS]
        if "steel" in case.particle_sets:
            sets += [_FrfSet("steel", "P6", a, case.with_options(
                particle_set="steel", packing_ratio=a, excite_point=6))
                for a in STEEL_PACKINGS]
        return cls(tungsten, tuple(sets), tungsten.with_options(packing_ratio=0.4),
                   np.arange(10.0, 14.01, 1.0) if quick else np.arange(9.0, 15.01, 0.5),
                   sweep_frequencies(1.0, 450.0, 10.0 if quick else 1.0),
                   0.5 if quick else 2.0, quick)

    def jobs(self, fmu) -> dict:
        """name -> (function, arguments) of every independent job."""
        jobs = {f"free_{_tag(a)}": (compute_free, (self.tungsten.with_options(packing_ratio=a),
                                                   self.duration, fmu))
                for a in FREE_PACKINGS}
        jobs.update({s.key: (compute_frf, (s.case, self.freqs, "hb", fmu))
                     for s in self.frf_sets})
        jobs["cosim_check"] = (_check_job, (self.check_case, self.check_freqs, fmu))
        for kind in STUDY_KINDS:
            values = DEFAULT_VALUES[kind][1::2] if self.quick else DEFAULT_VALUES[kind]
            jobs[f"study_{kind}"] = (_study_job, (self.tungsten, kind, values,
                                                  2 if self.quick else 3, fmu))
        return jobs


# ---------------------------------------------------------------------------
# Section builders: write a figure group's files, return its report text
# ---------------------------------------------------------------------------

def _free_section(plan: _Plan, results: dict, out: Path) -> str:
    text = ["## Free vibration (paper Fig. 3)", "",
            f"Release from a 5 mm static tip deflection, {plan.duration:g} s, accelerations "
            "at P1…P6; empty = holes without powder. f1 and ζ from the decay of the P6 "
            "envelope.", "",
            "| packing | f1 empty [Hz] | ζ empty | f1 loaded [Hz] | ζ loaded | powder [g] | "
            "energy to the powder |", "|---|---|---|---|---|---|---|"]
    figures = []
    for a in FREE_PACKINGS:
        name = f"free_{_tag(a)}"
        empty, loaded, s = results[name]
        write_free(out / name, plan.tungsten.with_options(packing_ratio=a), empty, loaded, s)
        e = s["energy"]
        text.append(f"| {a:g} | {s['f1_empty']:.3f} | {s['zeta_empty']:.4f} | "
                    f"{s['f1_loaded']:.3f} | {s['zeta_loaded']:.4f} | "
                    f"{1000 * s['particle_mass']:.1f} | "
                    f"{100 * e['damper_dissipation'] / e['initial']:.1f} % |")
        figures += [f"![Free vibration, packing {a:g}]({name}/free.png)", "",
                    f"*Free vibration at P1…P6, tungsten, packing {a:g} ({s['case']}). "
                    f"Data: [{name}/free.csv]({name}/free.csv), "
                    f"[free_empty.csv]({name}/free_empty.csv), "
                    f"[summary.json]({name}/summary.json).*", ""]
    return "\n".join(text + [""] + figures)


def _frf_section(plan: _Plan, results: dict, out: Path) -> str:
    freqs = plan.freqs
    text = ["## Frequency response (paper Figs. 6–10)", "",
            "Inertance |H| = |A|/F0 at P1…P6 by harmonic balance (c_eq(V, f) from the damper "
            f"FMU in instantaneous mode, V iterated to a fixed point), {freqs[0]:g}–"
            f"{freqs[-1]:g} Hz in steps of {freqs[1] - freqs[0]:g} Hz. Figs. 6–8 of the paper "
            "are the panels P6, P4 and P5 of the P6-excited sets; Fig. 9 the P5-excited "
            "ones; Fig. 10 the steel set. Peak drops Δa (eq 23) and Δa/m_p (eq 24) of the "
            "first three modes at P4, P5, P6, each peak refined to its maximum between "
            "grid points:", "",
            "| set | excited | packing | m_p [g] | mode | Δa at P4 | Δa at P5 | Δa at P6 | "
            "Δa/m_p at P6 [1/(N·s²)] |", "|---|---|---|---|---|---|---|---|---|"]
    figures = []
    for s in plan.frf_sets:
        res = results[s.key]
        write_frf(out / s.key, res)
        for mode in (1, 2, 3):
            pk = {p["point"]: p for p in res.peaks if p["mode"] == mode}
            if 6 in pk:
                text.append(f"| {s.name} | {s.excited} | {s.packing:g} | "
                            f"{1000 * res.total_particle_mass:.1f} | {mode} | "
                            f"{pk[4]['delta_a']:.2f} | {pk[5]['delta_a']:.2f} | "
                            f"{pk[6]['delta_a']:.2f} | {pk[6]['delta_a_per_mass']:.0f} |")
        figures += [f"![FRF {s.name} {s.excited} {s.packing:g}]({s.key}/frf.png)", "",
                    f"*Inertance at P1…P6, {s.case.describe()}, harmonic balance. Data: "
                    f"[{s.key}/frf.csv]({s.key}/frf.csv), "
                    f"[summary.json]({s.key}/summary.json).*", ""]
    return "\n".join(text + [""] + figures)


def _cosim_check_section(plan: _Plan, results: dict, out: Path) -> str:
    """Files and report text of the stepped sine (FMU) vs harmonic balance check."""
    from .plots import pyplot

    cos, hb = results["cosim_check"]
    freqs, folder = cos.frequency, out / "cosim_check"
    td, fd = np.abs(cos.H_loaded[:, 5]), np.abs(hb.H_loaded[:, 5])
    write_csv(folder / "cosim_check.csv", ["frequency", "cosim_P6", "hb_P6"],
              np.column_stack([freqs, td, fd]))
    diff = np.max(np.abs(td / fd - 1))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(freqs, fd, "-", label="harmonic balance (FMU, instantaneous V)")
    ax.plot(freqs, td, "o", label="stepped sine co-simulation (FMU, envelope V)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| at P6 [(m/s²)/N]")
    ax.set_title(f"Time domain vs frequency domain, loaded beam\n({plan.check_case.describe()})",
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
        f"*Loaded beam, {plan.check_case.describe()}. Data: "
        "[cosim_check/cosim_check.csv](cosim_check/cosim_check.csv).*", ""])


def _studies_section(plan: _Plan, results: dict, out: Path) -> str:
    text = ["## Parameter studies (paper Figs. 11–13)", "",
            "Resonance peaks of the first modes at P6, without powder (a_f) and with it "
            "(a_p), each refined to its maximum; harmonic balance followed upward from "
            "below the resonance, as a stepped sine does.", ""]
    for kind in STUDY_KINDS:
        name = f"study_{kind}"
        rows, skipped = results[name]
        for w in skipped:
            _progress(f"warning: {w}")
        write_study(out / name, kind, rows, plan.tungsten)
        text += [f"### {kind}", "", "| value | mode | m_p [g] | a_f | a_p | Δa | Δa/m_p |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            text.append(f"| {r['value']:.4g} | {r['mode']} | {1000 * r['particle_mass']:.1f} | "
                        f"{r['a_f']:.2f} | {r['a_p']:.3f} | {r['delta_a']:.2f} | "
                        f"{r['delta_a_per_mass']:.0f} |")
        for w in skipped:
            text.append(f"\n*Skipped: {w}.*")
        text += ["", f"![study {kind}]({name}/study.png)", "",
                 f"*Study of {kind}, {plan.tungsten.describe()}. Data: "
                 f"[{name}/study.csv]({name}/study.csv).*", ""]
    return "\n".join(text)


def _trend(rows, mode=1):
    sel = sorted((r for r in rows if r["mode"] == mode), key=lambda r: r["value"])
    return [r["value"] for r in sel], [r["delta_a"] for r in sel], \
        [r["delta_a_per_mass"] for r in sel], sel


def validity_at_peak(case: Case, row: dict) -> dict:
    """Series parameters, clamping and eta_bed at a study row's loaded peak, for
    the hole that moves most there (the row's ``hole_speeds``)."""
    j = int(np.argmax(row["hole_speeds"]))
    V, f = row["hole_speeds"][j], row["frequency_loaded"]
    p = DamperParameters(**case.damper_parameters(j))
    ev = evaluate(p, V, f)
    return dict(hole=j + 1, V=V, x_c=ev.series_x_collision, x_f=ev.series_x_friction,
                clamped=ev.collision_clamped or ev.friction_clamped,
                eta_bed=ev.total / (particle_mass(p) * 2 * math.pi * f), valid=ev.in_validity)


def _findings_section(plan: _Plan, results: dict, out: Path) -> str:
    study_rows = {kind: results[f"study_{kind}"][0] for kind in STUDY_KINDS}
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
    peaks = sorted((r for r in study_rows["packing"] if r["mode"] == 1),
                   key=lambda r: r["value"])
    validity = [validity_at_peak(plan.tungsten.with_options(packing_ratio=r["value"]), r)
                for r in peaks]
    holes = ", ".join(sorted({f"{v['hole']} (x = {plan.tungsten.holes[v['hole'] - 1].position:g}"
                              " m)" for v in validity}))
    text += ["", f"Where the model leaves its validity (the hole that moves most, hole "
             f"{holes}, at the loaded mode-1 peak of each packing ratio; series accurate to "
             "~5 % for x ≤ 1, η_bed ≤ 0.5 for any dashpot on a free mass, packing above "
             f"random close packing {RANDOM_CLOSE_PACKING}):", "",
             "| packing | V [m/s] | x_c | x_f | clamped | η_bed | above RCP |",
             "|---|---|---|---|---|---|---|"]
    for row, v in zip(peaks, validity):
        text.append(f"| {row['value']:g} | {v['V']:.4f} | {v['x_c']:.3f} | "
                    f"{v['x_f']:.3f} | {'yes' if v['clamped'] else 'no'} | "
                    f"{v['eta_bed']:.2f} | "
                    f"{'yes' if row['value'] > RANDOM_CLOSE_PACKING else 'no'} |")
    return "\n".join(text + [""])


SECTIONS = (_free_section, _frf_section, _cosim_check_section, _studies_section,
            _findings_section)


def run_paper(case: Case, out: Path, fmu_path=None, quick: bool = False, jobs=None) -> Path:
    """Run the paper's set into ``out``; return the report's path.

    The pieces are independent named jobs, run where ``jobs`` says
    (:class:`beam_host.parallel.Jobs`, default serial); the files and the
    report are written here, in a fixed order.
    """
    from .parallel import Jobs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report_path = out / "report.md"
    report_path.unlink(missing_ok=True)
    start = time.perf_counter()
    runner = jobs or Jobs()
    fmu = runner.fmu(fmu_path) if case.backend == "fmu" else fmu_path
    plan = _Plan.of(case, quick)
    planned = plan.jobs(fmu)
    where = f"dask {runner.scheduler}" if runner.scheduler else f"{runner.workers} process(es)"
    _progress(f"{len(planned)} jobs ({where})")
    results = dict(zip(planned, runner.map(_call, list(planned.values()))))
    sections = [build(plan, results, out) for build in SECTIONS]
    elapsed = time.perf_counter() - start
    head = ["# NOPD particle damping: the paper's cases", "",
            f"Case: {plan.tungsten.describe()}; beam {case.beam.length:g} m × "
            f"{case.beam.width:g} m × {case.beam.thickness:g} m, ζ0 = {case.zeta:g}. "
            f"{'Quick run (coarse sweeps, short records). ' if quick else ''}"
            f"Computed in {elapsed:.0f} s.", "",
            "Units: accelerations m/s², inertance (m/s²)/N, masses as stated. Assumptions "
            "and methods: docs/host.md, docs/damper-model.md, docs/validation.md.", ""]
    with atomic_path(report_path) as tmp:
        tmp.write_text("\n".join(head + sections) + "\n")
    return report_path
