"""Finite-element host co-simulating with the particle-damper FMU: the Python API.

A case (:func:`load_case`) describes the structure, its powder-filled holes
and the numerics; everything else takes a case and returns plain arrays with
frequency or time first. The command line (``python -m beam_host``) is a thin
layer over these same functions. See ``docs/api.md`` for a tour.

>>> import beam_host as bh
>>> case = bh.default_case()                                   # the paper's rig
>>> frf = bh.compute_frf(case, bh.sweep_frequencies(1, 450, 1), "hb")
>>> frf.H_loaded.shape                                         # (frequencies, points)
(450, 6)
"""

#: Each public name and the module that defines it: imported on first use
#: (PEP 562), so that a command loads only what it runs (``frf`` needs neither
#: scipy.signal nor scipy.stats, which ``free`` loads: a second less at every start).
_WHERE = {
    "calibrate": "calibration", "read_measurement": "calibration", "write_calibration": "calibration_report",
    "Case": "case", "default_case": "case", "load_case": "case", "Master": "cosim",
    "hole_parameters": "dampers", "open_bank": "dampers", "particle_masses": "dampers",
    "CaseError": "errors", "InputError": "errors", "compute_free": "free",
    "damping_vs_amplitude": "free", "decay_fit": "free", "free_vibration": "free",
    "write_free": "free_report", "FrfResult": "frf", "compute_frf": "frf",
    "sweep_frequencies": "frf", "write_frf": "frf_report", "DampingCurve": "harmonic",
    "harmonic_balance": "harmonic", "Rig": "rig", "stepped_sine": "stepped",
    "Protocol": "stepped",
    "Structure": "structure", "assemble": "structure", "run_study": "studies",
    "write_study": "study_report", "DesignSettings": "design", "parse_design": "design",
    "run_design": "design", "write_design": "design_report", "transient": "time_history",
    "Transient": "time_history", "ssp_check": "ssp_masters", "write_ssp": "ssp",
    "Peak": "peaks", "StudyResult": "studies", "StudyRow": "studies",
    "FreeVibration": "free", "Calibration": "calibration", "Measurement": "calibration",
    "PaperRun": "paper", "compute_paper": "paper", "run_paper": "paper_report",
    "write_paper": "paper_report", "SteppedSine": "stepped",
}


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


__all__ = ["Case", "CaseError", "InputError", "default_case", "load_case", "Structure", "Rig",
           "assemble", "hole_parameters", "open_bank", "particle_masses", "Master",
           "DampingCurve", "harmonic_balance", "stepped_sine", "Protocol", "FrfResult", "compute_frf",
           "sweep_frequencies", "write_frf", "free_vibration", "decay_fit", "compute_free",
           "write_free", "damping_vs_amplitude", "run_study", "write_study",
           "read_measurement", "calibrate", "write_calibration", "DesignSettings",
           "parse_design", "run_design", "write_design", "transient", "Transient",
           "ssp_check", "write_ssp", "Peak", "StudyResult", "StudyRow", "FreeVibration",
           "Calibration", "Measurement", "PaperRun", "compute_paper", "run_paper",
           "write_paper", "SteppedSine"]
