"""A master that rolls a step back: the damper FMU's state saved and restored.

An FMI master with error control (or an iterative coupling) may take a step,
judge it, reject it and take it again in smaller pieces. It needs the FMU's
whole state (fmi2GetFMUstate / fmi2SetFMUstate; here also serialized to bytes
and read back, as a master that checkpoints to disk does). The bouncing bed
(bed_model = 1) in a wall moving as v(t) = V sin(2 pi f t), V = 0.3 m/s,
f = 12 Hz (Gamma = V 2 pi f / g = 2.3: the bed flies and strikes), steps of
H = 2 ms to t = 0.5 s; there the master

1. saves the state and serializes it,
2. takes a step of H (energy dissipated so far: E_full),
3. rejects it: restores the state and takes the same step again, which must
   give E_full bit for bit (a state that left anything out would not),
4. rejects it again: restores the serialized bytes and takes two steps of H/2.

Expected result: the repeated step equals the first bit for bit, and after
the two half steps E_half = 0.00531674 J, the energy a run that never rolled
back gives when it takes the same steps (tests/test_examples.py runs one).
"""

import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from damper_fmu.packaging.fmu_file import ensure_fmu

V, F, H, T_SAVE = 0.3, 12.0, 2e-3, 0.5

fmu = str(ensure_fmu(sys.argv[1] if len(sys.argv) > 1 else None))  # builds it on first use
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
unzipdir = extract(fmu)
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="hole")


def step(t, h):
    """One communication step from t: the wall's velocity at t held over it."""
    import math

    slave.setReal([vr["velocity"], vr["frequency"]], [V * math.sin(2 * math.pi * F * t), F])
    slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    return slave.getReal([vr["energy"]])[0]


slave.instantiate()
try:
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setInteger([vr["bed_model"]], [1])
    slave.exitInitializationMode()
    steps = round(T_SAVE / H)
    for n in range(steps):
        step(n * H, H)
    t = steps * H
    state = slave.getFMUState()                        # 1. save, and to bytes
    saved = slave.serializeFMUState(state)
    e_full = step(t, H)                                # 2. a step of H
    slave.setFMUState(state)                           # 3. rejected: the same step again
    again = step(t, H)
    slave.setFMUState(slave.deserializeFMUState(saved))  # 4. from the bytes: two halves
    step(t, H / 2)
    e_half = step(t + H / 2, H / 2)
    print(f"state: {len(saved)} bytes; E_full = {e_full:.6g} J, repeated bit for bit: "
          f"{again == e_full}; E_half = {e_half:.6g} J")
    slave.freeFMUState(state)
    slave.terminate()
finally:
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
