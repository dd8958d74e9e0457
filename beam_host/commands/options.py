"""The command line's argument types: each parses one option's text, or raises
argparse's ArgumentTypeError with one line naming the option, its value and what
is allowed (the parser prints it and exits with status 2)."""

from __future__ import annotations

import argparse
import math

from beam_host.errors import InputError
from beam_host.experiments.calibration import check_fit_names
from beam_host.interop.masters import MASTERS

__all__ = ["choice", "number", "point", "values", "modes", "fit_names", "masters", "band"]


def choice(flag: str, choices):
    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: one of {', '.join(choices)}")
        return text
    return parse


def number(flag: str, ok, allowed: str, kind=float):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: {allowed}") from None
        if not (math.isfinite(value) and ok(value)):
            raise argparse.ArgumentTypeError(f"{flag} = {value!r}: {allowed}")
        return value
    return parse


def point(text: str):
    """A measurement point: its number (1..6 on the beam) or a location name; checked
    against the case by :meth:`beam_host.case.Case.point_index`."""
    text = text.strip()
    return int(text) if text.isdigit() else text


def values(text: str) -> list:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--values = {text!r}: comma-separated numbers") \
            from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"--values = {text!r}: one or more numbers > 0")
    return values


def modes(text: str) -> tuple:
    try:
        modes = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--modes = {text!r}: comma-separated mode numbers "
                                         "1..6") from None
    if not modes or len(set(modes)) != len(modes) or not all(1 <= k <= 6 for k in modes):
        raise argparse.ArgumentTypeError(f"--modes = {text!r}: distinct mode numbers 1..6")
    return modes


def fit_names(text: str) -> tuple:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    try:
        check_fit_names(names)
    except InputError as err:
        raise argparse.ArgumentTypeError(f"--fit = {text!r}: {err.allowed}") from None
    return names


def masters(text: str) -> tuple:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in MASTERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--masters = {text!r}: a comma list out of "
                                         f"{', '.join(MASTERS)}")
    return names


def band(text: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"--band = {text!r}: two frequencies F1,F2 [Hz]")
    return values
