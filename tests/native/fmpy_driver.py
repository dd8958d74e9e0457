"""Drive the damper FMU through fmpy in whatever interpreter runs this file.

    python fmpy_driver.py FMU STEPS STEP VELOCITY FREQUENCY [BED_MODEL]

Standard library and fmpy only (it runs under other CPythons that do not have
this project): prints one JSON object with the interpreter's version, the
outputs after every step (repr of each float, so that results compare bit for
bit) and the FMU's log. Halfway it rolls a step back as a master would (the
FMU's state taken and serialized, the step taken, the state set back and the
step taken again, then the bytes deserialized and the step taken a third
time) and reports whether the three agree bit for bit and whether bytes that
are no state were refused ("state").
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
    rows, state = [], None
    try:
        slave.instantiate(callbacks=callbacks, loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr["frequency"]], [frequency])
        if bed_model is not None:
            slave.setInteger([vr["bed_model"]], [bed_model])
        slave.exitInitializationMode()
        def step(t):
            slave.setReal([vr["velocity"], vr["frequency"]],
                          [amplitude * math.sin(2 * math.pi * frequency * t), frequency])
            slave.doStep(t, h)
            return [repr(x) for x in slave.getReal([vr[o] for o in OUTPUTS])]

        for n in range(steps):
            if n == steps // 2:
                saved = slave.getFMUState()
                data = slave.serializeFMUState(saved)
                first = step(n * h)
                slave.setFMUState(saved)
                second = step(n * h)
                again = slave.deserializeFMUState(data)
                slave.setFMUState(again)
                try:
                    slave.deserializeFMUState(b"not an FMU state")
                    refused = False
                except Exception:
                    refused = True
                slave.freeFMUState(saved)
                slave.freeFMUState(again)
                third = step(n * h)
                state = {"bytes": len(data), "repeated": first == second == third,
                         "garbage_refused": refused}
                rows.append(third)
                continue
            rows.append(step(n * h))
        slave.terminate()
        slave.freeInstance()
    except Exception:
        for status, message in log:        # what the FMU said before the failure
            print(f"LOG {status} {message}", file=sys.stderr)
        raise
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    print(json.dumps({"python": list(sys.version_info[:3]), "rows": rows, "log": log,
                      "state": state}))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]),
         float(sys.argv[5]), int(sys.argv[6]) if len(sys.argv) > 6 else None)
