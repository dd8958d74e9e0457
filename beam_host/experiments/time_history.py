"""A time history of the loaded rig from rest under the case's sine: the host's
co-simulation with either integrator (host-and-cosim.md section 8).

- ``integrator="generalized-alpha"`` (the host's default): the full FE
  structure, :class:`beam_host.solvers.cosim.Master`, any coupling.
- ``integrator="exact-modal"``: Structure.fmu's own model (the reduced empty
  structure of :func:`beam_host.interop.structure_fmu.modal_data` with the rigid
  masses of the bank), advanced exactly over each step with the damper forces
  held (zero-order hold) and the sine in closed form. The model is
  :class:`beam_host.structures.modal_step.ModalModel`, the very code inside the FMU;
  only exp(G h) and the products run in numpy here. Two couplings:

  - ``"explicit"``: the host's, damper first: each damper steps on v(t_n)
    and its force acts on the structure over the same step [t_n, t_n+1];
  - ``"jacobi"``: an FMI master's fixed-step algorithm (Ecos, libcosim):
    every component steps on what it was given at t_n, then every output is
    passed on, so a damper's force, computed from v(t_n) over [t_n, t_n+1],
    acts on the structure over [t_n+1, t_n+2], one step later than in
    "explicit". The structure's first step has no damper force (the
    dampers' outputs at rest are 0).

Outputs are those the FMU reports after each step: the acceleration at the
points from the forces held over the step just taken, the hole velocities,
and the force each damper returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beam_host.case import COUPLINGS
from beam_host.errors import InputError
from beam_host.runtime import own
from beam_host.solvers.cosim import Master
from beam_host.solvers.exact_modal import ExactModal, exact_loop
from beam_host.structures.structure import assemble
from beam_host.structures.modal_data import modal_data

__all__ = ["INTEGRATORS", "EXACT_COUPLINGS", "Transient", "transient", "steady_amplitude"]

INTEGRATORS = ("generalized-alpha", "exact-modal")
#: The couplings of the exact modal step.
EXACT_COUPLINGS = ("explicit", "jacobi")


@dataclass(frozen=True)
class Transient:
    """A time history from rest; time first.

    Attributes
    ----------
    time : ndarray (n+1,)
        t_k = k h [s].
    acceleration : ndarray (n+1, points)
        At the measurement points [m/s²].
    hole_velocity : ndarray (n+1, holes)
        At the holes, along their axes [m/s].
    damper_force : ndarray (n+1, holes)
        The force each damper returned after the step ending at t_k [N] (0 at t_0).
    point_names : tuple of str
    integrator, coupling : str
    step, frequency : float
        [s], [Hz].
    """

    time: np.ndarray
    acceleration: np.ndarray
    hole_velocity: np.ndarray
    damper_force: np.ndarray
    point_names: tuple
    integrator: str
    coupling: str
    step: float
    frequency: float


def _check(integrator: str, coupling: str, frequency: float, stop_time: float,
           step: float) -> None:
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, f"one of {', '.join(INTEGRATORS)}")
    allowed = EXACT_COUPLINGS if integrator == "exact-modal" else COUPLINGS
    if coupling not in allowed:
        raise InputError("coupling", coupling,
                         f"with the {integrator} integrator one of {', '.join(allowed)}")
    for name, value in (("frequency", frequency), ("stop_time", stop_time), ("step", step)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(name, value, "> 0")
    if step > stop_time:
        raise InputError("step", step, f"<= stop_time ({stop_time!r} s)")


def transient(case, frequency: float, stop_time: float, step: float | None = None,
              integrator: str = "generalized-alpha", coupling: str | None = None,
              runtime=None, fmax: float | None = None) -> Transient:
    """The loaded rig of ``case`` from rest under ``case.force_amplitude``
    sin(2π ``frequency`` t) at the excitation point, to ``stop_time``.

    Parameters
    ----------
    case : Case
    frequency : float
        The excitation's frequency [Hz] (the dampers' frequency input too).
    stop_time : float
        [s]; the run takes round(stop_time / step) steps.
    step : float, optional
        The communication step h [s] (default: the case's).
    integrator : str
        "generalized-alpha" or "exact-modal" (module docstring).
    coupling : str, optional
        Default: the case's ("jacobi" by default with "exact-modal").
    runtime : Runtime, optional
        The dampers opened once (default: a runtime for this call).
    fmax : float, optional
        "exact-modal": the highest frequency the reduced structure keeps exact
        [Hz] (default: the case's, else 450 Hz; Structure.fmu's).
    """
    h = float(step if step is not None else case.step)
    if coupling is None:
        coupling = "jacobi" if integrator == "exact-modal" else case.coupling
    _check(integrator, coupling, frequency, stop_time, h)
    n = int(round(stop_time / h))
    with own(runtime) as r:
        bank = r.bank(case, float(frequency), owner="transient")
        if integrator == "exact-modal":
            acc, hv, fd = _exact(case, bank, frequency, n, h, coupling, fmax)
        else:
            acc, hv, fd = _alpha(case, bank, frequency, n, h, coupling)
    return Transient(h * np.arange(n + 1), acc, hv, fd, tuple(case.point_names), integrator,
                     coupling, h, float(frequency))


def _exact(case, bank, frequency: float, n: int, h: float, coupling: str, fmax) -> tuple:
    model = ExactModal(modal_data(case, fmax), bank.rigid_masses)
    return exact_loop(model, bank, float(case.force_amplitude), frequency, n, h, coupling)


def _alpha(case, bank, frequency: float, n: int, h: float, coupling: str) -> tuple:
    structure = assemble(case, "loaded", bank.rigid_masses)
    master = Master(structure, bank, coupling, rho_inf=case.rho_inf)
    master.track_energy = False
    seg = master.advance(n, h, load=structure.force_vector(case.excite_point),
                         amplitude=case.force_amplitude, frequency=frequency)
    return seg.acceleration, seg.hole_velocity, np.full(seg.hole_velocity.shape, np.nan)


def steady_amplitude(run: Transient, point: int, periods: int = 4) -> float:
    """The amplitude [m/s²] of the excitation's harmonic in the acceleration at
    ``point`` (0-based column) over the last ``periods`` periods of ``run``: a
    least-squares fit of a constant and the first three harmonics (a window of
    whole steps is not a whole number of periods; the fit leaves no leakage
    between the terms it holds)."""
    m = int(round(periods / (run.frequency * run.step)))
    if m + 1 > len(run.time):
        raise InputError("periods", periods, f"at most the run's {len(run.time) - 1} steps")
    t, y = run.time[-m - 1:], run.acceleration[-m - 1:, point]
    wt = 2.0 * math.pi * run.frequency * t
    columns = [np.ones_like(t)] + [f(k * wt) for k in (1, 2, 3) for f in (np.sin, np.cos)]
    coef = np.linalg.lstsq(np.column_stack(columns), y, rcond=None)[0]
    return float(math.hypot(coef[1], coef[2]))
