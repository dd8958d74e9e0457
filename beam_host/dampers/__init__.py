"""The dampers: one per hole, in process or through the damper FMU.

The bank contract every backend implements (``bank``), the in-process cores
(``inprocess``), one FMU instance per hole (``fmu_backend``) and the shipped
DEM tables that fit a case (``dem_tables``). This package's own functions
open a case's dampers with the chosen backend: ``inprocess``
(:class:`beam_host.dampers.inprocess.InProcessBank`) or ``fmu``
(:class:`beam_host.dampers.fmu_backend.FmuBank`); both implement
:class:`beam_host.dampers.bank.DamperBank` and give the same numbers.
"""

from __future__ import annotations

import numpy as np

from beam_host.dampers.bank import DamperBank, DamperError
from beam_host.case import Case

__all__ = ["BACKENDS", "open_bank", "hole_parameters", "particle_masses", "DamperError"]

BACKENDS = ("fmu", "inprocess")


def hole_parameters(case: Case, **overrides) -> list:
    """The FMU parameters of every hole of ``case`` (with ``overrides`` applied).

    Parameters
    ----------
    case : Case
        The holes and their powder.
    **overrides
        FMU parameters [SI] set alike in every hole (e.g. ``amplitude_mode=1``).
    """
    return [dict(case.damper_parameters(i), **overrides) for i in range(len(case.holes))]


def open_bank(backend: str, parameter_sets: list, frequency: float,
              fmu_path=None) -> DamperBank:
    """A damper bank for ``backend`` ("fmu" or "inprocess"); close it after use.

    With ``fmu`` the FMU is ``fmu_path``, or the default one (``python -m damper_fmu
    build`` makes it; a library call never builds it).

    Parameters
    ----------
    backend : str
        "fmu" or "inprocess".
    parameter_sets : list of dict
        One dict of FMU parameters [SI] per hole (:func:`hole_parameters`).
    frequency : float
        The dampers' initial frequency input [Hz].
    fmu_path : path, optional
        The damper FMU (default: the built one).
    """
    if backend == "inprocess":
        from beam_host.dampers.inprocess import InProcessBank

        return InProcessBank(parameter_sets, frequency)
    if backend == "fmu":
        from damper_fmu.fmu_file import locate_fmu

        from beam_host.dampers.fmu_backend import FmuBank

        return FmuBank(locate_fmu(fmu_path), parameter_sets, frequency)
    raise ValueError(f"backend {backend!r}: one of {', '.join(BACKENDS)}")


def particle_masses(case: Case, backend: str | None = None, fmu_path=None) -> np.ndarray:
    """m_p of every hole [kg] as the damper reports it (``particle_mass``).

    Parameters
    ----------
    case : Case
        The holes and their powder.
    backend : str, optional
        "fmu" or "inprocess" (default: the case's).
    fmu_path : path, optional
        The damper FMU (default: the built one).
    """
    with open_bank(backend or case.backend, hole_parameters(case), 10.0, fmu_path) as bank:
        return bank.particle_masses.copy()
