"""The files of ``python -m beam_host study``: study.csv and study.png from
:func:`beam_host.experiments.studies.run_study`'s :class:`~beam_host.experiments.studies.StudyResult` (the
computation is :mod:`beam_host.experiments.studies`)."""

from __future__ import annotations

from pathlib import Path

from beam_host.files import write_csv

from beam_host.case import Case
from beam_host.experiments.studies import LABELS, STUDY_COLUMNS, StudyResult
from beam_host.reports.plots import finish_figure, pyplot

__all__ = ["write_study", "study_figure"]


def write_study(out: Path, result: StudyResult, case: Case) -> list:
    """study.csv and study.png in ``out``; returns their paths.

    Parameters
    ----------
    out : path
        The folder; made if missing.
    result : StudyResult
        What :func:`run_study` returned (a_f, a_p in (m/s²)/N, masses in kg).
    case : Case
        The case studied (for the title).
    """
    out = Path(out)
    paths = [write_csv(out / "study.csv", STUDY_COLUMNS,
                       [[r[c] for c in STUDY_COLUMNS] for r in result.table()])]
    what = {"packing": "packing ratio", "density": "particle density at packing 0.9",
            "aspect": "hole D/h at constant volume, packing and particle mass"}[result.kind]
    paths.append(study_figure(out / "study.png", result,
                              f"Study of the {what}: peaks at {result.point_name} "
                              f"({case.particle_set}, harmonic balance)"))
    return paths


def study_figure(path, result: StudyResult, title: str):
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for mode in result.modes():
        sel = [r.peak for r in result.of_mode(mode)]
        x = [r.value for r in result.of_mode(mode)]
        line, = ax1.semilogy(x, [p.a_p for p in sel], "o-", label=f"mode {mode}: a_p")
        ax1.semilogy(x, [p.a_f for p in sel], ":", color=line.get_color(),
                     label=f"mode {mode}: a_f (no powder)")
        ax2.plot(x, [p.reduction_db for p in sel], "o-", label=f"mode {mode}")
    ax1.set_ylabel("peak |H| [(m/s²)/N]")
    ax2.set_ylabel("peak drop 20 log10(a_f / a_p) [dB]")
    for ax in (ax1, ax2):
        ax.set_xlabel(LABELS[result.kind])
        ax.grid(which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return finish_figure(fig, path, title)
