"""Finite-element host co-simulating with the particle-damper FMU: the Python API.

A case (:func:`load_case`) describes the structure, its powder-filled holes
and the numerics; everything else takes a case and returns plain arrays with
frequency or time first. The command line (``python -m beam_host``) is a thin
layer over these same functions. See ``docs/api.md`` for a tour.

The modules sit in one folder per layer: :mod:`beam_host.structures`,
:mod:`beam_host.solvers`, :mod:`beam_host.dampers`, :mod:`beam_host.experiments`
(each command's computation), :mod:`beam_host.reports` (its files) and
:mod:`beam_host.commands` (each command's glue); the case package, the runtime
(dampers and jobs, :class:`Runtime`), the file helpers and the CLI at the top.

>>> import beam_host as bh
>>> case = bh.default_case()                                   # the paper's rig
>>> frf = bh.compute_frf(case, bh.sweep_frequencies(1, 450, 1), "hb")
>>> frf.H_loaded.shape                                         # (frequencies, points)
(450, 6)
"""

from typing import TYPE_CHECKING

#: Each public name and the module that defines it: imported on first use
#: (PEP 562), so that a command loads only what it runs (``frf`` needs neither
#: scipy.signal nor scipy.stats, which ``free`` loads: a second less at every start).
_WHERE = {
    "calibrate": "experiments.calibration", "read_measurement": "experiments.calibration", "write_calibration": "reports.calibration_report",
    "Case": "case", "default_case": "case", "load_case": "case", "Master": "solvers.cosim",
    "hole_parameters": "dampers", "open_bank": "dampers", "Runtime": "runtime",
    "CaseError": "errors", "InputError": "errors", "compute_free": "experiments.free",
    "damping_vs_amplitude": "experiments.free", "decay_fit": "experiments.free", "free_vibration": "experiments.free",
    "write_free": "reports.free_report", "FrfResult": "experiments.frf", "compute_frf": "experiments.frf",
    "sweep_frequencies": "experiments.frf", "write_frf": "reports.frf_report", "DampingCurve": "solvers.harmonic",
    "harmonic_balance": "solvers.harmonic", "stepped_sine": "experiments.stepped",
    "Protocol": "experiments.stepped",
    "Structure": "structures.structure", "assemble": "structures.structure", "run_study": "experiments.studies",
    "write_study": "reports.study_report", "DesignSettings": "design.search", "parse_design": "design.search",
    "run_design": "design.search", "write_design": "reports.design_report", "transient": "experiments.time_history",
    "Transient": "experiments.time_history", "ssp_check": "interop.masters", "write_ssp": "interop.ssp",
    "Peak": "solvers.peaks", "PeakDiagnostic": "experiments.frf", "StudyResult": "experiments.studies", "StudyRow": "experiments.studies",
    "FreeVibration": "experiments.free", "FreeResult": "experiments.free", "Calibration": "experiments.calibration", "Measurement": "experiments.calibration",
    "PaperRun": "experiments.paper", "compute_paper": "experiments.paper", "run_paper": "reports.paper_report",
    "write_paper": "reports.paper_report", "SteppedSine": "experiments.stepped",
    "Psd": "random_vibration.psd", "RandomResult": "random_vibration.response",
    "compute_random": "random_vibration.response", "write_random": "reports.random_report",
}


if TYPE_CHECKING:       # what static tools and IDEs see: every name, from its module
    from beam_host.case import Case, default_case, load_case  # noqa: F401
    from beam_host.errors import CaseError, InputError  # noqa: F401
    from beam_host.runtime import Runtime  # noqa: F401
    from beam_host.dampers import hole_parameters, open_bank  # noqa: F401
    from beam_host.solvers.cosim import Master  # noqa: F401
    from beam_host.solvers.harmonic import DampingCurve, harmonic_balance  # noqa: F401
    from beam_host.solvers.peaks import Peak  # noqa: F401
    from beam_host.structures.structure import Structure, assemble  # noqa: F401
    from beam_host.interop.ssp import write_ssp  # noqa: F401
    from beam_host.experiments.calibration import Calibration, Measurement, calibrate, \
        read_measurement  # noqa: F401
    from beam_host.design.search import DesignSettings, parse_design, run_design  # noqa
    from beam_host.experiments.free import FreeResult, FreeVibration, compute_free, \
        damping_vs_amplitude, decay_fit, free_vibration  # noqa: F401
    from beam_host.experiments.frf import FrfResult, PeakDiagnostic, compute_frf, \
        sweep_frequencies  # noqa: F401
    from beam_host.experiments.paper import PaperRun, compute_paper  # noqa: F401
    from beam_host.random_vibration.psd import Psd  # noqa: F401
    from beam_host.random_vibration.response import RandomResult, compute_random  # noqa
    from beam_host.interop.masters import ssp_check  # noqa: F401
    from beam_host.experiments.stepped import Protocol, SteppedSine, stepped_sine  # noqa
    from beam_host.experiments.studies import StudyResult, StudyRow, run_study  # noqa: F401
    from beam_host.experiments.time_history import Transient, transient  # noqa: F401
    from beam_host.reports.calibration_report import write_calibration  # noqa: F401
    from beam_host.reports.design_report import write_design  # noqa: F401
    from beam_host.reports.free_report import write_free  # noqa: F401
    from beam_host.reports.frf_report import write_frf  # noqa: F401
    from beam_host.reports.paper_report import run_paper, write_paper  # noqa: F401
    from beam_host.reports.random_report import write_random  # noqa: F401
    from beam_host.reports.study_report import write_study  # noqa: F401


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'beam_host' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))


__all__ = ["Case", "CaseError", "InputError", "default_case", "load_case", "Structure",
           "Runtime", "assemble", "hole_parameters", "open_bank", "Master",
           "DampingCurve", "harmonic_balance", "stepped_sine", "Protocol", "FrfResult",
           "compute_frf",
           "sweep_frequencies", "write_frf", "free_vibration", "decay_fit", "compute_free",
           "write_free", "damping_vs_amplitude", "run_study", "write_study",
           "read_measurement", "calibrate", "write_calibration", "DesignSettings",
           "parse_design", "run_design", "write_design", "transient", "Transient",
           "ssp_check", "write_ssp", "Peak", "PeakDiagnostic", "StudyResult", "StudyRow",
           "FreeVibration", "FreeResult",
           "Calibration", "Measurement", "PaperRun", "compute_paper", "run_paper",
           "write_paper", "SteppedSine", "Psd", "RandomResult", "compute_random", "write_random"]
