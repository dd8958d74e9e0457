"""The DEM table's figures: η against Γ beside the closed forms (``dem.png``) and
the convergence in grain size (``convergence.png``)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from damper_fmu.component.bed import describing_function
from damper_fmu.component.model import DamperParameters, evaluate, particle_mass
from damper_fmu.tools.figures import finish_figure, pyplot

__all__ = ["dem_figure", "convergence_figure"]


def _error(row: list) -> float:
    """A table row's error bar: its statistical, coarse-graining and modulus errors."""
    return sum(x for x in row[6:9] if x != "")


def _eta_axes(ax, label: str):
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel(label)
    ax.set_ylabel("η = c / (m_p ω) [–]")
    ax.grid(which="both", alpha=0.3)


def dem_figure(path: Path, p: DamperParameters, rows: list) -> Path:
    """η = c/(m_p ω) against Γ: the table's points (error bars: statistical plus
    coarse-graining), the paper's model and the bouncing bed at the same V and f."""
    fig, ax = _figure()
    m = particle_mass(p)
    for f in sorted({r[0] for r in rows}):
        sel = sorted((r for r in rows if r[0] == f), key=lambda r: r[2])
        w = 2 * math.pi * f
        g = [r[2] for r in sel]
        err = [_error(r) / (m * w) for r in sel]
        line = ax.errorbar(g, [r[3] / (m * w) for r in sel], err, fmt="o-", ms=4,
                           capsize=2, label=f"DEM, {f:g} Hz")
        color = line[0].get_color()
        ax.plot(g, [evaluate(p, r[1], f).total / (m * w) for r in sel], ":", color=color,
                label=f"paper's model, {f:g} Hz")
        bed = replace(p, bed_model=1)
        ax.plot(g, [-describing_function(bed, r[1], f).real / (m * w) for r in sel], "--",
                color=color, label=f"bouncing bed, {f:g} Hz")
    _eta_axes(ax, "Γ = V ω / g [–]")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path, "The powder by DEM against the closed forms")


def convergence_figure(path: Path, p: DamperParameters, sizes: dict, rows: list) -> Path:
    """η against d/D at every point, with the extrapolated value at the powder's d/D
    (error bar: statistical plus coarse-graining)."""
    fig, ax = _figure()
    m = particle_mass(p)
    x0 = p.particle_diameter / p.hole_diameter
    table = {(r[0], r[1]): r for r in rows}
    for (f, v), done in sorted(sizes.items()):
        w = 2 * math.pi * f
        ds = sorted(done)
        line = ax.errorbar([d / p.hole_diameter for d in ds],
                           [done[d].damping / (m * w) for d in ds],
                           [done[d].std_error / (m * w) for d in ds], fmt="o-", ms=3,
                           capsize=2, label=f"{f:g} Hz, Γ {v * w / p.gravity:.2g}")
        r = table[(f, v)]
        ax.errorbar([x0], [r[3] / (m * w)], [_error(r) / (m * w)], fmt="s",
                    ms=4, capsize=3, color=line[0].get_color())
    ax.axvline(x0, color="k", lw=0.8, ls=":")
    _eta_axes(ax, "d / D (grain over hole diameter) [–]")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path, "Convergence in grain size (squares: extrapolated)")


def _figure():
    return pyplot().subplots(figsize=(7.5, 4.6))


def _save(fig, path: Path, title: str) -> Path:
    return finish_figure(fig, path, title, dpi=110)
