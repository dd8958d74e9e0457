"""The describing functions harmonic balance needs: D(V, f) of a hole's damper, the
complex first-harmonic force per velocity amplitude under v_w = V sin ωt (the
hole's force phasor is D times its velocity phasor; a dashpot's D is −c).

- the bouncing bed (bed_model 1): :class:`BedDescribing`, from
  :func:`damper_fmu.component.bed.describing_function` on a grid of nodes;
- a describing-function table (bed_model 2): :class:`TableDescribing`,
  D = −(κ c + iω m_eff) from :mod:`damper_fmu.component.table`.

The paper's dashpot (bed_model 0) has no describer here: its c_eq(V, f) is the
damper's own output in instantaneous mode (one ``doStep`` of the FMU or the
in-process core), which the host's banks read.

With ``step`` (a time step h [s]), the rigid part of D is the stepping's own
inertia at that step instead of the continuous one: what a stepped sine's
periodic steady state has, for harmonic balance on the time stepping.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import replace

from damper_fmu.component.bed import describing_function, gas_share as bed_gas_share, \
    rigid_describing_function
from damper_fmu.component.gas import drag
from damper_fmu.component.model import DamperParameters, eta_bed, evaluate, headspace, particle_mass
from damper_fmu.component.table import read_table

__all__ = ["BedDescribing", "TableDescribing", "describer", "inertia_ratio", "gas_share"]

#: The beds' nodes, D / (m w) by (restitution, lid, gravity, steps, k_gamma, k_eta),
#: shared by every dry bed of the process.
_NODES: dict = {}
_CANONICAL_HEADSPACE = 1e-3


class BedDescribing:
    """D(V, f) of one bouncing bed (:func:`damper_fmu.component.bed.describing_function`).

    In the wall's frame the dry bed's motion depends only on Γ = V ω / g and on
    the headspace in units of g / ω², η_H = H ω² / g (besides e_b, the lid and
    the steps per period): D / (m ω) is one function of (Γ, η_H) for every
    frequency and every hole. It is computed once per process (for a canonical
    hole, so every bed gets the same digits) per node of a log grid (factor 1.1
    in Γ, 1.2 in η_H) as a sweep needs it (128 steps per period unless ``steps``
    says otherwise, 6 periods to settle, the first harmonic over 8: within about
    2 % of a describing function with 4 times the steps and periods, where the
    bed's motion is regular; the error falls about as 1/steps and is rough in
    the parameters, e.g. ±1.5 % from one e_b to the next 0.01 at 128 steps,
    ±0.3 % at 1024), and interpolated bilinearly in (log Γ, log η_H). Below
    Γ = 1 the bed rests and D is the rigid body's, exactly.

    With the gas (``gas_drag = 1``) two more groups enter, the drag's rates over ω
    (A H a / (m ω), A H b g / (m ω²)): for one hole every group but Γ is a function
    of ω, so the nodes are that hole's own, on a grid of (Γ, f) (factor 1.1 in Γ,
    √1.2 in f: the dry grid's step in η_H ∝ f²), shared by the holes with the same
    parameters.
    """

    GAMMA_GROWTH, HEADSPACE_GROWTH = 1.1, 1.2
    STEPS, WARMUP, PERIODS = 128, 6, 8      # the describing function's simulation

    FREQUENCY_GROWTH = math.sqrt(HEADSPACE_GROWTH)

    def __init__(self, params: DamperParameters, steps: int | None = None):
        self.params = params
        self.steps = int(steps or self.STEPS)
        self.mass = particle_mass(params)
        self.headspace = headspace(params) if params.lid == 1 else math.inf
        gas = drag(params)
        self.gas = gas.linear > 0.0 or gas.quadratic > 0.0

    def _node(self, kg: int, ke) -> complex:
        """D / (m w) at Γ = 1.1^kg, η_H = 1.2^ke (ke None: no lid)."""
        key = (self.params.bed_restitution, self.params.lid, self.params.gravity, self.steps,
               kg, ke)
        node = _NODES.get(key)
        if node is None:
            node = _NODES[key] = self._compute_node(kg, ke)
        return node

    def _compute_node(self, kg: int, ke) -> complex:
        """D / (m w) of a canonical bed (headspace 1 mm, fill 1/2): every bed with the
        same restitution, lid and gravity shares the node, bit for bit, whichever
        hole asked for it first."""
        p = replace(self.params, packing_definition=1, packing_ratio=0.5,
                    hole_depth=2 * _CANONICAL_HEADSPACE)
        g, mass = p.gravity, particle_mass(p)
        # a frequency at which the headspace is eta_H g / w^2 (any, without a lid)
        w = 2 * math.pi if ke is None else \
            math.sqrt(self.HEADSPACE_GROWTH ** ke * g / _CANONICAL_HEADSPACE)
        f = w / (2 * math.pi)
        if kg == 0:
            d = rigid_describing_function(mass, f)
        else:
            d = describing_function(p, self.GAMMA_GROWTH ** kg * g / w, f, self.steps,
                                    self.WARMUP, self.PERIODS)
        return d / (mass * w)

    def _gas_node(self, kg: int, kf: int) -> complex:
        """D / (m w) of this very bed at Γ = 1.1^kg, f = √1.2^kf [Hz] (with the gas)."""
        key = (self.params, self.steps, kg, kf)
        node = _NODES.get(key)
        if node is None:
            f = self.FREQUENCY_GROWTH ** kf
            w = 2 * math.pi * f
            d = rigid_describing_function(self.mass, f) if kg == 0 else describing_function(
                self.params, self.GAMMA_GROWTH ** kg * self.params.gravity / w, f, self.steps,
                self.WARMUP, self.PERIODS)
            node = _NODES[key] = d / (self.mass * w)
        return node

    def _interpolated(self, gamma: float, w: float) -> complex:
        x = math.log(gamma) / math.log(self.GAMMA_GROWTH)
        kg = int(math.floor(x))
        if self.gas:
            y = math.log(w / (2 * math.pi)) / math.log(self.FREQUENCY_GROWTH)
            kf = int(math.floor(y))
            return sum(wg * wf * self._gas_node(kg + dg, kf + df)
                       for dg, wg in ((0, kg + 1 - x), (1, x - kg))
                       for df, wf in ((0, kf + 1 - y), (1, y - kf)))
        if self.headspace == math.inf:
            return (kg + 1 - x) * self._node(kg, None) + (x - kg) * self._node(kg + 1, None)
        y = math.log(self.headspace * w * w / self.params.gravity) \
            / math.log(self.HEADSPACE_GROWTH)
        ke = int(math.floor(y))
        total = 0j
        for dg, wg in ((0, kg + 1 - x), (1, x - kg)):
            for de, we in ((0, ke + 1 - y), (1, y - ke)):
                total += wg * we * self._node(kg + dg, ke + de)
        return total

    def __call__(self, amplitude: float, f: float, step: float | None = None) -> complex:
        """D [N·s/m] at velocity amplitude ``amplitude`` [m/s] and ``f`` [Hz]; with
        ``step`` [s] the rigid part is the stepping's own inertia at that step."""
        w = 2.0 * math.pi * f
        gamma = amplitude * w / self.params.gravity
        if gamma <= 1.0 or self.mass == 0.0 or self.headspace <= 0.0:
            return rigid_describing_function(self.mass, f, step)
        d = self._interpolated(gamma, w) * self.mass * w
        if step is not None:       # the stepping's own inertia, as at rest
            d += rigid_describing_function(self.mass, f, step) \
                - rigid_describing_function(self.mass, f)
        return d


