"""The damper stepped in time: amplitude and frequency estimators, one step.

:class:`DamperCore` is what one FMU instance computes in ``doStep``; the FMU
slave is a thin adapter around it, and the host's ``inprocess`` backend calls
it directly, so both give the same numbers. Standard library only.
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

from .bed import BedState, advance
from .gas import VALIDITY_FRACTION, diffusion_ratio, diffusion_time, drag
from .table import read_table, setup_mismatch, wall_acceleration
from .model import ETA_FREE_MASS, DamperParameters, ParameterError, coefficients, eta_bed, \
    evaluate, headspace, janssen_coefficient, janssen_exponent, particle_mass, rigid_mass, \
    split_ratio, static_forces

__all__ = ["StepRejected", "AmplitudeEstimator", "FrequencyEstimator", "DamperOutputs",
           "DamperCore", "BedCore", "TableCore", "make_core", "wall_acceleration",
           "OUTPUT_NAMES"]


class StepRejected(ValueError):
    """An input that a step cannot use; the damper's state is unchanged."""


class AmplitudeEstimator:
    """Velocity amplitude V = sqrt(2 <v^2>) over the last period (spec section 4).

    Each sample is held over its communication step. The mean is taken over
    the last period T; until T has elapsed, over the elapsed time. Prefix
    sums of v^2 dt make each query O(log n); history older than the longest
    window asked for so far is dropped.
    """

    def __init__(self):
        self._t = []      # segment end times
        self._s = []      # integral of v^2 dt up to each end time
        self._t0 = None   # start of the first kept segment
        self._s0 = 0.0    # integral at _t0
        self._keep = 0.0  # longest window asked for

    def _integral(self, time: float) -> float:
        """Integral of v^2 dt from the origin up to ``time`` (inside history)."""
        i = bisect.bisect_left(self._t, time)
        t_lo = self._t0 if i == 0 else self._t[i - 1]
        s_lo = self._s0 if i == 0 else self._s[i - 1]
        t_hi, s_hi = self._t[i], self._s[i]
        rate = (s_hi - s_lo) / (t_hi - t_lo)
        return s_lo + rate * (time - t_lo)

    def peek(self, t: float, h: float, v: float, period: float) -> tuple:
        """V after adding the sample v over [t, t+h], without storing it.

        Returns (V, token); pass the token to :meth:`commit` to store.

        Parameters
        ----------
        t, h, v, period : float
            The sample's interval [t, t + h] [s], its value [m/s], the window [s].
        """
        t0 = t if self._t0 is None else self._t0
        s_prev = self._s[-1] if self._s else self._s0
        t_end = t + h
        s_end = s_prev + v * v * h
        start = t_end - period
        if start <= t0:
            mean = (s_end - self._s0) / (t_end - t0)
        elif start >= (self._t[-1] if self._t else t0):
            mean = v * v      # the window holds only this step's sample
        else:
            mean = (s_end - self._integral(start)) / period
        return math.sqrt(2.0 * max(mean, 0.0)), (t0, t_end, s_end, period)

    def commit(self, token: tuple) -> None:
        t0, t_end, s_end, period = token
        self._t0 = t0
        self._t.append(t_end)
        self._s.append(s_end)
        self._keep = max(self._keep, period)
        # drop history no window can reach, in bulk to keep appends O(1)
        cut = bisect.bisect_left(self._t, t_end - self._keep) - 1
        if cut > 64 and cut > len(self._t) // 2:
            self._t0 = self._t[cut - 1]
            base = self._s[cut - 1]
            self._t = self._t[cut:]
            self._s = [s - base for s in self._s[cut:]]
            self._s0 = 0.0


