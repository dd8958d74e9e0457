"""The rig in the time domain: a hand-made co-simulation loop with the damper FMU.

Each communication step of length h the host (generalized-alpha on the beam's
finite elements) sends every hole's velocity v_j(t_n) to its FMU instance, the
FMU steps over [t_n, t_n + h] and returns its force F_j, and the beam takes
F_j at the hole (implicit coupling: the FMU's damping c_j enters the step):

    M a + C0 v + K u = F0 sin(2 pi f t) p_tip + sum_j F_j p_j,   F_j = -c_j v_j.

Driven at 1 N and f = 11.5 Hz at the tip, started on the harmonic-balance
prediction of its steady state (the stepped sine's seeded start) and
co-simulated for 20 periods, the tip's acceleration amplitude over the last
two periods is the steady state. Expected result (default case, h = 1e-4 s,
870 steps a period): |a_tip| / F0 = 10.64 (m/s^2)/N, equal to harmonic
balance on the same time stepping (the seed is its periodic orbit) and within
(w h)^2 ~ 5e-5 of the continuous harmonic balance.
"""

import math

import numpy as np

import beam_host as bh
from beam_host.experiments.stepped import min_steps, steady_state_seeds
from damper_fmu.packaging.fmu_file import ensure_fmu

ensure_fmu()   # the damper FMU, built on first use (library calls never build it)

case = bh.default_case()
f, F0, periods = 11.5, case.force_amplitude, 20
N = max(math.ceil(1.0 / (f * case.step)), min_steps("loaded"))   # whole periods
h = 1.0 / (f * N)
seed = steady_state_seeds(case, "loaded", [f])                   # harmonic balance, discrete
with bh.open_bank("fmu", bh.hole_parameters(case), f) as bank:   # one FMU instance per hole
    beam = bh.assemble(case, "loaded", bank.rigid_masses)
    master = bh.Master(beam, bank, "implicit", rho_inf=case.rho_inf)
    X = seed.X[0]
    # prime the dampers' amplitude estimators over one period, then start on the seed
    v_holes = seed.s_v[0] * (beam.holes.T @ X)
    for k in range(N):
        bank.step(k * h, h, (v_holes * np.exp(1j * 2 * math.pi * f * k * h)).real, f)
    master.set_harmonic(X, seed.s_v[0], seed.s_a[0], N * h)
    seg = None
    for _ in range(periods):
        seg = master.advance(N, h, beam.force_vector(6), F0, f, phase_origin=0.0)
tip = seg.acceleration[1:, 5]
t = seg.time[1:]
amplitude = abs(2.0 / N * np.exp(-2j * math.pi * f * t) @ tip) / F0
predicted = abs(seed.s_a[0] * (beam.points.T @ X))[5] / F0
print(f"|a_tip|/F0 = {amplitude:.2f} (m/s^2)/N at {f} Hz; harmonic balance "
      f"{predicted:.2f}; difference {100 * (amplitude / predicted - 1):.3f} %")
