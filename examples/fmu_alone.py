"""The damper FMU alone, driven through fmpy as any FMI importer would.

One instance, instantaneous mode (amplitude_mode = 1): the model's
equivalent damping at the velocity amplitude V and frequency f it is given,

    c_eq = c_c + c_f,  c_c = c1 V^(1/2) + c2 V - c3 V^(3/2),
                        c_f = c11 V + c21 V^2 - c31 V^3      (eqs 5, 10, 14)

Expected result (default parameters, f = 12 Hz, V = 0.01 m/s; the worked
values of the damper specification): c_eq = 0.180273 N.s/m, the force
-c_eq v = -1.80273 mN, and after ten steps of 1 ms the energy
10 c_eq V^2 h = 1.80273e-07 J.
"""

import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from damper_fmu.packaging.fmu_file import ensure_fmu

fmu = str(ensure_fmu(sys.argv[1] if len(sys.argv) > 1 else None))  # builds it on first use
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
unzipdir = extract(fmu)
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="hole")
slave.instantiate()
try:
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setInteger([vr["amplitude_mode"]], [1])
    slave.exitInitializationMode()
    h = 1e-3
    for n in range(10):
        slave.setReal([vr["velocity"], vr["frequency"]], [0.01, 12.0])
        slave.doStep(currentCommunicationPoint=n * h, communicationStepSize=h)
    damping, force, energy = slave.getReal([vr["damping"], vr["force"], vr["energy"]])
    print(f"c_eq = {damping:.6g} N.s/m, force = {1000 * force:.6g} mN, energy = {energy:.6g} J")
    slave.terminate()
finally:
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