class TableDescribing:
    """D(V, f) = −(κ c(V, f) + iω m_eff(V, f)) of a tabulated damper (bed_model 2).
    With ``step`` the inertial part is the FMU's own second-order backward
    difference of the velocity inputs at that step: m (3 − 4 z⁻¹ + z⁻²) / (2h),
    z = e^{iωh}."""

    def __init__(self, params: DamperParameters, table=None):
        self.table = table if table is not None else read_table(params.table_file)
        self.scale = params.damping_scale

    def __call__(self, amplitude: float, f: float, step: float | None = None) -> complex:
        c, m, _ = self.table.lookup(amplitude, f)
        w = 2.0 * math.pi * f
        if step is None:
            inertia = 1j * w * m
        else:
            zi = cmath.exp(-1j * w * step)
            inertia = m * (3.0 - 4.0 * zi + zi * zi) / (2.0 * step)
        return -(self.scale * c + inertia)


def describer(params: DamperParameters, bed_steps: int | None = None):
    """The describing function of ``params``' bed model: :class:`BedDescribing` (1) or
    :class:`TableDescribing` (2); None for the paper's dashpot (0), whose c_eq is the
    damper's own output."""
    if params.bed_model == 1:
        return BedDescribing(params, bed_steps)
    if params.bed_model == 2:
        return TableDescribing(params)
    return None


def inertia_ratio(p: DamperParameters, amplitude: float, frequency: float) -> float:
    """η_bed = c / (m_p ω) at velocity amplitude V [m/s] and frequency f [Hz], c the
    model's dissipative damping there: c_eq (bed_model 0), the describing function's
    −Re D (bed_model 1) or the table's κ c (bed_model 2). Bounds: 0.5 (a free mass on
    any dashpot), 4/π (a perfectly plastic bed striking twice a cycle)."""
    m = particle_mass(p)
    if p.bed_model == 0:
        return eta_bed(evaluate(p, amplitude, frequency).total, m, frequency)
    if p.bed_model == 2:
        c = read_table(p.table_file).lookup(amplitude, frequency)[0]
        return eta_bed(p.damping_scale * c, m, frequency)
    dissipative = -describing_function(p, amplitude, frequency).real + 0.0   # no -0.0
    return eta_bed(dissipative, m, frequency)


def gas_share(p: DamperParameters, amplitude: float, frequency: float) -> float | None:
    """The gas's share [1] of the hole's dissipation at velocity amplitude V [m/s] and
    f [Hz]: the bouncing bed's own (its stepping, :func:`damper_fmu.component.bed.gas_share`),
    a table's ``gas_share`` column (None without one), None for the paper's dashpot
    (the porous piston is not in it)."""
    if p.bed_model == 1:
        return bed_gas_share(p, amplitude, frequency)
    if p.bed_model == 2:
        return read_table(p.table_file).gas_share(amplitude, frequency)
    return None
