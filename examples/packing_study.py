"""How the first tip resonance falls with the packing ratio (paper Fig. 11).

For every packing ratio alpha_p the resonance peaks of the first mode at P6
are found without powder (a_f, the linear beam) and with it (a_p, harmonic
balance), each refined to its maximum; the metrics are the peak drop
Delta a = a_f - a_p (eq 23) and Delta a / m_p (eq 24, m_p the powder of all
four holes).

Expected result (default case): a_p falls from 12.59 to 1.62 (m/s^2)/N as
alpha_p goes from 0.35 to 0.9, so Delta a grows from 400.0 to 411.0, while
Delta a / m_p falls from about 17800 to 7100 (m/s^2)/(N kg): the first peak is
almost fully suppressed already, and more powder adds mass faster than it
removes peak.
"""

import beam_host as bh

case = bh.default_case()
study = bh.run_study(case, "packing", [0.35, 0.57, 0.9], point=6, modes=1)
for r in study.rows:
    p = r.peak
    print(f"packing {r.value:.2f}: m_p = {1000 * p.particle_mass:.1f} g, "
          f"a_p = {p.a_p:.2f}, delta_a = {p.delta_a:.1f}, "
          f"delta_a/m_p = {p.delta_a_per_mass:.0f}")
