"""``python -m beam_host run``, the files: report.md and each figure group's
folder, from a :class:`beam_host.experiments.paper.PaperRun` (the computation is
:mod:`beam_host.experiments.paper`).

Each figure group has its section builder, which writes that group's files
atomically into its own folder and returns its part of the report. report.md
is written last, so that a run that was interrupted has no report.
:func:`run_paper` computes (:func:`beam_host.experiments.paper.compute_paper`) and writes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from damper_fmu.component import ETA_FREE_MASS, ETA_PLASTIC_IMPACT, RANDOM_CLOSE_PACKING, \
    headspace, read_table
from beam_host.files import atomic_path, write_csv, write_json

from beam_host.case import Case
from beam_host.dampers.dem_tables import SHIPPED
from beam_host.experiments.filling import filling_check, filling_lines
from beam_host.reports.free_report import write_free
from beam_host.reports.frf_report import write_frf
from beam_host.experiments.paper import FREE_PACKINGS, HEADLINE_KEYS, MAP_GAMMAS, MODEL_KEYS, STUDY_KINDS, \
    PaperRun, _progress, _tag, compute_paper, findings, headline_rows, mode1_peak_shift
from beam_host.solvers.peaks import BAND
from beam_host.reports.plots import finish_figure, pyplot
from beam_host.experiments.reading import MODEL_NAMES, accelerance_peak_ratio, dem_support, \
    eta_against_bounds, gas_percent, outside_table, table_making, validity_at_peak, \
    verdict_sentence, verdict_text
from beam_host.reports.study_report import write_study

__all__ = ["write_paper", "run_paper", "SECTIONS"]


#: The first screen's columns in report.md.
HEADLINE_COLUMNS = ("mode", "point", "model", "empty peak [(m/s²)/N]", "at [Hz]",
                    "loaded peak [(m/s²)/N]", "at [Hz]", "drop [%]", "drop [dB]", "Γ",
                    "η_bed", "verdict", "gas [%]")


def _shown(path: str) -> str:
    """A table's path as the report shows it: relative to the checkout if inside it."""
    try:
        return str(Path(path).resolve().relative_to(Path(__file__).resolve().parents[2]))
    except ValueError:
        return str(path)


