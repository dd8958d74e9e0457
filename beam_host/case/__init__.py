"""The case: the structure, its holes and powder, damping, excitation and numerics.

``model`` holds the typed case (:class:`Case`, one :class:`DamperParameters` per
hole) and its rules (:func:`validate`); ``parse`` reads a case file's tables,
``imported`` an imported structure's files; ``files`` merges a user's file over
the embedded default (``template``) and writes the effective case back. Every
field that is wrong or unknown raises :class:`CaseError` naming the field, its
value and what is allowed.
"""

from beam_host.errors import CaseError, DataFileError, InputError
from beam_host.case.model import BACKENDS, COUPLINGS, DAMPER_SHARED, MEASUREMENT_POINTS, \
    POINT_NAMES, SET_FIELDS, Beam, Case, Hole, PointMass, shared_settings, validate
from beam_host.case.parse import parse_case
from beam_host.case.template import DEFAULT_CASE_TOML
from beam_host.case.files import case_to_toml, default_case, load_case, merge, read_toml

__all__ = ["InputError", "CaseError", "DataFileError", "Beam", "Hole", "PointMass", "Case",
           "load_case", "default_case", "parse_case", "merge", "read_toml", "case_to_toml",
           "validate", "shared_settings", "DEFAULT_CASE_TOML", "MEASUREMENT_POINTS",
           "POINT_NAMES", "BACKENDS", "COUPLINGS", "DAMPER_SHARED", "SET_FIELDS"]
