"""The files of ``python -m beam_host random``: random.csv, random.json and random.png
from a :class:`beam_host.random_vibration.response.RandomResult` (the computation is
:mod:`beam_host.random_vibration.response`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.random_vibration.response import RandomResult
from beam_host.files import write_csv, write_json
from beam_host.reports.plots import PANEL_MARGINS, _log_ticks, _panels, finish_figure, pyplot

__all__ = ["write_random", "random_summary", "random_figure"]


def random_summary(result: RandomResult) -> dict:
    """random.json's content (interfaces.md, round 4)."""
    spread = result.seed_spread
    rms = {name: {"empty": float(result.rms_empty[i]), "loaded": float(result.rms_loaded[i]),
                  "reduction_percent": float(result.reduction_percent[i]),
                  "reduction_db": float(result.reduction_db[i]),
                  "seed_spread": None if spread is None else float(spread[i])}
           for i, name in enumerate(result.point_names)}
    # one number: the largest relative SD of a point's loaded RMS over the seeds
    return {"rms": rms, "method": result.method, "seeds": result.seeds,
            "rms_seed_spread": None if spread is None else float(np.max(spread)),
            "band": list(result.band), "input": result.input, "psd": result.source,
            "iterations": result.iterations, "duration": result.duration,
            "step": result.step, "resolution": result.resolution,
            "rms_broadband": None if result.broadband_loaded is None else
            {name: {"empty": float(result.broadband_empty[i]),
                    "loaded": float(result.broadband_loaded[i])}
             for i, name in enumerate(result.point_names)},
            "hole_velocity_rms": [None if not np.isfinite(v) else float(v)
                                  for v in result.hole_rms],
            "units": {"rms": "m/s2", "psd": "(m/s2)2/Hz", "frequency": "Hz"}}


def random_figure(path: Path, result: RandomResult) -> Path:
    """The response PSDs at the measurement points, empty and loaded, log-log."""
    plt = pyplot()
    fig, axes, panels = _panels(plt, len(result.point_names))
    for i, ax in enumerate(panels):
        ax.loglog(result.frequency, np.maximum(result.psd_empty[:, i], 1e-30), color="0.5",
                  lw=1, label=f"empty, RMS {result.rms_empty[i]:.3g} m/s²")
        ax.loglog(result.frequency, np.maximum(result.psd_loaded[:, i], 1e-30), color="C3",
                  lw=1, label=f"loaded, RMS {result.rms_loaded[i]:.3g} m/s²")
        ax.set_title(f"{result.point_names[i]}: {result.reduction_db[i]:.2f} dB", fontsize=10)
        ax.set_ylabel("PSD [(m/s²)²/Hz]")
        _log_ticks(ax)
        ax.grid(which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    how = "statistical linearisation" if result.method == "linearized" else \
        f"time domain, {result.seeds} seed(s), Welch at {result.resolution:.3g} Hz"
    return finish_figure(fig, path, f"Random response ({result.input} input, {how})",
                         margins=PANEL_MARGINS)


def write_random(out: Path, result: RandomResult) -> list:
    """random.csv (``frequency``, ``psd_<point>_empty``, ``psd_<point>_loaded``),
    random.json and random.png.

    Parameters
    ----------
    out : path
        The folder [-]; made if missing.
    result : RandomResult
        What :func:`beam_host.random_vibration.response.compute_random` returned
        (RMS [m/s²], PSDs [(m/s²)²/Hz], frequency [Hz]).
    """
    out = Path(out)
    header = ["frequency"] + [f"psd_{n}_{c}" for n in result.point_names
                              for c in ("empty", "loaded")]
    columns = [result.frequency]
    for i in range(len(result.point_names)):
        columns += [result.psd_empty[:, i], result.psd_loaded[:, i]]
    return [write_csv(out / "random.csv", header, np.column_stack(columns)),
            write_json(out / "random.json", random_summary(result)),
            random_figure(out / "random.png", result)]
