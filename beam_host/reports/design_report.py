"""The design command's files: pareto.csv, pareto.png, best.toml, design.json.

Everything here reads a :class:`beam_host.design.search.DesignResult`; nothing is
computed again.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import atomic_path, write_csv, write_json

from beam_host.design.search import DesignResult, pick
from beam_host.reports.plots import finish_figure, pyplot
from beam_host.experiments.reading import MODEL_NAMES

__all__ = ["pareto_columns", "pareto_rows", "write_design"]


def pareto_columns(result: DesignResult) -> list:
    """pareto.csv's header: the design variables by name, added_mass [kg], then per
    target mode k peak_mode<k> [(m/s²)/N], frequency_mode<k> [Hz], gamma_mode<k>,
    eta_bed_mode<k>, and valid (1/0) with the reasons a design is not."""
    cols = result.space.names + ["added_mass"]
    for k in result.settings.modes:
        cols += [f"peak_mode{k}", f"frequency_mode{k}", f"gamma_mode{k}", f"eta_bed_mode{k}"]
    return cols + ["valid", "invalid_because"]


def _row(result: DesignResult, ev) -> list:
    row = [ev.design[n] for n in result.space.names] + [ev.objectives[0]]
    for j in range(len(result.settings.modes)):
        row += [ev.objectives[1 + j], ev.extra["frequency"][j], ev.extra["gamma"][j],
                ev.extra["eta_bed"][j]]
    return row + [int(ev.extra["valid"]), ev.extra["why"]]


def pareto_rows(result: DesignResult) -> list:
    """The front's rows in pareto.csv's columns, lightest first."""
    return [_row(result, ev) for ev in result.front]


def _summary(result: DesignResult, ev) -> dict:
    modes = result.settings.modes
    return dict(design=ev.design, added_mass=ev.objectives[0],
                peaks={f"mode{k}": ev.objectives[1 + j] for j, k in enumerate(modes)},
                frequencies={f"mode{k}": ev.extra["frequency"][j] for j, k in enumerate(modes)},
                gamma={f"mode{k}": ev.extra["gamma"][j] for j, k in enumerate(modes)},
                eta_bed={f"mode{k}": ev.extra["eta_bed"][j] for j, k in enumerate(modes)},
                valid=ev.extra["valid"], invalid_because=ev.extra["why"])


def pareto_figure(path: Path, result: DesignResult, chosen, label: str) -> Path:
    """Peak against added mass, one curve per target mode: the front's designs,
    the case's own layout (a star) and the picked design (a ring)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    front = result.front
    for j, k in enumerate(result.settings.modes):
        mass = [1000 * ev.objectives[0] for ev in front]
        peak = [ev.objectives[1 + j] for ev in front]
        invalid = [i for i, ev in enumerate(front) if not ev.extra["valid"]]
        # the front's designs, and the lowest peak any of them reaches at or below
        # each mass (with several objectives a design's other peaks also count)
        order = np.argsort(mass)
        line, = ax.semilogy([mass[i] for i in order], np.minimum.accumulate(
            [peak[i] for i in order]), "-", drawstyle="steps-post",
            label=f"mode {k}: lowest peak for the mass")
        ax.semilogy(mass, peak, "o", ms=4, color=line.get_color(),
                    label=f"mode {k}: Pareto-front designs")
        if invalid:
            ax.semilogy([mass[i] for i in invalid], [peak[i] for i in invalid], "x",
                        color=line.get_color(), ms=7,
                        label=f"mode {k}: outside the model's validity")
        ref = result.reference
        ax.semilogy([1000 * ref.objectives[0]], [ref.objectives[1 + j]], "*", ms=13,
                    color=line.get_color(), label=f"mode {k}: the case's layout")
        ax.semilogy([1000 * chosen.objectives[0]], [chosen.objectives[1 + j]], "o", ms=12,
                    mfc="none", color=line.get_color(), label=f"mode {k}: {label} (best.toml)")
    if result.settings.mass_budget is not None:
        ax.axvline(1000 * result.settings.mass_budget, color="0.5", ls=":",
                   label="mass budget")
    ax.set_xlabel("added mass Σ m_p [g]")
    ax.set_ylabel(f"peak |H| at {result.case.excite_name} [(m/s²)/N]")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7)
    model = MODEL_NAMES[result.case.bed_model]
    return finish_figure(fig, path, f"Designs at {result.settings.force:g} N ({model}): "
                         f"{len(front)} on the front of {result.evaluations} evaluated")


def write_design(out: Path, result: DesignResult, how: str = "knee") -> list:
    """pareto.csv, pareto.png, best.toml (the picked design, a complete case) and
    design.json in ``out``; returns their paths.

    Parameters
    ----------
    out : path
        The folder; made if missing.
    result : DesignResult
        :func:`beam_host.design.search.run_design`'s result (masses in kg, peaks in
        (m/s²)/N).
    how : str
        best.toml's design (:func:`beam_host.design.search.pick`): "knee", "lightest",
        "mode<K>" or a row number of pareto.csv.
    """
    out = Path(out)
    chosen = pick(result, how)
    row = result.front.index(chosen) + 1
    paths = [write_csv(out / "pareto.csv", pareto_columns(result), pareto_rows(result))]
    paths.append(pareto_figure(out / "pareto.png", result, chosen, how))
    summary = _summary(result, chosen)
    peaks = ", ".join(f"mode {k[4:]} {v:.4g}" for k, v in summary["peaks"].items())
    header = (f"# Design picked by --pick {how} (pareto.csv row {row}): added mass "
              f"{1000 * summary['added_mass']:.4g} g; peaks at {result.case.excite_name} "
              f"[(m/s²)/N]: {peaks}; {'valid' if summary['valid'] else summary['invalid_because']}\n")
    with atomic_path(out / "best.toml") as tmp:
        tmp.write_text(header + result.best_toml(chosen))
    paths.append(out / "best.toml")
    s = result.settings
    paths.append(write_json(out / "design.json", dict(
        settings=dict(modes=list(s.modes), force=s.force, mass_budget=s.mass_budget,
                      sweep_points=s.sweep_points, bed_model=result.case.bed_model,
                      excitation_point=result.case.excite_name, space=result.space.to_table(),
                      variables=result.space.names),
        seed=result.seed, population=result.population,
        evaluations=dict(total=result.evaluations, computed=result.computed,
                         reused=result.reused, on_front=len(result.front)),
        reference=_summary(result, result.reference),
        picked=dict(how=how, row=row, **summary),
        history=[dict(design=ev.design, objectives=list(ev.objectives),
                      constraints=list(ev.constraints), feasible=ev.feasible)
                 for ev in result.history])))
    return paths
