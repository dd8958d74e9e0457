"""Figures, for both packages: matplotlib without a display, and one way to finish
a figure (its title, its layout, an atomic save, closed so that a long run leaves
none open). matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

from pathlib import Path

from damper_fmu.tools.results import atomic_path

__all__ = ["pyplot", "finish_figure"]


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    # titles just above the axes: no figure here has tick labels on top, and the
    # automatic placement measures every axis's ticks at each draw (a fifth of an
    # FRF figure's time)
    matplotlib.rcParams["axes.titley"] = 1.0
    import matplotlib.pyplot as plt

    return plt


def finish_figure(fig, path: Path, title: str | None = None, dpi: int = 110,
                  title_size: float | None = None, margins: dict | None = None) -> Path:
    """Give ``fig`` its overall title (if any), lay it out, save it atomically to
    ``path`` (format from its suffix) and close it.

    Parameters
    ----------
    fig : matplotlib Figure
    path : path
        The file; its suffix gives the format (png, pdf, svg).
    title : str, optional
        The figure's title.
    dpi : int
        Resolution [dots per inch].
    title_size : float, optional
        The title's font size [pt].
    margins : dict, optional
        ``subplots_adjust``'s arguments, placing the panels instead of
        ``tight_layout`` (which draws the whole figure once more to measure it).
    """
    plt = pyplot()
    path = Path(path)
    if title is not None:
        fig.suptitle(title, fontsize=title_size)
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(**margins)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), dpi=dpi)
    plt.close(fig)
    return path