def _headline_figure(path: Path, results_of: dict, point: int, title: str) -> Path:
    """|H| at the excited point: empty, and loaded under each model, one figure."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    first = next(iter(results_of.values()))
    ax.semilogy(first.frequency, np.abs(first.H_empty[:, point - 1]), color="0.5", lw=1,
                label="empty (holes, no powder)")
    for model, res in results_of.items():
        ax.semilogy(res.frequency, np.abs(res.H_loaded[:, point - 1]), lw=1,
                    color={0: "C3", 1: "C0", 2: "C2"}[model], label=MODEL_NAMES[model])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| [(m/s²)/N]")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return finish_figure(fig, path, title)


def _headline_section(run: PaperRun, out: Path) -> str:
    """The first screen: per excitation, how much each resonance drops under each
    model, and which to trust."""
    plan = run.plan
    text = ["## How much the resonances drop, and which model to trust", "",
            f"The case above ({plan.tungsten.describe()}), {plan.freqs[0]:g}–"
            f"{plan.freqs[-1]:g} Hz by harmonic balance ({plan.tungsten.backend} dampers), each "
            "peak refined to its maximum. Drop = 100 (1 − a_p/a_f) % = 20 log10(a_f/a_p) dB, a_f "
            "the peak without powder, a_p with it. Γ = Vω/g and η_bed = c/(m_p ω) at the loaded "
            "peak, for the hole that moves most. Verdicts (rules in “Reading the results” "
            "below): *trusted*; *outside the bound* (the paper's model above η_bed = 0.5, "
            "more than any dashpot on a free mass can absorb; the bed above 4/π); *locked "
            "bed* (Γ < 1, or no headspace: a real bed moves with the wall). The DEM table's: "
            "*reference* (inside the table, its total error below 3 dB of effect on the peak), "
            "*extrapolated* (outside it), *not converged* (a larger or unknown error).", ""]
    grid = read_table(plan.table) if plan.table else None
    filling = filling_check(grid, Path(plan.table)) if plan.table else None
    if plan.table:
        making = table_making(grid.setup)
        text += [f"The DEM table: `{_shown(plan.table)}`"
                 + (" (shipped with the tool for this hole and powder)"
                    if Path(plan.table).is_relative_to(SHIPPED) else "")
                 + (f": {making}" if making else "") + ".", ""]
    else:
        text += ["No DEM table fits this case's holes and powder, so only the two closed forms "
                 "are compared. Make one with `python -m damper_fmu dem` (docs/validation.md, "
                 "“The powder by DEM”) and name it as `[damper] table`.", ""]
    for excited, number in plan.headline_points():
        points = tuple(dict.fromkeys((excited, "P6")))
        rows, verdicts, results_of = [], {}, {}
        for model in plan.models:
            res = run.headline[(excited, model)]
            write_frf(out / f"headline_{excited.lower()}_{MODEL_KEYS[model]}", res)
            got = headline_rows(res, model, points, grid, plan.tungsten.damper.gravity)
            rows += got
            verdicts[model] = [r["verdict"] for r in got]
            results_of[model] = res
        order = [MODEL_NAMES[m] for m in plan.models]
        rows.sort(key=lambda r: (r["mode"], points.index(r["point"]), order.index(r["model"])))
        write_csv(out / f"headline_{excited.lower()}.csv", list(HEADLINE_KEYS),
                  [[r[k] for k in HEADLINE_KEYS] for r in rows])
        figure = _headline_figure(out / f"headline_{excited.lower()}.png", results_of,
                                  number, f"Excited at {excited}: the FRF at {excited} under "
                                  "each model")
        text += [f"### Excited at {excited}", "",
                 "| " + " | ".join(HEADLINE_COLUMNS) + " |",
                 "|" + "---|" * len(HEADLINE_COLUMNS)]
        for r in rows:
            text.append(f"| {r['mode']} | {r['point']} | {r['model']} | {r['a_f']:.2f} | "
                        f"{r['frequency_empty']:.3f} | {r['a_p']:.3f} | "
                        f"{r['frequency_loaded']:.3f} | {r['drop_percent']:.2f} | "
                        f"{r['drop_db']:.2f} | {r['gamma']:.3f} | {r['eta_bed']:.3f} | "
                        f"{verdict_text(r)} | {gas_percent(r['gas_share'])} |")
        text += [""] + [verdict_sentence(model, v) for model, v in verdicts.items()]
        if grid is not None:
            text += ["", dem_support(rows)]
            beyond = outside_table(rows, grid, plan.tungsten.damper.gravity)
            text += ["", beyond] if beyond else []
            text += filling_lines(rows, grid, filling, plan.tungsten.damper.gravity)
        frfs = ", ".join(f"[{MODEL_NAMES[m]}](headline_{excited.lower()}_{MODEL_KEYS[m]}/frf.csv)"
                         for m in plan.models)
        text += ["", f"![{excited}]({figure.name})", "",
                 f"*Data: [headline_{excited.lower()}.csv](headline_{excited.lower()}.csv); "
                 f"FRFs: {frfs}.*", ""]
    return "\n".join(text)


def _reading_section(run: PaperRun, out: Path) -> str:
    """How to read the tables: the verdicts' rules, and why a damped peak moves up."""
    plan = run.plan
    text = ["## Reading the results", "",
            "**Which model to trust.** Both models are evaluated at each loaded peak, at the "
            "hole that moves most. The paper's model (a dashpot, no gravity) is *trusted* "
            "only where Γ ≥ 1 and η_bed ≤ 0.5; above 0.5 it is *outside the bound* (no "
            "dashpot on a free mass of the powder's size absorbs more); below Γ = 1 a real "
            "bed rests on the bottom and moves with the wall (*locked bed*), yet the model "
            "still damps. Calibrate it on a measured FRF before trusting such peaks. The "
            "bouncing bed (one rigid body under gravity) is bounded by the powder's inertia "
            "(η_bed ≤ 4/π) and is *trusted* as a lower estimate where it flies (Γ ≥ 1 and "
            "a headspace); where Γ < 1 or the headspace is closed it is a *locked bed* "
            "that predicts no damping, while a real powder still dissipates some by "
            "internal friction. docs/validation.md gives the evidence.", "",
            "**Why the damped peak moves up while the free decay slows down.** For one mode "
            "with viscous damping ratio ζ, the accelerance |a/F| = ω²|φ|²/|ω_n² − ω² + "
            "2iζω_nω| peaks at ω_n/√(1 − 2ζ²), *above* the natural frequency (and has no "
            "peak at all for ζ ≥ 1/√2), while the free decay oscillates at ω_n√(1 − ζ²), "
            "below it. The powder adds mass (ω_n falls) and much damping (the peak moves "
            "up): so with powder the FRF's peak can sit above the empty one while the free "
            "decay's frequency falls. Mode 1 at P6, excited at P6 (ζ from the drop, "
            "reading the mode as one damped mode of unchanged shape: ζ√(1 − ζ²) scales "
            "as a_f/a_p):", "",
            "| case | f_n loaded [Hz] | peak at [Hz] | peak / f_n | ζ from the drop | "
            "one mode: 1/√(1 − 2ζ²) |", "|---|---|---|---|---|---|"]
    sets = [(f"{s.name}, packing {s.packing:g}", s.case, run.frf[s.key])
            for s in plan.frf_sets if s.excited == "P6"]
    for label, case, res in sets:
        m = mode1_peak_shift(case, res)
        ratio = m["f_p"] / m["f_n"]
        one = accelerance_peak_ratio(m["zeta"])
        peak = f"{m['f_p']:.3f}" + (" (edge of the search: no peak within "
                                    f"+{100 * BAND:.0f} %)" if m["at_edge"] else "")
        zeta = f"{m['zeta']:.3f}" if math.isfinite(m["zeta"]) else "> 0.707"
        text.append(f"| {label} | {m['f_n']:.3f} | {peak} | {ratio:.4f} | {zeta} | "
                    + (f"{one:.4f}" if math.isfinite(one) else "no peak (ζ ≥ 1/√2)") + " |")
    text += ["", "The shift grows with the damping, as the one-mode formula says; the "
             "formula underestimates it somewhat because the powder also changes the mode "
             "(a dashpot at the tip is not modal damping). Where the peak sits at the edge "
             "of the search window the mode is so heavily damped that it has no peak of its "
             "own: a_p is then |H| at the window's edge (+10 % of f_n), not a resonance's "
             "height.", ""]
    return "\n".join(text)


