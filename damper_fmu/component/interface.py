"""The FMU's variables (spec section 7): names, units and descriptions.

One table that the pythonfmu slave registers from and that ``build_fmu.py``
reads to add units to the model description. Standard library only.
"""

from __future__ import annotations

from .model import PARAMETER_INFO, DamperParameters

__all__ = ["INPUTS", "OUTPUTS", "CALCULATED", "PARAMETERS", "SWITCHES", "UNITS"]

#: name -> (unit, start, description)
INPUTS = {
    "velocity": ("m/s", 0.0, "Cavity velocity along the hole axis, held over the step"),
    "frequency": ("Hz", 10.0, "Vibration frequency: drive frequency or the mode's frequency"),
}

#: name -> (unit, description)
OUTPUTS = {
    "force_bottom": ("N", "Force of the particles on the hole bottom, -c_b v"),
    "force_lateral": ("N", "Force of the particles on the hole wall, -c_w v"),
    "force": ("N", "Total particle force on the structure, force_bottom + force_lateral; with "
              "bed_model 1 the bed's contact force and impulses over the step less its weight"),
    "damping_bottom": ("N.s/m", "Bottom share of the equivalent damping, c_eq/(1+epsilon)"),
    "damping_lateral": ("N.s/m", "Wall share of the equivalent damping, epsilon c_eq/(1+epsilon)"),
    "damping": ("N.s/m", "Equivalent viscous damping c_eq (eq 14); with bed_model 1 the "
                "dashpot that dissipates the last period's impact losses (a diagnostic)"),
    "damping_collision": ("N.s/m", "Collision part of the damping (eq 5, clamped at 0)"),
    "damping_friction": ("N.s/m", "Friction part of the damping (eq 10, clamped at 0)"),
    "velocity_amplitude": ("m/s", "Velocity amplitude V used by the model"),
    "frequency_used": ("Hz", "Frequency f used by the model"),
    "power": ("W", "Dissipated power c_eq v^2, never negative"),
    "energy": ("J", "Energy dissipated since the start: sum of c_eq v^2 h, or of the impact "
               "losses with bed_model 1"),
    "series_x_collision": ("1", "Collision series parameter sqrt(alpha V/f); valid <= 1"),
    "series_x_friction": ("1", "Friction series parameter V sqrt(alpha1/f); valid <= 1"),
    "in_validity": ("1", "1 when both series parameters are <= 1 and nothing was clamped, else 0 "
                    "(always 1 with bed_model 1, which has no series)"),
    "eta_bed": ("1", "Bed-inertia ratio c/(m_p 2 pi f): above 0.5 more damping than a free mass "
                "of the powder can absorb on any dashpot; 4/pi bounds a plastic bed"),
}

#: name -> (unit, description); attributes of DamperCore of the same name
CALCULATED = {
    "particle_mass": ("kg", "Mass of the powder in the hole (eq 21)"),
    "rigid_mass": ("kg", "Mass the host adds rigidly at the hole: particle_mass with bed_model 0, "
                   "0 with bed_model 1 (its inertia is inside the FMU)"),
    "headspace": ("m", "Free height above the powder bed, hole_depth - bed height"),
    "epsilon": ("1", "Janssen split ratio epsilon = f_w/f_b (eq 20)"),
    "janssen_coefficient": ("1", "Janssen coefficient J = 1 - sin(atan(particle_friction))"),
    "static_force_bottom": ("N", "Static weight carried by the hole bottom (eq 18)"),
    "static_force_lateral": ("N", "Static weight carried by the hole wall (eq 19)"),
}

#: The Integer parameters; every other parameter is Real.
SWITCHES = DamperParameters.switches()

#: name -> (unit, description) for every parameter
PARAMETERS = {name: (info.unit, f"{info.description}; allowed: {info.allowed}")
              for name, info in PARAMETER_INFO.items()}

#: unit name -> SI base-unit exponents, for the model description
UNITS = {
    "m": {"m": 1},
    "kg": {"kg": 1},
    "kg/m3": {"kg": 1, "m": -3},
    "1/s2": {"s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "Hz": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "W": {"kg": 1, "m": 2, "s": -3},
    "J": {"kg": 1, "m": 2, "s": -2},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "1": {},
}
