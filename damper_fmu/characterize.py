"""Characterise the FMU in isolation: c_eq over velocity amplitude x frequency.

For every grid point the FMU instance is reset, initialised with the given
parameters in envelope mode, and driven through fmpy with
v(t) = V sin(2 pi f t) for one period of 64 steps; the outputs after that
period are recorded. For a sampled sine over a whole period the envelope
estimate is exactly V, so the table is c_eq(V, f) as the FMU computes it.
"""

from __future__ import annotations

import math
from pathlib import Path

from .model import DamperParameters
from .results import save_figure, write_csv

COLUMNS = ["frequency", "velocity_amplitude", "damping", "damping_bottom", "damping_lateral",
           "in_validity"]
STEPS_PER_PERIOD = 64


def geomspace(lo: float, hi: float, n: int) -> list:
    if n == 1:
        return [lo]
    return [lo * (hi / lo) ** (k / (n - 1)) for k in range(n)]


def characterize(fmu_path: Path, frequencies: list, amplitudes: list,
                 parameters: dict | None = None, progress=None) -> list:
    """Drive the FMU over the grid; return rows in the order of :data:`COLUMNS`.

    Parameters
    ----------
    fmu_path : Path
        The ParticleDamper FMU.
    frequencies : list of float
        f [Hz], each > 0.
    amplitudes : list of float
        V [m/s], each >= 0.
    parameters : dict, optional
        FMU parameters other than the defaults (validated before the run).
    """
    from .fmi import ExtractedFmu, FmuInstance

    params = dict(parameters or {})
    params.update(amplitude_mode=0, frequency_source=0)
    DamperParameters(**params)       # fail early, with the field named
    rows = []
    with ExtractedFmu(fmu_path) as fmu, FmuInstance(fmu, "characterize") as inst:
        for f in frequencies:
            for amp in amplitudes:
                inst.reset()
                inst.initialize(0.0, frequency=f, **params)
                h = 1.0 / (f * STEPS_PER_PERIOD)
                for n in range(STEPS_PER_PERIOD):
                    t = n * h
                    inst.set(velocity=amp * math.sin(2.0 * math.pi * f * t))
                    inst.step(t, h)
                rows.append([f, amp] + inst.get(*COLUMNS[2:]))
                if progress is not None:
                    progress.update(1)
    return rows


def plot(rows: list, path: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    freqs = sorted({r[0] for r in rows})
    cmap = plt.get_cmap("viridis")
    for i, f in enumerate(freqs):
        pts = [r for r in rows if r[0] == f and r[1] > 0]
        color = cmap(i / max(len(freqs) - 1, 1))
        ax.plot([r[1] for r in pts], [max(r[2], 1e-12) for r in pts], "-", color=color,
                label=f"{f:.3g} Hz")
        bad = [r for r in pts if r[5] < 0.5]
        ax.plot([r[1] for r in bad], [max(r[2], 1e-12) for r in bad], "o", mfc="none",
                color=color)
    ax.plot([], [], "o", mfc="none", color="grey", label="outside series validity")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("velocity amplitude V [m/s]")
    ax.set_ylabel("equivalent damping c_eq [N s/m]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path


def run(fmu_path: Path, out: Path, frequencies: list, amplitudes: list,
        parameters: dict) -> tuple:
    """Characterise and write ``characterization.csv`` and ``characterization.png``."""
    from tqdm import tqdm

    with tqdm(total=len(frequencies) * len(amplitudes), desc="characterize",
              unit="point") as bar:
        rows = characterize(fmu_path, frequencies, amplitudes, parameters, progress=bar)
    csv_path = write_csv(out / "characterization.csv", COLUMNS, rows)
    label = ", ".join(f"{k}={v}" for k, v in parameters.items()) or "default parameters"
    png = plot(rows, out / "characterization.png",
               f"ParticleDamper FMU in isolation ({label})")
    return csv_path, png
