"""The solvers: how a structure and its dampers are advanced or balanced.

Generalized-alpha time steps and their steady-state symbols (``integrator``),
the coupling schemes between the structure and the damper bank
(``coupling``), the co-simulation master (``cosim``), harmonic balance with
the dampers' describing function (``harmonic``) and resonance peaks refined
between grid points (``peaks``). They take a structure and a damper bank and
know nothing of cases, commands or files.
"""
