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

from .calibrate import calibrate, read_measurement, write_calibration
from .case import Case, default_case, load_case
from .cosim import Master
from .dampers import hole_parameters, open_bank, particle_masses
from .errors import CaseError, InputError
from .free import compute_free, damping_vs_amplitude, decay_fit, free_vibration, write_free
from .frf import FrfResult, compute_frf, sweep_frequencies, write_frf
from .harmonic import DampingCurve, harmonic_balance
from .rig import Rig
from .stepped import stepped_sine
from .structure import Structure, assemble
from .studies import run_study, write_study

__all__ = ["Case", "CaseError", "InputError", "default_case", "load_case", "Structure", "Rig",
           "assemble", "hole_parameters", "open_bank", "particle_masses", "Master",
           "DampingCurve", "harmonic_balance", "stepped_sine", "FrfResult", "compute_frf",
           "sweep_frequencies", "write_frf", "free_vibration", "decay_fit", "compute_free",
           "write_free", "damping_vs_amplitude", "run_study", "write_study",
           "read_measurement", "calibrate", "write_calibration"]
