"""FMU state (damper-model.md section 7; interfaces.md, round 4): both FMUs save
and restore their whole internal state through fmpy's getFMUState, setFMUState,
serializeFMUState and deserializeFMUState.

- the capability flags are true and needsExecutionTool is false;
- a state set back gives the continuation after the get bit for bit, for the
  paper's model, the bouncing bed (with the gas) and the shipped DEM table, and
  for Structure.fmu; deserialized into a fresh instance, the same;
- a state is set back any number of times (the rollback master's use);
- bytes that are not a state, a state of the other FMU and damaged bytes are
  refused with fmi2Error, and the instance carries on.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pytest

from beam_host.case import default_case
from beam_host.dampers.dem_tables import matching_table
from damper_fmu.importer.fmi import ExtractedFmu, FmuError, FmuInstance

#: What a damper step reads back: everything that carries the state.
DAMPER_OUTPUTS = ("force", "force_bottom", "force_lateral", "damping", "velocity_amplitude",
                  "frequency_used", "power", "energy", "eta_bed")
H, F = 2e-4, 75.0           # step [s], drive [Hz]
#: steps before the state is taken, and of each continuation
BEFORE, AFTER = 600, 400


def _drive(t: float) -> float:
    """The wall's velocity [m/s]: mode 2's frequency at Γ ≈ 2.5, so that the bed flies."""
    return 0.052 * math.sin(2 * math.pi * F * t) + 0.01 * math.sin(2 * math.pi * 11.0 * t)


def _run(inst: FmuInstance, n0: int, n: int) -> np.ndarray:
    """Steps n0 .. n0+n-1 at t = n·H, the damper's outputs after each."""
    out = []
    for k in range(n0, n0 + n):
        t = k * H
        inst.set(velocity=_drive(t), frequency=F)
        inst.step(t, H)
        out.append(inst.get(*DAMPER_OUTPUTS))
    return np.array(out)


def _damper_parameters(bed_model: int) -> dict:
    case = default_case()
    p = asdict(case.dampers[0])
    p["bed_model"] = bed_model
    if bed_model == 2:
        p["table_file"] = str(matching_table(case))
    return p


@pytest.mark.parametrize("bed_model", [0, 1, 2])
def test_a_damper_state_set_back_or_moved_continues_bit_for_bit(fmu, bed_model):
    params = _damper_parameters(bed_model)
    with FmuInstance(fmu, "first") as a:
        a.initialize(0.0, **params)
        _run(a, 0, BEFORE)
        state = a.get_state()
        want = _run(a, BEFORE, AFTER)
        a.set_state(state)
        again = _run(a, BEFORE, AFTER)
        a.set_state(state)                              # any number of times
        third = _run(a, BEFORE, AFTER)
        data = a.serialize(state)
        a.free_state(state)
    assert np.isfinite(want).all() and np.ptp(want[:, 0]) > 0, "the damper did something"
    np.testing.assert_array_equal(again, want, err_msg=f"bed_model {bed_model}: set back")
    np.testing.assert_array_equal(third, want, err_msg=f"bed_model {bed_model}: set back twice")
    with FmuInstance(fmu, "fresh") as b:
        b.initialize(0.0)                               # default parameters: all replaced
        moved = b.deserialize(data)
        b.set_state(moved)
        got = _run(b, BEFORE, AFTER)
        b.free_state(moved)
        assert b.get("bed_model") == [bed_model], "the parameters come with the state"
    np.testing.assert_array_equal(got, want, err_msg=f"bed_model {bed_model}: deserialized "
                                  "into a fresh instance")


def test_the_bed_state_holds_its_flight_and_its_energy(fmu):
    """Set back mid-flight, the bed's dissipated energy returns to its value at the
    get (the bed, not only the outputs, is restored)."""
    with FmuInstance(fmu, "bed") as a:
        a.initialize(0.0, **_damper_parameters(1))
        _run(a, 0, BEFORE)
        energy = a.get("energy")[0]
        state = a.get_state()
        _run(a, BEFORE, AFTER)
        assert a.get("energy")[0] > energy, "the bed dissipates"
        a.set_state(state)
        assert a.get("energy") == [energy], "the energy is the state's"
        a.free_state(state)


def test_bytes_that_are_not_a_state_are_refused_and_the_instance_carries_on(fmu):
    """Without the state's header and this model's name: fmi2Error at deserialize,
    one line naming the call; the instance still steps."""
    with FmuInstance(fmu, "refusing") as a:
        a.initialize(0.0, **_damper_parameters(1))
        _run(a, 0, 50)
        for bad in (b"not a state at all", b"NOPD-FMU-STATE\x00Structure 0123", b""):
            with pytest.raises(FmuError, match="fmi2DeSerializeFMUstate: .* not a serialized "
                               "state of a ParticleDamper FMU"):
                a.deserialize(bad)
        _run(a, 50, 10)                                  # still alive


