"""Bad input through the FMU: clear FMI log messages, no state change."""

import math

import pytest
from fmpy.fmi1 import FMICallException

from damper_fmu.component.dynamics import OUTPUT_NAMES, DamperCore
from damper_fmu.component.model import DamperParameters, PARAMETER_INFO
from damper_fmu.importer.fmi import ERROR, FATAL, WARNING, FmuInstance
from fmi_helpers import instance


# One value outside the range of every parameter (spec section 1).
OUT_OF_RANGE = {
    "packing_ratio": 1.25, "particle_density": -3.0, "particle_diameter": 0.0,
    "restitution": 1.5, "particle_friction": -0.2, "wall_friction": -1.0,
    "strain_rate_invariant": 0.0, "hole_diameter": -0.01, "hole_depth": 0.0,
    "gas_density": -1.0, "gravity": 0.0, "coefficient_set": 2, "amplitude_mode": -1,
    "frequency_source": 7, "damping_scale": 120.0, "packing_definition": 3,
    "bulk_packing": 0.8, "bed_model": 3, "bed_restitution": 1.0, "lid": -1,
    "gas_drag": 2, "gas_viscosity": -1e-5, "particle_modulus": -1.0, "particle_poisson": 0.5,
}


def test_every_parameter_is_covered():
    """Every numeric parameter; the String table_file has no range (a bad file fails
    bed_model 2's initialisation, tests/test_table.py)."""
    numeric = set(PARAMETER_INFO) - set(DamperParameters.strings())
    assert set(OUT_OF_RANGE) == numeric, set(OUT_OF_RANGE) ^ numeric


@pytest.mark.parametrize("name,value", sorted(OUT_OF_RANGE.items()))
def test_parameter_out_of_range_fails_exit_initialization(fmu, name, value):
    inst = FmuInstance(fmu)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        lo, hi = PARAMETER_INFO[name].minimum, PARAMETER_INFO[name].maximum
        outside = (lo is not None and value < lo) or (hi is not None and value > hi)
        if outside:
            # outside the model description's min/max: fmi2Error at once (the
            # trampoline), and the value is passed on all the same
            with pytest.raises(FMICallException) as info:
                inst.set(**{name: value})
            assert "status 3" in str(info.value), str(info.value)
        else:
            inst.set(**{name: value})
        with pytest.raises(FMICallException) as info:
            inst.slave.exitInitializationMode()
        assert "status 4" in str(info.value) or "fatal" in str(info.value).lower()
    finally:
        inst.close()
    text = "\n".join(inst.messages(ERROR) + inst.messages(FATAL))
    assert name in text, f"log does not name {name}: {inst.log}"
    shown = repr(value) if name in DamperParameters.switches() else repr(float(value))
    assert shown in text, f"log does not give the value {shown}: {text}"
    allowed = PARAMETER_INFO[name].allowed.split(":")[0]
    assert allowed.split()[0] in text and any(op in text for op in ("<", ">", "in {")), \
        f"log does not give the range: {text}"


def test_particle_not_smaller_than_hole_names_both(fmu):
    inst = FmuInstance(fmu)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.set(particle_diameter=0.02)
        with pytest.raises(FMICallException):
            inst.slave.exitInitializationMode()
    finally:
        inst.close()
    text = "\n".join(inst.messages(ERROR) + inst.messages(FATAL))
    assert "particle_diameter = 0.02" in text and "hole_diameter = 0.01" in text, text


BAD_STEPS = [
    ("velocity", math.nan, 0), ("velocity", math.inf, 0), ("velocity", -math.inf, 1),
    ("frequency", math.nan, 0), ("frequency", math.inf, 1), ("frequency", 0.0, 0),
    ("frequency", -5.0, 0),
]


@pytest.mark.parametrize("name,value,source", BAD_STEPS)
def test_bad_input_fails_do_step_and_leaves_state(fmu, name, value, source):
    h = 1e-3
    core = DamperCore(DamperParameters(frequency_source=source), 20.0)
    with instance(fmu, frequency_source=source, frequency=20.0) as fm:
        for k in range(5):
            fm.set(velocity=0.05 * (-1) ** k, frequency=20.0)
            fm.step(k * h, h)
            core.step(k * h, h, 0.05 * (-1) ** k, 20.0)
        before = fm.get(*OUTPUT_NAMES)
        fm.set(**{name: value})
        with pytest.raises(FMICallException) as info:
            fm.slave.doStep(5 * h, h)
        assert "discard" in str(info.value).lower(), str(info.value)
        assert fm.get(*OUTPUT_NAMES) == before, "outputs changed by a rejected step"
        errors = fm.messages(ERROR)
        assert len(errors) == 1 and name in errors[0] and "must be" in errors[0], fm.log
        # the next good step continues as if the bad one never happened
        fm.set(velocity=0.05, frequency=20.0)
        fm.step(5 * h, h)
        after = fm.get(*OUTPUT_NAMES)
    expected = core.step(5 * h, h, 0.05, 20.0)
    assert after == pytest.approx(list(expected), rel=1e-15), "state was changed"
    for out in after:
        assert math.isfinite(out)


