"""The dampers: one per hole, in process or through the damper FMU.

The bank contract every backend implements, with the describing functions
harmonic balance needs, and the bank shared by a command's computations
(``bank``); the in-process cores (``inprocess``); one FMU instance per hole
(``fmu_backend``); the shipped DEM tables that fit a case (``dem_tables``). The
host talks to the damper only through a bank: :func:`open_bank` opens one for a
backend (:data:`beam_host.case.BACKENDS`), both give the same numbers.
"""

from __future__ import annotations

from dataclasses import replace

from damper_fmu.packaging.fmu_file import locate_fmu

from beam_host.case import BACKENDS
from beam_host.dampers.bank import DamperBank, DamperError, SharedBank, TrialBank
from beam_host.dampers.fmu_backend import FmuBank
from beam_host.dampers.inprocess import InProcessBank

__all__ = ["BACKENDS", "open_bank", "hole_parameters", "DamperBank", "TrialBank", "DamperError",
           "SharedBank"]


def hole_parameters(case, **overrides) -> tuple:
    """Every hole's DamperParameters of ``case``, with ``overrides`` applied alike.

    Parameters
    ----------
    case : Case
        The holes and their powder.
    **overrides
        Damper parameters [SI] set alike in every hole (e.g. ``amplitude_mode=1``).
    """
    return tuple(replace(p, **overrides) for p in case.dampers) if overrides \
        else tuple(case.dampers)


def open_bank(backend: str, params: tuple, frequency: float, fmu=None) -> DamperBank:
    """A damper bank for ``backend`` ("fmu" or "inprocess"); close it after use.

    Parameters
    ----------
    backend : str
        "fmu" or "inprocess".
    params : tuple of DamperParameters
        One per hole (:func:`hole_parameters`, or a case's ``dampers``).
    frequency : float
        The dampers' initial frequency input [Hz].
    fmu : path or ExtractedFmu, optional
        The damper FMU (default: the built one; a library call never builds it).
    """
    if backend == "inprocess":
        return InProcessBank(params, frequency)
    if backend == "fmu":
        return FmuBank(fmu if fmu is not None and not isinstance(fmu, (str, bytes))
                       and hasattr(fmu, "variables") else locate_fmu(fmu), params, frequency)
    raise ValueError(f"backend {backend!r}: one of {', '.join(BACKENDS)}")
