"""A one-sided power spectral density S(f) as a random excitation's input: a flat
band, a CSV of ``frequency,psd``, or a UFF 58 PSD record (a vibration
controller's profile; host-and-cosim.md sections 10, 11)."""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beam_host.errors import InputError
from beam_host.files import G0, UffError, is_uff, read_58

__all__ = ["Psd"]


@dataclass(frozen=True)
class Psd:
    """A one-sided PSD S(f) given at ascending frequencies, log–log interpolated
    between them (linearly where a level is 0), zero outside.

    Attributes
    ----------
    frequency : ndarray (k,)
        [Hz], > 0, strictly ascending.
    level : ndarray (k,)
        [N²/Hz] (force) or [(m/s²)²/Hz] (base), ≥ 0, not all 0.
    source : str
        Where it came from (for messages and random.json).
    quantity : str or None
        "force" or "acceleration" where the file says which (a UFF record's
        units), else None.
    """

    frequency: np.ndarray
    level: np.ndarray
    source: str
    quantity: str | None = None

    @property
    def band(self) -> tuple:
        return float(self.frequency[0]), float(self.frequency[-1])

    def __call__(self, f) -> np.ndarray:
        f = np.asarray(f, dtype=float)
        out = np.zeros_like(f)
        inside = (f >= self.frequency[0]) & (f <= self.frequency[-1])
        x = f[inside]
        j = np.clip(np.searchsorted(self.frequency, x, side="right") - 1, 0,
                    len(self.frequency) - 2)
        f0, f1 = self.frequency[j], self.frequency[j + 1]
        s0, s1 = self.level[j], self.level[j + 1]
        t = np.log(x / f0) / np.log(f1 / f0)
        with np.errstate(divide="ignore", invalid="ignore"):
            loglog = np.exp((1 - t) * np.log(s0) + t * np.log(s1))
        out[inside] = np.where((s0 > 0) & (s1 > 0), loglog, (1 - t) * s0 + t * s1)
        return out

    def check_step(self, h: float, steps_per_period: int = 20) -> None:
        """A time-domain realisation at step ``h`` [s] resolves the band: its top below
        the Nyquist frequency 1/(2h), else an InputError naming the band's source
        and the step; a warning where the top has fewer than ``steps_per_period``
        steps a period (the integrator's period error there, (ωh)²/12 for the
        trapezoidal family, is then above 3 % at 20)."""
        nyquist = 0.5 / h
        source = "--band" if self.source.startswith("flat ") else "--psd"
        top = self.band[1]
        fix = f"--step <= {1.0 / (top * steps_per_period):g} s"
        if top >= nyquist:
            raise InputError(source, f"{self.band[0]:g},{top:g}" if source == "--band"
                             else self.source, f"a band below the step's Nyquist frequency "
                             f"{nyquist:g} Hz (--step {h:g} s) for --method time; {fix} "
                             "resolves it")
        per_period = 1.0 / (top * h)
        if per_period < steps_per_period:
            warnings.warn(f"--step {h:g} s gives {per_period:.3g} steps a period at the band's "
                          f"top ({top:g} Hz): the time domain's response there is off by "
                          f"about {100 * (2 * math.pi / per_period) ** 2 / 12:.2g} % in "
                          f"frequency; {fix} gives {steps_per_period}")

    @classmethod
    def flat(cls, f1: float, f2: float, level: float) -> "Psd":
        """S = ``level`` on [f1, f2], 0 outside (``--band F1,F2 --level S``).

        Parameters
        ----------
        f1, f2 : float
            The band [Hz].
        level : float
            The PSD's level [N²/Hz, or (m/s²)²/Hz].
        """
        for name, value in (("--band", f1), ("--band", f2)):
            if not (math.isfinite(value) and value > 0):
                raise InputError(name, value, "> 0 [Hz]")
        if not f2 > f1:
            raise InputError("--band", f"{f1:g},{f2:g}", "F1 < F2 [Hz]")
        if not (math.isfinite(level) and level > 0):
            raise InputError("--level", level, "> 0 [N²/Hz, or (m/s²)²/Hz for --input base]")
        return cls(np.array([f1, f2], dtype=float), np.array([level, level], dtype=float),
                   f"flat {f1:g}-{f2:g} Hz at {level:g}")

    @classmethod
    def read_uff(cls, path) -> "Psd":
        """The one PSD record (UFF 58 function type 9 or 2) of a UFF file: its level
        in its label's units (g²/Hz, (m/s²)²/Hz, N²/Hz) turned into SI, the 0 Hz
        line dropped."""
        try:
            records = read_58(path)
        except UffError as err:
            raise InputError("--psd", str(path), str(err).split(": ", 1)[-1]) from None
        psds = [(k, r) for k, r in enumerate(records, start=1) if r.get("func_type") in (2, 9)]
        if len(psds) != 1:
            raise InputError("--psd", str(path), f"one UFF 58 PSD record (function type 9, or "
                             f"2: an auto-spectrum); it has {len(psds)} among its "
                             f"{len(records)} dataset-58 records")
        k, r = psds[0]
        where = f"{path} record {k}"
        label = str(r.get("ordinate_axis_units_lab", "")).strip()
        quantity, scale = _psd_units(label, where)
        f = np.asarray(r.get("x", ()), float)
        s = np.real(np.asarray(r.get("data", ()), complex)) * scale
        if f.size != s.size or f.size < 2 or not (np.all(np.isfinite(f))
                                                  and np.all(np.isfinite(s))):
            raise InputError("--psd", where, "finite frequencies and levels, two or more")
        if np.any(np.diff(f) <= 0):
            raise InputError("--psd", where, "ascending frequencies")
        keep = f > 0
        if np.any(s < 0):
            raise InputError("--psd", where, "levels >= 0")
        if keep.sum() < 2 or not np.any(s[keep] > 0):
            raise InputError("--psd", where, "at least two frequencies above 0 Hz and a level "
                             "above 0")
        return cls(f[keep], s[keep], f"{path} ({r.get('id1', '').strip() or 'PSD'}, {label})",
                   quantity)

    @classmethod
    def read(cls, path) -> "Psd":
        """A CSV of ``frequency`` [Hz] and ``psd`` columns (``#`` lines are comments),
        or a UFF file (``.uff``, ``.unv``: :meth:`read_uff`)."""
        path = Path(path)
        if is_uff(path):
            return cls.read_uff(path)
        try:
            lines = [line for line in path.read_text(encoding="utf-8-sig").splitlines()
                     if line.strip() and not line.lstrip().startswith("#")]
        except (OSError, UnicodeDecodeError) as err:
            why = err.strerror if isinstance(err, OSError) else f"not UTF-8 text: byte {err.start}"
            raise InputError("--psd", str(path), f"a readable CSV file ({why})") from None
        rows = list(csv.reader(lines))
        if not rows or [c.strip() for c in rows[0]][:2] != ["frequency", "psd"]:
            raise InputError("--psd", str(path), "a CSV whose header is frequency,psd")
        f, s = [], []
        for n, row in enumerate(rows[1:], start=2):
            try:
                a, b = float(row[0]), float(row[1])
            except (ValueError, IndexError):
                raise InputError("--psd", f"{path} row {n}", "two numbers: frequency,psd") \
                    from None
            if not (math.isfinite(a) and a > 0) or (f and a <= f[-1]):
                raise InputError("--psd", f"{path} row {n} frequency {row[0]}",
                                 "> 0 [Hz] and above the row before")
            if not (math.isfinite(b) and b >= 0):
                raise InputError("--psd", f"{path} row {n} psd {row[1]}", ">= 0")
            f.append(a)
            s.append(b)
        if len(f) < 2 or max(s) == 0:
            raise InputError("--psd", str(path), "at least two rows and a level above 0")
        return cls(np.array(f), np.array(s), str(path))


def _psd_units(label: str, where: str) -> tuple:
    """("force" | "acceleration", the factor to SI) of a PSD's units label: g²/Hz
    (also as written without the ², or with a mangled byte), (m/s²)²/Hz, N²/Hz."""
    text = label.lower().replace(" ", "").replace("^", "").replace("**", "")
    if text.startswith("g") and text.endswith("/hz"):
        return "acceleration", G0 ** 2
    if text.startswith(("(m/s2)2", "(m/s²)²", "m2/s4", "(m/s2)²")) and text.endswith("/hz"):
        return "acceleration", 1.0
    if text.startswith("n") and text.endswith("/hz"):
        return "force", 1.0
    raise InputError("--psd", where, f"a PSD in g²/Hz, (m/s²)²/Hz or N²/Hz; its units label "
                     f"is {label!r}")
