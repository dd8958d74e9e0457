"""Figures: titles, axis labels with units and legends on every plot."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from damper_fmu.tools.figures import finish_figure, pyplot


def _log_ticks(ax) -> None:
    """A log axis's minor ticks at 2 and 5 of each decade, unlabelled: the default
    eight a decade, each a text to lay out, make a six-panel FRF figure take
    seconds to draw."""
    from matplotlib.ticker import LogLocator, NullFormatter

    ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _panels(plt, count: int):
    """A figure with one panel per measurement point (two columns, filled by column)."""
    rows = max(1, math.ceil(count / 2))
    fig, axes = plt.subplots(rows, 2, figsize=(11, 8 * rows / 3), sharex=True, squeeze=False)
    panels = list(axes.T.flat)
    for ax in panels[count:]:
        ax.set_visible(False)
    return fig, axes, panels[:count]


def free_vibration_figure(path: Path, empty, loaded, title: str) -> Path:
    """Acceleration at the measurement points over time, empty and loaded."""
    plt = pyplot()
    names = loaded.point_names
    fig, axes, panels = _panels(plt, len(names))
    for i, ax in enumerate(panels):
        ax.plot(empty.time, empty.acceleration[:, i], color="0.6", lw=0.8,
                label="empty (holes, no powder)")
        ax.plot(loaded.time, loaded.acceleration[:, i], color="C0", lw=0.8,
                label="loaded (powder)")
        ax.set_title(names[i], fontsize=10)
        ax.set_ylabel("acceleration [m/s²]")
        ax.grid(alpha=0.3)
        # scale to the response, not to the release transient of the stiff modes
        later = empty.time > 0.05 * empty.time[-1]
        top = max(np.max(np.abs(empty.acceleration[later, i])),
                  np.max(np.abs(loaded.acceleration[later, i])))
        if top > 0:
            ax.set_ylim(-1.3 * top, 1.3 * top)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8, loc="upper right")
    return finish_figure(fig, path, title + "\n(axes scaled to the response after the first "
                         "5 % of the record)", title_size=10,
                         margins=dict(PANEL_MARGINS, top=0.89))


def decay_figure(path: Path, result) -> Path:
    """Damping ratio against amplitude, cycle by cycle, empty and loaded (a
    :class:`beam_host.experiments.free.FreeResult`'s ``zeta_vs_amplitude``), with the
    one-exponential averages."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, color, average in (("empty", "0.5", result.zeta_empty),
                                 ("loaded", "C0", result.zeta_loaded)):
        curve = np.asarray(result.zeta_vs_amplitude[name]).reshape(-1, 2)
        ax.semilogx(curve[:, 0], curve[:, 1], ".-", color=color, ms=3, lw=0.8,
                    label=f"{name}: per cycle")
        ax.axhline(average, color=color, ls=":", lw=1,
                   label=f"{name}: one exponential, ζ = {average:.4f}")
    ax.set_xlabel(f"first-mode acceleration amplitude at {result.decay_point} [m/s²]")
    ax.set_ylabel("damping ratio ζ (per-cycle log decrement)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Free decay: damping against amplitude\n({result.case})", fontsize=9)
    return finish_figure(fig, path)


#: Where a figure's panels sit when they are one per measurement point (11 in wide,
#: two columns): room for the y labels and tick labels left of each column, and
#: for the title (:func:`finish_figure` then skips ``tight_layout``'s extra draw).
PANEL_MARGINS = dict(left=0.075, right=0.985, bottom=0.07, top=0.91, wspace=0.2, hspace=0.25)

#: Labels of the refined peaks' markers on FRF figures.
EMPTY_PEAK_LABEL = "empty: refined peaks"
LOADED_PEAK_LABEL = "loaded: refined peaks"


def frf_figure(path: Path, frequency, mag_empty, mag_loaded, point_names, title: str,
               peaks=()) -> Path:
    """Inertance magnitude at the measurement points, log scale, empty and loaded,
    with each refined peak of ``peaks`` (:class:`beam_host.solvers.peaks.Peak`) marked
    where it is, not where the grid has it (a lightly damped peak is far above
    the grid's points)."""
    plt = pyplot()
    fig, axes, panels = _panels(plt, len(point_names))
    for i, ax in enumerate(panels):
        ax.semilogy(frequency, np.maximum(mag_empty[:, i], 1e-12), color="0.5", lw=1,
                    label="empty (holes, no powder)")
        ax.semilogy(frequency, np.maximum(mag_loaded[:, i], 1e-12), color="C3", lw=1,
                    label="loaded (powder)")
        mine = [p for p in peaks if p.point == i + 1]
        if mine:
            ax.semilogy([p.frequency_empty for p in mine], [p.a_f for p in mine], "v",
                        color="0.3", ms=5, label=EMPTY_PEAK_LABEL)
            ax.semilogy([p.frequency_loaded for p in mine], [p.a_p for p in mine], "v",
                        color="C3", ms=5, mfc="none", label=LOADED_PEAK_LABEL)
        ax.set_title(point_names[i], fontsize=10)
        ax.set_ylabel("|H| [(m/s²)/N]")
        _log_ticks(ax)
        ax.grid(which="both", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=8)
    return finish_figure(fig, path, title, margins=PANEL_MARGINS)