def test_non_positive_frequency_is_fine_while_estimated(fmu):
    """frequency <= 0 fails only while it is the frequency in use."""
    f, h = 25.0, 1e-3
    with instance(fmu, frequency_source=1, frequency=f) as fm:
        for k in range(200):
            fm.set(velocity=0.01 * math.sin(2 * math.pi * f * k * h + 0.1), frequency=f)
            fm.step(k * h, h)
        fm.set(frequency=0.0)
        fm.step(200 * h, h)       # uses the estimate: no failure
        (f_used,) = fm.get("frequency_used")
    assert f_used == pytest.approx(f, rel=1e-2)


def test_doubtful_values_warn_once_per_condition(fmu):
    with instance(fmu, packing_ratio=0.8, amplitude_mode=1) as fm:
        for k in range(20):
            fm.set(velocity=30.0 * (-1) ** k, frequency=12.0)   # far outside the series
            fm.step(k * 1e-3, 1e-3)
        (valid,) = fm.get("in_validity")
        warnings = fm.messages(WARNING)
    assert valid == 0.0
    assert sum("random close packing" in w for w in warnings) == 1, warnings
    assert sum("x_c" in w for w in warnings) == 1, warnings
    assert sum("x_f" in w for w in warnings) == 1, warnings
    assert sum("friction damping clamped" in w for w in warnings) == 1, warnings
    assert len(warnings) == len(set(warnings)), f"repeated warnings: {warnings}"
    with instance(fmu) as fm:
        fm.set(velocity=1e-3, frequency=12.0)
        fm.step(0.0, 1e-3)
        assert fm.messages(WARNING) == [], "defaults at small V are not doubtful"


def test_eta_bed_above_one_half_warns_once_with_the_paper_s_model(fmu):
    """eta_bed = c_eq / (m_p 2 pi f); one warning the first time it exceeds 0.5,
    naming the value and pointing to bed_model = 1 and to calibration."""
    from damper_fmu.component.model import evaluate, particle_mass

    p = DamperParameters()
    with instance(fmu, amplitude_mode=1) as fm:
        for k in range(20):
            fm.set(velocity=0.1 * (-1) ** k, frequency=12.0)    # eta 2.9 (spec worked values)
            fm.step(k * 1e-3, 1e-3)
        (eta,) = fm.get("eta_bed")
        warnings = fm.messages(WARNING)
    expected = evaluate(p, 0.1, 12.0).total / (particle_mass(p) * 2 * math.pi * 12.0)
    assert eta == expected, f"eta_bed {eta} vs c_eq/(m_p w) = {expected}"
    eta_lines = [w for w in warnings if "eta_bed" in w]
    assert len(eta_lines) == 1, warnings
    assert f"{eta:.3g}" in eta_lines[0] and "bed_model = 1" in eta_lines[0] \
        and "calibrate" in eta_lines[0], eta_lines[0]
    with instance(fmu, amplitude_mode=1) as fm:
        fm.set(velocity=1e-6, frequency=12.0)          # eta 0.03: no warning
        fm.step(0.0, 1e-3)
        assert not [w for w in fm.messages(WARNING) if "eta_bed" in w], fm.messages(WARNING)


@pytest.mark.parametrize("name,value", [("packing_ratio", 1.25), ("bed_model", 3)])
def test_fmpy_simulate_with_a_value_outside_min_max_gets_fmi2error(fmu_path, name, value):
    """fmpy's simulate_fmu sets the start value; the FMU (its trampoline, from the
    model description's min/max) answers fmi2Error, status 3, logging the name,
    value and range; fmpy raises and the importer exits cleanly."""
    import subprocess
    import sys

    script = f"""
from fmpy import simulate_fmu
lines = []
try:
    simulate_fmu({str(fmu_path)!r}, stop_time=0.01, step_size=1e-3,
                 start_values={{{name!r}: {value!r}}}, logger=lambda *a: lines.append(a[-1]))
except Exception as err:
    print("RAISED", err)
print("LOG", [x.decode() if isinstance(x, bytes) else x for x in lines])
print("EXITED")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "failed with status 3 (error)" in done.stdout, done.stdout
    assert f"{name} = {value}: outside its range" in done.stdout, done.stdout
    assert done.stdout.rstrip().endswith("EXITED"), done.stdout