def _free_section(run: PaperRun, out: Path) -> str:
    plan = run.plan
    text = ["## Free vibration (paper Fig. 3)", "",
            f"Release from a 5 mm static tip deflection, {plan.duration:g} s, accelerations "
            "at P1…P6; empty = holes without powder. f1 and ζ from one exponential fitted "
            "to the decay of the P6 envelope: with powder an average, since the powder's "
            "damping falls with amplitude; the decay figures give ζ cycle by cycle (the log "
            "decrement of the band-passed first mode) against the amplitude.", "",
            "| packing | f1 empty [Hz] | ζ empty | f1 loaded [Hz] | ζ loaded (average) | "
            "ζ loaded, first → last cycle | powder [g] | energy to the powder |",
            "|---|---|---|---|---|---|---|---|"]
    figures = []
    for a in FREE_PACKINGS:
        name = f"free_{_tag(a)}"
        r = run.free[a]
        write_free(out / name, plan.tungsten.with_options(packing_ratio=a), r)
        e = r.energy
        cycles = r.zeta_vs_amplitude["loaded"]
        span = f"{cycles[0][1]:.4f} → {cycles[-1][1]:.4f}" if len(cycles) else "–"
        text.append(f"| {a:g} | {r.f1_empty:.3f} | {r.zeta_empty:.4f} | "
                    f"{r.f1_loaded:.3f} | {r.zeta_loaded:.4f} | {span} | "
                    f"{1000 * r.particle_mass:.1f} | "
                    f"{100 * e['damper_dissipation'] / e['initial']:.1f} % |")
        figures += [f"![Free vibration, packing {a:g}]({name}/free.png)", "",
                    f"*Free vibration at P1…P6, tungsten, packing {a:g} ({r.case}). "
                    f"Data: [{name}/free.csv]({name}/free.csv), "
                    f"[free_empty.csv]({name}/free_empty.csv), "
                    f"[summary.json]({name}/summary.json).*", "",
                    f"![Damping against amplitude, packing {a:g}]({name}/decay.png)", "",
                    f"*Damping ratio per cycle against the first mode's acceleration amplitude "
                    f"at P6, packing {a:g}; dotted: the one-exponential averages "
                    f"(summary.json: zeta_vs_amplitude).*", ""]
    return "\n".join(text + [""] + figures)


