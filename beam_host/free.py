"""Free vibration: release from a static deflection, decay fit, the ``free`` command.

The structure is released at rest from the static deflection under a force
at the tip (P6) that gives :data:`TIP_DEFLECTION` there; accelerations at
the measurement points are recorded, without powder (empty) and with it
(loaded). f1 and the damping ratio come from the decay of the P6 envelope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.signal

from damper_fmu.results import write_csv, write_json

from .case import Case
from .cosim import Master
from .dampers import hole_parameters, open_bank
from .structure import assemble

__all__ = ["TIP_DEFLECTION", "FreeVibration", "free_vibration", "decay_fit",
           "loaded_first_frequency", "compute_free", "write_free"]

#: Free vibration starts from the static deflection giving this at the tip [m].
TIP_DEFLECTION = 0.005


@dataclass
class FreeVibration:
    """Release from a static tip deflection; time first.

    ``time`` (n+1,), ``acceleration`` and ``displacement`` (n+1, points) at
    the measurement points [m/s2, m]; energies [J]; ``particle_masses``
    (holes,) [kg], zeros when empty.
    """

    time: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    initial_energy: float
    final_energy: float
    structural_dissipation: float
    damper_energy: np.ndarray
    particle_masses: np.ndarray
    point_names: tuple


def loaded_first_frequency(case: Case, masses) -> float:
    """The first natural frequency [Hz] of the beam carrying ``masses`` at its holes
    (the powder's: a bed at rest moves with the beam)."""
    return float(assemble(case, "loaded", masses).natural_frequencies(1)[0][0])


def free_vibration(case: Case, configuration: str, duration: float = 2.0,
                   step: float | None = None, backend: str | None = None,
                   coupling: str | None = None, fmu_path=None,
                   damper_frequency: float | None = None) -> FreeVibration:
    """Free vibration of the "empty" or "loaded" beam for ``duration`` [s].

    The dampers' ``frequency`` input is the loaded beam's first natural
    frequency unless given.
    """
    h = step or case.step
    n = int(round(duration / h))
    bank = None
    try:
        if configuration == "loaded":
            bank = open_bank(backend or case.backend, hole_parameters(case), 10.0, fmu_path)
            masses, rigid = bank.particle_masses.copy(), bank.rigid_masses.copy()
            if damper_frequency is None:      # the powder rides the beam at small amplitude
                damper_frequency = loaded_first_frequency(case, masses)
        else:
            masses = rigid = np.zeros(len(case.holes))
        structure = assemble(case, configuration, rigid)
        tip = structure.force_vector(6)
        u0 = scipy.linalg.solve(structure.K, tip, assume_a="sym")
        u0 *= TIP_DEFLECTION / float(structure.points[:, 5] @ u0)
        master = Master(structure, bank, coupling or case.coupling, rho_inf=case.rho_inf)
        master.set_state(u0)
        e0 = structure.energy(master.u, master.v)
        seg = master.advance(n, h, frequency=damper_frequency or 10.0)
        energies = bank.energies() if bank is not None else np.zeros(0)
        return FreeVibration(seg.time, seg.acceleration, seg.displacement, e0,
                             structure.energy(master.u, master.v),
                             master.structural_dissipation, energies, masses,
                             structure.point_names)
    finally:
        if bank is not None:
            bank.close()


def decay_fit(time, signal, f_guess: float) -> tuple:
    """(f1 [Hz], zeta) of the first mode from a decaying signal.

    The first 10 % of the record (the release transient of the stiff modes)
    is dropped; the rest is band-passed around ``f_guess`` (0.6-1.5 f_guess,
    zero phase), its Hilbert envelope fitted by a straight line in log scale
    over the middle 80 % (the filter's edges dropped), and the damped
    frequency taken from the zero crossings there; zeta = sigma / omega_n.
    """
    time = np.asarray(time)
    signal = np.asarray(signal)
    start = int(0.1 * len(time))
    time, signal = time[start:], signal[start:]
    dt = time[1] - time[0]
    sos = scipy.signal.butter(4, [0.6 * f_guess, 1.5 * f_guess], btype="bandpass",
                              fs=1.0 / dt, output="sos")
    x = scipy.signal.sosfiltfilt(sos, signal)
    n = len(x)
    lo, hi = int(0.1 * n), int(0.9 * n)
    env = np.abs(scipy.signal.hilbert(x))
    seg_t, seg_env = time[lo:hi], env[lo:hi]
    keep = seg_env > 1e-12 * seg_env.max()
    slope, _ = np.polyfit(seg_t[keep], np.log(seg_env[keep]), 1)
    sigma = -slope
    s = x[lo:hi]
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    if len(idx) < 2:
        raise ValueError(f"fewer than two oscillations near {f_guess:.4g} Hz in the record")
    crossings = seg_t[idx] - s[idx] * dt / (s[idx + 1] - s[idx])
    f_d = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    w_d = 2 * math.pi * f_d
    w_n = math.hypot(w_d, sigma)
    return w_n / (2 * math.pi), sigma / w_n


def compute_free(case: Case, duration: float, fmu_path=None) -> tuple:
    """Free vibration, empty and loaded: (empty, loaded, summary); writes nothing."""
    empty = free_vibration(case, "empty", duration)
    loaded = free_vibration(case, "loaded", duration, fmu_path=fmu_path)
    f_empty = float(assemble(case, "empty").natural_frequencies(1)[0][0])
    f_loaded = loaded_first_frequency(case, loaded.particle_masses)
    f1e, ze = decay_fit(empty.time, empty.acceleration[:, 5], f_empty)
    f1l, zl = decay_fit(loaded.time, loaded.acceleration[:, 5], f_loaded)
    summary = {
        "f1_empty": f1e, "f1_loaded": f1l, "zeta_empty": ze, "zeta_loaded": zl,
        "f1_modes_empty": f_empty, "f1_modes_loaded": f_loaded,
        "particle_mass": float(np.sum(loaded.particle_masses)),
        "energy": {"initial": loaded.initial_energy, "final": loaded.final_energy,
                   "structural_dissipation": loaded.structural_dissipation,
                   "damper_dissipation": float(np.sum(loaded.damper_energy))},
        "case": case.describe(),
    }
    return empty, loaded, summary


def write_free(out: Path, case: Case, empty: FreeVibration, loaded: FreeVibration,
               summary: dict) -> list:
    """The files of ``free``: free.csv, free_empty.csv, free.png, summary.json."""
    from .plots import free_vibration_figure

    out = Path(out)
    header = ["time", *loaded.point_names]
    paths = [write_csv(out / "free_empty.csv", header,
                       np.column_stack([empty.time, empty.acceleration])),
             write_csv(out / "free.csv", header,
                       np.column_stack([loaded.time, loaded.acceleration]))]
    paths.append(free_vibration_figure(
        out / "free.png", empty, loaded,
        f"Free vibration from {1000 * TIP_DEFLECTION:g} mm tip deflection ({case.describe()})"))
    paths.append(write_json(out / "summary.json", summary))
    return paths
