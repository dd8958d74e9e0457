"""Drive the damper FMU through fmpy in whatever interpreter runs this file.

    python fmpy_driver.py FMU STEPS STEP VELOCITY FREQUENCY [BED_MODEL]

Standard library and fmpy only (it runs under other CPythons that do not have
this project): prints one JSON object with the interpreter's version, the
outputs after every step (repr of each float, so that results compare bit for
bit) and the FMU's log.
"""

import json
import math
import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free

OUTPUTS = ["force", "damping", "velocity_amplitude", "power", "energy"]


def main(path, steps, h, amplitude, frequency, bed_model=None):
    log = []

    def logger(env, name, status, category, message):
        log.append([status, (message or b"").decode()])

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="hole")
    rows = []
    try:
        slave.instantiate(callbacks=callbacks, loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr["frequency"]], [frequency])
        if bed_model is not None:
            slave.setInteger([vr["bed_model"]], [bed_model])
        slave.exitInitializationMode()
        for n in range(steps):
            t = n * h
            slave.setReal([vr["velocity"], vr["frequency"]],
                          [amplitude * math.sin(2 * math.pi * frequency * t), frequency])
            slave.doStep(t, h)
            rows.append([repr(x) for x in slave.getReal([vr[o] for o in OUTPUTS])])
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    print(json.dumps({"python": list(sys.version_info[:3]), "rows": rows, "log": log}))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]),
         float(sys.argv[5]), int(sys.argv[6]) if len(sys.argv) > 6 else None)