def _frf_section(run: PaperRun, out: Path) -> str:
    plan = run.plan
    freqs = plan.freqs
    text = ["## Frequency response (paper Figs. 6–10)", "",
            "Inertance |H| = |A|/F0 at P1…P6 by harmonic balance (c_eq(V, f) from the damper "
            f"FMU in instantaneous mode, V iterated to a fixed point), {freqs[0]:g}–"
            f"{freqs[-1]:g} Hz in steps of {freqs[1] - freqs[0]:g} Hz. Figs. 6–8 of the paper "
            "are the panels P6, P4 and P5 of the P6-excited sets; Fig. 9 the P5-excited "
            "ones; Fig. 10 the steel set. Peak drops Δa (eq 23) and Δa/m_p (eq 24) of the "
            "first three modes at P4, P5, P6, each peak refined to its maximum between "
            "grid points (a_f without powder, a_p with it, in (m/s²)/N), and the drop in % "
            "and dB; at the P6 peak, the hole that moves most: Γ = Vω/g (its wall's "
            "acceleration over g; below 1 a real bed rests on the bottom) and the bed-"
            "inertia ratio η_bed = c/(m_p ω), marked where it exceeds 0.5 (more than a "
            "free mass on any dashpot can absorb) or 4/π (more than a perfectly plastic "
            "bed striking twice a cycle):", "",
            "| set | excited | packing | m_p [g] | mode | P4: a_f → a_p | drop [dB] | "
            "P5: a_f → a_p | drop [dB] | P6: a_f → a_p | drop [%] | drop [dB] | "
            "Δa/m_p at P6 [(m/s²)/(N·kg)] | Γ at P6 peak | η_bed at P6 peak |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    figures = []
    for s in plan.frf_sets:
        res = run.frf[s.key]
        write_frf(out / s.key, res)
        for mode in (1, 2, 3):
            pk = {p.point: p for p in res.peaks if p.mode == mode}
            if 6 in pk:
                d = res.diagnostic(mode, 6)
                cells = []
                for point in (4, 5, 6):
                    cells.append(f"{pk[point].a_f:.1f} → {pk[point].a_p:.2f}")
                    if point == 6:
                        cells.append(f"{pk[point].reduction_percent:.1f}")
                    cells.append(f"{pk[point].reduction_db:.1f}")
                text.append(f"| {s.name} | {s.excited} | {s.packing:g} | "
                            f"{1000 * res.total_particle_mass:.1f} | {mode} | "
                            + " | ".join(cells) + f" | {pk[6].delta_a_per_mass:.0f} | "
                            f"{d.gamma:.2f} | {eta_against_bounds(d.eta_bed)} |")
        figures += [f"![FRF {s.name} {s.excited} {s.packing:g}]({s.key}/frf.png)", "",
                    f"*Inertance at P1…P6, {s.case.describe()}, harmonic balance. Data: "
                    f"[{s.key}/frf.csv]({s.key}/frf.csv), "
                    f"[summary.json]({s.key}/summary.json).*", ""]
    return "\n".join(text + [""] + figures)


def _cosim_check_section(run: PaperRun, out: Path) -> str:
    """Files and report text of the stepped sine (FMU) vs harmonic balance check."""
    plan = run.plan
    cos, hb = run.cosim_check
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
    finish_figure(fig, folder / "cosim_check.png")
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


#: The studied value's column heading, with its unit.
STUDY_LABELS = {"packing": "packing ratio α_p [–]", "density": "ρ_p [kg/m³]",
                "aspect": "D/h [–]"}


def _value_text(kind: str, value: float) -> str:
    """A studied value as the table prints it: densities as whole kg/m³."""
    return f"{value:.0f}" if kind == "density" else f"{value:.3g}"


def _studies_section(run: PaperRun, out: Path) -> str:
    plan = run.plan
    text = ["## Parameter studies (paper Figs. 11–13)", "",
            "Resonance peaks of the first modes at P6, without powder (a_f) and with it "
            "(a_p), each refined to its maximum; harmonic balance followed upward from "
            "below the resonance, as a stepped sine does.", ""]
    for kind in STUDY_KINDS:
        name = f"study_{kind}"
        study = run.studies[kind]
        for w in study.skipped:
            _progress(f"warning: {w}")
        write_study(out / name, study, plan.tungsten)
        label = STUDY_LABELS[kind]
        text += [f"### {kind}", "", f"| {label} | mode | m_p [g] | a_f [(m/s²)/N] | "
                 "a_p [(m/s²)/N] | f at a_p [Hz] | drop [%] | drop [dB] | Δa [(m/s²)/N] | "
                 "Δa/m_p [(m/s²)/(N·kg)] |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in study.rows:
            p = r.peak
            text.append(f"| {_value_text(kind, r.value)} | {p.mode} | "
                        f"{1000 * p.particle_mass:.1f} | {p.a_f:.2f} | {p.a_p:.3f} | "
                        f"{p.frequency_loaded:.3f} | {p.reduction_percent:.2f} | "
                        f"{p.reduction_db:.2f} | {p.delta_a:.2f} | "
                        f"{p.delta_a_per_mass:.0f} |")
        for w in study.skipped:
            text.append(f"\n*Skipped: {w}.*")
        text += ["", f"![study {kind}]({name}/study.png)", "",
                 f"*Study of {kind}, {plan.tungsten.describe()}. Data: "
                 f"[{name}/study.csv]({name}/study.csv).*", ""]
    return "\n".join(text)


def _findings_section(run: PaperRun, out: Path) -> str:
    plan = run.plan
    text = ["## The paper's findings against the model", "",
            "| finding (paper section 4) | model, mode 1 at P6 | reproduced? |",
            "|---|---|---|"]
    for finding, model, yes in findings(run.studies):
        text.append(f"| {finding} | {model} | {'yes' if yes else 'no'} |")
    peaks = sorted(run.studies["packing"].of_mode(1), key=lambda r: r.value)
    validity = [validity_at_peak(plan.tungsten.with_options(packing_ratio=r.value),
                                 r.hole_speeds, r.peak.frequency_loaded) for r in peaks]
    holes = ", ".join(sorted({f"{v.hole} (x = {plan.tungsten.holes[v.hole - 1].position:g}"
                              " m)" for v in validity}))
    solid = plan.tungsten.damper.packing_definition == 0
    text += ["", f"Where the model leaves its validity (the hole that moves most, hole "
             f"{holes}, at the loaded mode-1 peak of each packing ratio; series accurate to "
             "~5 % for x ≤ 1; η_bed = c/(m_p ω) at most 0.5 for any dashpot on a free mass "
             "and 4/π for a perfectly plastic bed; Γ = Vω/g below 1: a real bed rests on "
             "the bottom; a solid fraction above random close packing "
             f"{RANDOM_CLOSE_PACKING} is not a loose powder):", "",
             "| packing | V [m/s] | Γ | x_c | x_f | clamped | η_bed | above RCP |",
             "|---|---|---|---|---|---|---|---|"]
    for row, v in zip(peaks, validity):
        above = solid and row.value > RANDOM_CLOSE_PACKING
        text.append(f"| {row.value:g} | {v.V:.4f} | {v.gamma:.2f} | "
                    f"{v.x_c:.3f} | {v.x_f:.3f} | {'yes' if v.clamped else 'no'} | "
                    f"{eta_against_bounds(v.eta_bed)} | {'yes' if above else 'no'} |")
    return "\n".join(text + [""])


def _readings_section(run: PaperRun, out: Path) -> str:
    """The four findings under both readings of the packing ratio, side by side."""
    plan = run.plan
    fill_default = plan.tungsten.damper.packing_definition == 1
    main, other = findings(run.studies), findings(run.readings)
    solid, fill = (other, main) if fill_default else (main, other)
    yes = lambda rows: sum(r[2] for r in rows)      # noqa: E731
    chosen = "fill ratio (packing_definition = 1)" if fill_default \
        else "solid fraction (packing_definition = 0)"
    text = ["## Two readings of the packing ratio", "",
            "The paper calls α_p a \"mass packing ratio\" and a \"filling ratio\" and uses "
            "values up to 0.9, above random close packing. Read as the solid fraction of the "
            "hole (packing_definition = 0, the paper's equations as printed) or as the fill "
            "ratio of a bed at bulk packing φ_b = "
            f"{plan.tungsten.damper.bulk_packing:g} (packing_definition = 1), mode 1 "
            "at P6:", "",
            "| finding | solid fraction: model | reproduced? | fill ratio: model | reproduced? |",
            "|---|---|---|---|---|"]
    for (finding, a, ya), (_, b, yb) in zip(solid, fill):
        text.append(f"| {finding} | {a} | {'yes' if ya else 'no'} | {b} | "
                    f"{'yes' if yb else 'no'} |")
    text += ["", f"The solid-fraction reading reproduces {yes(solid)} of the four findings, the "
             f"fill-ratio reading {yes(fill)}. This run uses the {chosen}"
             + (", the paper's reading, which no other reproduces more of." if not fill_default
                and yes(solid) >= yes(fill) else "."), ""]
    return "\n".join(text)


def _bed_section(run: PaperRun, out: Path) -> str:
    """The packing study with the bouncing bed beside the paper's model, and the
    bed's eta_bed over Gamma and headspace."""
    plan = run.plan
    paper = sorted(run.studies["packing"].of_mode(1), key=lambda r: r.value)
    bed = {r.value: r for r in run.bed_packing.of_mode(1)}
    text = ["## How far to trust a prediction: the bouncing bed beside the paper's model", "",
            "bed_model = 1 treats the powder as one rigid body under gravity that rests on the "
            "bottom, lifts off when the wall's downward acceleration exceeds g, flies, and "
            "strikes the bottom or the lid (here plastic, e_b = "
            f"{plan.tungsten.damper.bed_restitution:g}). Its dissipation is bounded "
            "by the bed's inertia. Mode 1 at P6, the packing study under both models:", "",
            "| packing | headspace [mm] | a_p paper | Δa paper | a_p bed | Δa bed | Γ at the bed's "
            "peak | η_bed bed |", "|---|---|---|---|---|---|---|---|"]
    for r in paper:
        b = bed.get(r.value)
        if b is None:
            continue
        case = plan.tungsten.with_options(packing_ratio=r.value, bed_model=1)
        v = validity_at_peak(case, b.hole_speeds, b.peak.frequency_loaded)
        hs = headspace(case.dampers[0])
        text.append(f"| {r.value:g} | {1000 * hs:.2f} | {r.peak.a_p:.2f} | "
                    f"{r.peak.delta_a:.1f} | {b.peak.a_p:.2f} | {b.peak.delta_a:.1f} | "
                    f"{v.gamma:.1f} | {eta_against_bounds(v.eta_bed)} |")
    rows = run.bed_map
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for packing, hs, etas in rows:
        ax.plot(MAP_GAMMAS, np.maximum(etas, 1e-4), "o-", label=f"headspace {1000 * hs:.1f} mm")
    ax.axhline(ETA_FREE_MASS, color="C3", ls="--", label="0.5: a free mass on any dashpot")
    ax.axhline(ETA_PLASTIC_IMPACT, color="C3", ls=":", label="4/π: a plastic bed")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Γ = V ω / g [–]")
    ax.set_ylabel("η_bed = c / (m_p ω) [–]")
    ax.set_title("Bouncing bed at 12 Hz, tungsten, 10 × 12 mm hole, e_b = 0", fontsize=10)
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7)
    finish_figure(fig, out / "bed_map" / "bed_map.png")
    write_csv(out / "bed_map" / "bed_map.csv", ["packing", "headspace"] +
              [f"eta_at_gamma_{g:.3g}" for g in MAP_GAMMAS],
              [[pk, hs, *etas] for pk, hs, etas in rows])
    text += ["", "The bed's η_bed over Γ and the headspace (its describing function, "
             "12 Hz): it dissipates nothing below Γ = 1, little just above, and never more than "
             "4/π; a single rigid body is very sensitive to the headspace.", "",
             "![bed map](bed_map/bed_map.png)", "",
             "*Data: [bed_map/bed_map.csv](bed_map/bed_map.csv).*", ""]
    return "\n".join(text)


SECTIONS = (_headline_section, _reading_section, _free_section, _frf_section,
            _cosim_check_section, _studies_section, _findings_section, _readings_section,
            _bed_section)


def write_paper(out: Path, run: PaperRun) -> Path:
    """Every section's files in ``out``, then report.md; returns the report's path.

    An earlier run's report.md is removed first, so that a run killed while it
    writes never leaves a folder of this run's files under another run's report
    (a folder without report.md is incomplete).

    Parameters
    ----------
    out : path
        The results folder [-]; made if missing.
    run : PaperRun
        What :func:`beam_host.experiments.paper.compute_paper` returned.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report_path = out / "report.md"
    report_path.unlink(missing_ok=True)
    plan, case = run.plan, run.plan.tungsten
    sections = [build(run, out) for build in SECTIONS]
    head = ["# NOPD particle damping: the paper's cases", "",
            f"Case: {case.describe()}; beam {case.beam.length:g} m × "
            f"{case.beam.width:g} m × {case.beam.thickness:g} m, ζ0 = {case.zeta:g}. "
            f"{'Quick run (coarse sweeps, short records). ' if plan.quick else ''}"
            f"Computed in {run.elapsed:.0f} s.", "",
            "Units: accelerations m/s², inertance (m/s²)/N, masses as stated. Assumptions "
            "and methods: docs/host.md, docs/damper-model.md, docs/validation.md.", ""]
    with atomic_path(report_path) as tmp:
        tmp.write_text("\n".join(head + sections) + "\n")
    return report_path


def run_paper(case: Case, out: Path, quick: bool = False, runtime=None) -> Path:
    """Run the paper's set (:func:`compute_paper`) and write its files and report.md
    into ``out`` (:func:`beam_host.reports.paper_report.write_paper`); return the report's
    path. An old report.md is removed first, so that an interrupted run has none.

    Parameters
    ----------
    case : Case
        The user's case (the tungsten set unless it has none).
    out : path
        The results folder [-]; made if missing.
    quick : bool
        Coarse sweeps and short records.
    runtime : Runtime, optional
        The dampers, the FMU and where the jobs run (default: serially here).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").unlink(missing_ok=True)
    return write_paper(out, compute_paper(case, quick, runtime))