class FrequencyEstimator:
    """Frequency from zero crossings of v (spec section 4, frequency_source 1).

    Crossing instants are found by linear interpolation between consecutive
    samples of opposite sign (zero samples skipped); f = 1 / (2 mean spacing)
    over the last (up to) four half-periods. Until two crossings are seen it
    has no estimate.
    """

    def __init__(self):
        self._last = None        # (t, v) of the last non-zero sample
        self._crossings = []     # the last five crossing instants

    def peek(self, t: float, v: float) -> tuple:
        """(f or None, token) after the sample v at t; :meth:`commit` stores it.

        Parameters
        ----------
        t, v : float
            The sample's time [s] and value [m/s].
        """
        last, crossings = self._last, self._crossings
        if v != 0.0:
            if last is not None and (last[1] < 0.0) != (v < 0.0):
                t1, v1 = last
                crossings = (crossings + [t1 + (t - t1) * v1 / (v1 - v)])[-5:]
            last = (t, v)
        f = None
        span = crossings[-1] - crossings[0] if len(crossings) >= 2 else 0.0
        if span > 0.0:   # coincident crossings (a sample at ~0) give no estimate
            f = (len(crossings) - 1) / (2.0 * span)
        return f, (last, crossings)

    def commit(self, token: tuple) -> None:
        self._last, self._crossings = token


#: The FMU's output names (spec section 7), in the order of :class:`DamperOutputs`.
OUTPUT_NAMES = (
    "force_bottom", "force_lateral", "force", "damping_bottom", "damping_lateral",
    "damping", "damping_collision", "damping_friction", "velocity_amplitude",
    "frequency_used", "power", "energy", "series_x_collision", "series_x_friction",
    "in_validity", "eta_bed",
)


class DamperOutputs(NamedTuple):
    """The outputs of one step (names and units as the FMU's, spec section 7)."""

    force_bottom: float
    force_lateral: float
    force: float
    damping_bottom: float
    damping_lateral: float
    damping: float
    damping_collision: float
    damping_friction: float
    velocity_amplitude: float
    frequency_used: float
    power: float
    energy: float
    series_x_collision: float
    series_x_friction: float
    in_validity: float
    eta_bed: float