def test_a_refused_state_is_fmi2Error_and_the_unchanged_instance_steps_on(fmu):
    """fmi2SetFMUstate's own status for a truncated state is fmi2Error (3), not
    pythonfmu's fmi2Fatal (4): the docs promise an unchanged instance, and a
    conforming master abandons the run after Fatal. The continuation after the
    refusal is bit for bit the one of an instance that was never offered it."""
    from damper_fmu.importer.fmi import _c_function

    params = _damper_parameters(1)
    with FmuInstance(fmu, "reference") as ref:
        ref.initialize(0.0, **params)
        want = _run(ref, 0, 200)
    with FmuInstance(fmu, "refusing") as a:
        a.initialize(0.0, **params)
        first = _run(a, 0, 100)
        state = a.get_state()
        data = a.serialize(state)
        a.free_state(state)
        bad = a.deserialize(data[:-10])
        status = _c_function(a.slave, "fmi2SetFMUstate")(a.slave.component, bad)
        errors = a.messages(3)
        rest = _run(a, 100, 100)
        a.free_state(bad)
    assert status == 3, f"fmi2SetFMUstate returned {status}, not fmi2Error (3): {errors}"
    assert any("does not load" in m for m in errors), f"no reason logged: {errors}"
    np.testing.assert_array_equal(np.vstack([first, rest]), want,
                                  err_msg="the instance changed after a refused state")


@pytest.mark.parametrize("cut", ["tag", "payload"])
def test_a_truncated_state_is_refused_at_set(fmu, cut):
    """The header's right, the rest is cut short (in the tag, in the pickle):
    fmi2SetFMUstate fails with the reason (pythonfmu reports an error there as fatal)
    and the importer survives."""
    with FmuInstance(fmu, "truncated") as a:
        a.initialize(0.0, **_damper_parameters(1))
        state = a.get_state()
        data = a.serialize(state)
        a.free_state(state)
        short = data[:40] if cut == "tag" else data[:-10]
        bad = a.deserialize(short)
        with pytest.raises(FmuError, match="fmi2SetFMUstate.*(not a serialized state|does "
                           "not load)"):
            a.set_state(bad)


def test_a_damaged_state_is_refused_at_set_and_never_unpickled(fmu, tmp_path):
    """Bytes with the right header but a payload that names another callable
    (os.system) are not run: fmi2SetFMUstate fails (pythonfmu reports it as fatal)
    and the importer survives."""
    import pickle

    evil = pickle.dumps(__import__("os").system, protocol=4)
    with FmuInstance(fmu, "damaged") as a:
        a.initialize(0.0)
        state = a.get_state()
        header = a.serialize(state).split(b"\x00", 2)
        a.free_state(state)
        bad = a.deserialize(header[0] + b"\x00" + header[1] + b"\x00" + evil)
        with pytest.raises(FmuError, match="not one of the FMU's classes"):
            a.set_state(bad)


@pytest.fixture(scope="module")
def structure(tmp_path_factory):
    from beam_host.interop.structure_fmu import build_structure_fmu

    path = build_structure_fmu(default_case(), tmp_path_factory.mktemp("structure"))
    with ExtractedFmu(path) as fmu:
        yield fmu


def _structure_run(inst: FmuInstance, n0: int, n: int, names) -> np.ndarray:
    out = []
    for k in range(n0, n0 + n):
        t = k * H
        inst.set(F_H1=0.3 * math.sin(2 * math.pi * 40.0 * t))
        inst.step(t, H)
        out.append(inst.get(*names))
    return np.array(out)


def test_a_structure_state_set_back_or_moved_continues_bit_for_bit(structure):
    names = [n for n in structure.variables if n.startswith(("v_", "a_"))] + ["energy"]
    params = dict(excitation_amplitude=1.0, excitation_frequency=23.0, rigid_mass_H2=0.002)
    with FmuInstance(structure, "first") as a:
        a.initialize(0.0, **params)
        _structure_run(a, 0, BEFORE, names)
        state = a.get_state()
        want = _structure_run(a, BEFORE, AFTER, names)
        a.set_state(state)
        again = _structure_run(a, BEFORE, AFTER, names)
        data = a.serialize(state)
        a.free_state(state)
    assert np.ptp(want[:, 0]) > 0, "the structure moved"
    np.testing.assert_array_equal(again, want, err_msg="Structure.fmu: set back")
    with FmuInstance(structure, "fresh") as b:
        b.initialize(0.0)
        moved = b.deserialize(data)
        b.set_state(moved)
        got = _structure_run(b, BEFORE, AFTER, names)
        b.free_state(moved)
    np.testing.assert_array_equal(got, want, err_msg="Structure.fmu: deserialized into a "
                                  "fresh instance")


def test_a_damper_state_is_refused_by_the_structure(fmu, structure):
    with FmuInstance(fmu, "damper") as a:
        a.initialize(0.0)
        state = a.get_state()
        data = a.serialize(state)
        a.free_state(state)
    with FmuInstance(structure, "structure") as b:
        b.initialize(0.0)
        with pytest.raises(FmuError, match="not a serialized state of a Structure FMU"):
            b.deserialize(data)


@pytest.mark.parametrize("which", ["damper", "structure"])
def test_both_fmus_declare_the_state_and_no_execution_tool(fmu, structure, which):
    cosim = (fmu if which == "damper" else structure).model_description.coSimulation
    assert cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate, vars(cosim)
    assert not cosim.needsExecutionTool, vars(cosim)
