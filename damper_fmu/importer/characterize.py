"""Characterise the FMU in isolation: c_eq and eta_bed over velocity amplitude x frequency.

For every grid point the FMU instance is reset, initialised with the given
parameters in envelope mode, and driven through fmpy with
v(t) = V sin(2 pi f t); the outputs after the last period are recorded. The
paper's model needs one period of 64 steps: for a sampled sine over a whole
period the envelope estimate is exactly V, so the table is c_eq(V, f) as the
FMU computes it. The bouncing bed (bed_model 1) is driven 12 periods of 128
steps, so that its transient has died; its damping is the dashpot that
dissipates the last period's impact losses. Each row also gives the bed-inertia
ratio eta_bed = c / (m_p 2 pi f) and Gamma = V 2 pi f / g; the plot sets
eta_bed against its bounds, 0.5 (a free mass on any dashpot) and 4/pi (a
perfectly plastic bed).
"""

from __future__ import annotations

import math
from pathlib import Path

from damper_fmu.component.model import ETA_FREE_MASS, ETA_PLASTIC_IMPACT, DamperParameters
from damper_fmu.tools.figures import finish_figure, pyplot
from damper_fmu.tools.results import write_csv

COLUMNS = ["frequency", "velocity_amplitude", "damping", "damping_bottom", "damping_lateral",
           "in_validity", "eta_bed", "gamma"]
#: (steps per period, periods) for the paper's model and for the bouncing bed
DRIVE = {0: (64, 1), 1: (128, 12)}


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
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

    params = dict(parameters or {})
    params.update(amplitude_mode=0, frequency_source=0)
    checked = DamperParameters(**params)       # fail early, with the field named
    steps, periods = DRIVE[checked.bed_model]
    rows = []
    with ExtractedFmu(fmu_path) as fmu, FmuInstance(fmu, "characterize") as inst:
        for f in frequencies:
            for amp in amplitudes:
                inst.reset()
                inst.initialize(0.0, frequency=f, **params)
                h = 1.0 / (f * steps)
                for n in range(steps * periods):
                    t = n * h
                    inst.set(velocity=amp * math.sin(2.0 * math.pi * f * t))
                    inst.step(t, h)
                gamma = amp * 2.0 * math.pi * f / checked.gravity
                rows.append([f, amp] + inst.get(*COLUMNS[2:-1]) + [gamma])
                if progress is not None:
                    progress.update(1)
    return rows


def plot(rows: list, path: Path, title: str) -> Path:
    plt = pyplot()

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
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
        ax2.plot([r[7] for r in pts], [max(r[6], 1e-6) for r in pts], "-", color=color,
                 label=f"{f:.3g} Hz")
    ax.plot([], [], "o", mfc="none", color="grey", label="outside series validity")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("velocity amplitude V [m/s]")
    ax.set_ylabel("equivalent damping c_eq [N s/m]")
    for bound, label, style in ((ETA_FREE_MASS, "0.5: a free mass on any dashpot", "--"),
                                (ETA_PLASTIC_IMPACT, "4/π: a plastic bed, two impacts a cycle",
                                 ":")):
        ax2.axhline(bound, color="C3", ls=style, label=label)
    ax2.axvline(1.0, color="0.5", ls="-.", lw=0.8, label="Γ = 1 (the bed lifts off)")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("Γ = V ω / g [–]")
    ax2.set_ylabel("η_bed = c / (m_p ω) [–]")
    for a in (ax, ax2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    return finish_figure(fig, path, title, dpi=120)


def run(fmu_path: Path, out: Path, frequencies: list, amplitudes: list,
        parameters: dict) -> tuple:
    """Characterise and write ``characterization.csv`` and ``characterization.png``."""
    import sys

    from tqdm import tqdm

    with tqdm(total=len(frequencies) * len(amplitudes), desc="characterize",
              unit="point", disable=not sys.stderr.isatty()) as bar:     # not in logs
        rows = characterize(fmu_path, frequencies, amplitudes, parameters, progress=bar)
    csv_path = write_csv(out / "characterization.csv", COLUMNS, rows)
    label = ", ".join(f"{k}={v}" for k, v in parameters.items()) or "default parameters"
    png = plot(rows, out / "characterization.png",
               f"ParticleDamper FMU in isolation ({label})")
    return csv_path, png