class _Core:
    """What both cores share: the calculated parameters, the inputs' checks, the
    amplitude and frequency estimators, warnings once per condition."""

    def __init__(self, params: DamperParameters, frequency: float):
        self.params = params
        self.particle_mass = particle_mass(params)
        self.rigid_mass = rigid_mass(params)
        self.headspace = headspace(params)
        self.janssen_coefficient = janssen_coefficient(params.particle_friction)
        self.epsilon = split_ratio(janssen_exponent(params))
        self._coefficients_f, self._coefficients = None, None   # eqs 6, 11 at the last f
        self.static_force_bottom, self.static_force_lateral = static_forces(params)
        self._amplitude = AmplitudeEstimator()
        self._frequency = FrequencyEstimator()
        self._energy = 0.0
        self._warned = set()
        self.warnings = []
        f0 = float(frequency) if math.isfinite(frequency) and frequency > 0 else 0.0
        self.outputs = DamperOutputs(*([0.0] * 9), f0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(message)

    def pop_warnings(self) -> list:
        """The warnings raised since the last call (each condition once per core)."""
        out, self.warnings = self.warnings, []
        return out

    def step(self, t: float, h: float, velocity: float, frequency: float,
             start_velocity: float | None = None) -> DamperOutputs:
        """Advance over [t, t+h] with the inputs held at their values at t.

        Returns
        -------
        DamperOutputs
            Also stored as ``self.outputs``.

        Raises
        ------
        StepRejected
            For a non-finite input, ``frequency <= 0`` while it is the
            frequency in use, or ``h <= 0``; nothing is changed.

        Parameters
        ----------
        t, h, velocity, frequency, start_velocity : float
            The step's start and length [s], the wall's velocity input [m/s], the
            frequency input [Hz]; optional, the wall's velocity at t when it moves
            linearly over the step (the monolithic reference) [m/s].
        """
        outputs, commit = self._compute(t, h, velocity, frequency, start_velocity)
        commit()
        return outputs

    def trial(self, t: float, h: float, velocity: float, frequency: float,
              start_velocity: float | None = None) -> DamperOutputs:
        """The outputs :meth:`step` would give, without changing any state.

        Parameters
        ----------
        t, h, velocity, frequency, start_velocity : float
            As :meth:`step`'s [s, s, m/s, Hz, m/s].
        """
        return self._compute(t, h, velocity, frequency, start_velocity)[0]

    def _inputs(self, t, h, velocity, frequency) -> tuple:
        """Checked inputs: (f in use, f token, V, V token)."""
        p = self.params
        if not math.isfinite(velocity):
            raise StepRejected(f"velocity = {velocity!r} at t = {t!r} s: must be finite")
        if not math.isfinite(frequency):
            raise StepRejected(f"frequency = {frequency!r} at t = {t!r} s: must be finite")
        if not (math.isfinite(h) and h > 0.0):
            raise StepRejected(f"communication step h = {h!r} s at t = {t!r} s: must be > 0")
        f, f_token = None, None
        if p.frequency_source == 1:
            f, f_token = self._frequency.peek(t, velocity)
        if f is None:
            if not frequency > 0.0:
                raise StepRejected(
                    f"frequency = {frequency!r} Hz at t = {t!r} s: must be > 0 "
                    "while it is the frequency in use")
            f = frequency
        if p.amplitude_mode == 0:
            amp, a_token = self._amplitude.peek(t, h, velocity, 1.0 / f)
        else:
            amp, a_token = abs(velocity), None
        return f, f_token, amp, a_token

    def _commit_estimators(self, f_token, a_token) -> None:
        if a_token is not None:
            self._amplitude.commit(a_token)
        if f_token is not None:
            self._frequency.commit(f_token)


class DamperCore(_Core):
    """One particle-filled hole stepped through time: the paper's model (bed_model 0).

    Parameters
    ----------
    params : DamperParameters
    frequency : float
        The frequency input's value at initialisation [Hz], reported as
        ``frequency_used`` before the first step.

    Notes
    -----
    ``step(t, h, v, f)`` reads the inputs at t, updates the estimators with v
    held over [t, t+h], computes every output and adds c_eq v^2 h to the
    dissipated energy (spec section 7). A rejected step raises
    :class:`StepRejected` and leaves the state as it was. ``start_velocity``
    is for the bed model's monolithic reference; this model ignores it.
    """

    def _compute(self, t, h, velocity, frequency, start_velocity=None):
        p = self.params
        f, f_token, amp, a_token = self._inputs(t, h, velocity, frequency)
        if f != self._coefficients_f:        # eqs 6, 11 at this frequency, kept
            self._coefficients_f, self._coefficients = f, coefficients(p, f)
        r = evaluate(p, amp, f, self.epsilon, self._coefficients)
        power = r.total * velocity * velocity
        energy = self._energy + power * h
        f_b = -r.bottom * velocity
        f_w = -r.lateral * velocity
        eta = eta_bed(r.total, self.particle_mass, f)
        outputs = DamperOutputs(
            f_b, f_w, f_b + f_w, r.bottom, r.lateral, r.total, r.collision, r.friction,
            amp, f, power, energy, r.series_x_collision, r.series_x_friction,
            1.0 if r.in_validity else 0.0, eta)

        def commit():
            self._commit_estimators(f_token, a_token)
            self._energy = energy
            self.outputs = outputs
            if not r.in_validity:
                self._note_validity(r, t, amp, f)
            if eta > ETA_FREE_MASS:
                self._warn_once("eta", f"eta_bed = {eta:.3g} > {ETA_FREE_MASS} at t = {t!r} s "
                                f"(V = {amp:.4g} m/s, f = {f:.4g} Hz): more damping than a "
                                "free mass of this powder can absorb on any dashpot; the "
                                "paper's model overestimates here. Use bed_model = 1, or "
                                "calibrate strain_rate_invariant and damping_scale to a "
                                "measured FRF")

        return outputs, commit

    def _note_validity(self, r, t, amp, f):
        where = f"at t = {t!r} s (V = {amp:.4g} m/s, f = {f:.4g} Hz)"
        if r.series_x_collision > 1.0:
            self._warn_once("x_c", f"collision series parameter x_c = "
                            f"{r.series_x_collision:.4g} > 1 {where}: outside the series' "
                            "validity")
        if r.series_x_friction > 1.0:
            self._warn_once("x_f", f"friction series parameter x_f = "
                            f"{r.series_x_friction:.4g} > 1 {where}: outside the series' "
                            "validity")
        if r.collision_clamped:
            self._warn_once("clamp_c", f"collision damping clamped at zero {where}")
        if r.friction_clamped:
            self._warn_once("clamp_f", f"friction damping clamped at zero {where}")


class BedCore(_Core):
    """One hole with the bouncing bed (bed_model 1, ``damper_fmu.component.bed``).

    The wall's acceleration over a step is that of the last two velocity
    inputs; the force is the bed's step-averaged force on the structure less
    its weight, -m (u(t+h) - u(t)) / h. The damping outputs are an
    equivalent dashpot c = 2 P / V^2, P the mean dissipated power over the
    last period (the impact losses and, with ``gas_drag = 1``, the gas's
    porous piston: damper-model.md section 11) and V the wall's velocity
    amplitude; they are diagnostics, the force is the coupling. The energy output
    is the impacts' and the gas's dissipation; ``gas_energy`` the gas's alone.
    One warning when the gas's pressure diffuses too slowly for the porous
    piston's quasi-static reading. With ``start_velocity`` the
    wall's velocity is linear from it to ``velocity`` over the step (the
    monolithic reference, which knows the step's end).
    """

    def __init__(self, params: DamperParameters, frequency: float = 10.0):
        super().__init__(params, frequency)
        self._bed = BedState()
        self._previous = None          # (velocity input, step) of the last step
        self._losses = AmplitudeEstimator()   # mean square of sqrt(loss/h): mean power
        self._gas = drag(params)       # the porous piston (zero with gas_drag 0)
        self.work = 0.0                # of the wall on the bed [J], for energy checks
        self.gas_energy = 0.0          # of it dissipated by the gas [J]

    def _compute(self, t, h, velocity, frequency, start_velocity=None):
        p = self.params
        f, f_token, amp, a_token = self._inputs(t, h, velocity, frequency)
        if start_velocity is not None:
            v0, accel = start_velocity, (velocity - start_velocity) / h
        elif self._previous is None:
            v0, accel = velocity, 0.0
            if self._bed.mode != "flight":
                self._bed.u = velocity        # at rest on the wall at the start
        else:
            v0, accel = velocity, (velocity - self._previous[0]) / self._previous[1]
        res = advance(self._bed, h, v0, accel, p, self._gas)
        m = self.particle_mass
        force = -m * (res.end.u - self._bed.u) / h
        dissipated = res.loss + res.gas               # the impacts' and the gas's
        mean_power, l_token = self._losses.peek(t, h, math.sqrt(dissipated / h), 1.0 / f)
        mean_power = 0.5 * mean_power * mean_power
        c = 2.0 * mean_power / (amp * amp) if amp > 0.0 else 0.0
        energy = self._energy + dissipated
        outputs = DamperOutputs(force, 0.0, force, c, 0.0, c, c, 0.0, amp, f, dissipated / h,
                                energy, 0.0, 0.0, 1.0, eta_bed(c, m, f))

        def commit():
            self._commit_estimators(f_token, a_token)
            self._losses.commit(l_token)
            self._bed, self._previous = res.end, (velocity, h)
            self._energy, self.work = energy, self.work + res.work
            self.gas_energy += res.gas
            self.outputs = outputs
            if p.lid == 1 and self.headspace <= 0.0:
                self._warn_once("locked", "no headspace above the bed (packing fills the "
                                "hole): the bed is locked to the wall and dissipates nothing")
            if self._gas.linear > 0.0 and diffusion_ratio(p, f) > VALIDITY_FRACTION:
                self._warn_once("diffusion", f"the gas's pressure diffuses through the bed in "
                                f"{diffusion_time(p):.3g} s, {diffusion_ratio(p, f):.2g} of "
                                f"the period at f = {f:.4g} Hz (the porous piston holds while "
                                f"it is below {VALIDITY_FRACTION:g}): its drag is "
                                "overestimated here")

        return outputs, commit

    @property
    def bed(self) -> BedState:
        """The bed's state after the last step."""
        return self._bed


class TableCore(_Core):
    """One hole with a describing-function table (bed_model 2, ``damper_fmu.component.table``).

    F = -kappa c(V, f) v - m_eff(V, f) a_w, with V and f from the estimators and
    the wall's acceleration a_w from the last three velocity inputs
    (:func:`wall_acceleration`). c and m_eff are the table's, interpolated in log
    Gamma per frequency and in log f, edge values held outside it (a warning each
    time the query leaves the table). The damping outputs are kappa c, split
    bottom/wall by Janssen's epsilon as c_eq is; ``power`` is -F v and ``energy``
    its integral. A table made for another hole, powder, packing or gas is refused
    (ParameterError); one without a setup header is accepted with a warning.
    """

    def __init__(self, params: DamperParameters, frequency: float = 10.0, table=None):
        super().__init__(params, frequency)
        if table is None:
            table = read_table(params.table_file)
        wrong = setup_mismatch(table, params)
        if wrong is not None:
            name, made_for, here = wrong
            raise ParameterError(name, here, f"the table {table.source} was made for "
                                 f"{name} = {made_for!r} (a table is one hole's: make one "
                                 "for this hole with python -m damper_fmu dem)")
        if table.setup is None:
            self._warn_once("setup", f"the table {table.source} has no setup header (a "
                            "measured table?): nothing checks that it was made for this "
                            "hole, powder and packing")
        self.table = table
        self._history = []
        self._outside = False

    def _compute(self, t, h, velocity, frequency, start_velocity=None):
        p = self.params
        f, f_token, amp, a_token = self._inputs(t, h, velocity, frequency)
        c, m_eff, outside = self.table.lookup(amp, f)
        c *= p.damping_scale
        if start_velocity is not None:
            accel = (velocity - start_velocity) / h
        else:
            accel = wall_acceleration(velocity, self._history)
        force = -c * velocity - m_eff * accel
        share = 1.0 / (1.0 + self.epsilon)
        power = -force * velocity
        energy = self._energy + power * h
        outputs = DamperOutputs(
            share * force, (1.0 - share) * force, force, share * c, (1.0 - share) * c, c, c,
            0.0, amp, f, power, energy, 0.0, 0.0, 0.0 if outside else 1.0,
            eta_bed(c, self.particle_mass, f))

        def commit():
            self._commit_estimators(f_token, a_token)
            self._history = [(velocity, h)] + self._history[:1]
            self._energy = energy
            self.outputs = outputs
            # each excursion, when it starts (no motion yet, V = 0, is none)
            outside_now = outside and amp > 0.0
            if outside_now and not self._outside:
                self.warnings.append(
                    f"V = {amp:.4g} m/s, f = {f:.4g} Hz (Gamma {amp * 2 * math.pi * f / p.gravity:.3g}) "
                    f"at t = {t!r} s is outside the table {self.table.source} "
                    f"({self.table.describe()}): its edge's values are used")
            self._outside = outside_now

        return outputs, commit


def make_core(params: DamperParameters, frequency: float = 10.0, table=None):
    """The core of ``params.bed_model``: :class:`DamperCore` (0), :class:`BedCore` (1)
    or :class:`TableCore` (2; ``table`` a :class:`damper_fmu.component.table.DescribingTable`,
    default read from ``params.table_file``).

    Parameters
    ----------
    frequency : float
        The frequency input to start from [Hz].
    """
    if params.bed_model == 1:
        return BedCore(params, frequency)
    if params.bed_model == 2:
        return TableCore(params, frequency, table)
    return DamperCore(params, frequency)
