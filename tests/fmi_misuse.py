"""Misuse of one FMU at the FMI 2.0 boundary, through fmpy's raw calls (run as a script, so a
crash shows as the process's exit status). Prints one JSON line per try: the call, the status
it returned, whether it raised, the FMU's log messages, and whether the instance still answers.

    python fmi_misuse.py FILE.fmu
"""
import json
import math
import sys

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

import cosim_master.fmi.fmi2_slave as master_slave   # one process-wide logger (see master/cosim_master/fmi/fmi2_slave.py)

MESSAGES = []


def collect(status, message):
    MESSAGES.append((status, message))


def open_fmu(path, model, name):
    master_slave._LIVE[name] = type("Sink", (), {"receive": staticmethod(collect)})()
    fmu = FMU2Slave(guid=model.guid, unzipDirectory=fmpy.extract(path),
                    modelIdentifier=model.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(callbacks=master_slave._CALLBACKS, loggingOn=True)
    return fmu


def attempt(fmu, call, *args):
    """Status of fmu.call(*args) (0 ok ... 4 fatal) and its result."""
    try:
        return 0, getattr(fmu, call)(*args)
    except FMICallException as error:
        return error.status, None


def main(path):
    model = fmpy.read_model_description(path)
    reals = [v for v in model.modelVariables if v.type == "Real"]
    output = next(v for v in reals if v.causality == "output")
    fixed = next(v for v in reals if v.causality == "parameter")
    integer = next((v for v in model.modelVariables if v.type == "Integer"), None)
    missing = max(v.valueReference for v in model.modelVariables) + 1000

    def tries(fmu):
        yield "doStep before initialisation", "doStep", 0.0, 0.01
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        yield "doStep in initialisation", "doStep", 0.0, 0.01
        fmu.exitInitializationMode()
        yield "getReal of a missing value reference", "getReal", [missing]
        yield "setReal of a missing value reference", "setReal", [missing], [1.0]
        yield "setReal of an output", "setReal", [output.valueReference], [1.0]
        if integer is not None:
            yield "getReal of an Integer", "getReal", [integer.valueReference]
            yield "setReal of an Integer", "setReal", [integer.valueReference], [2.0]
        yield "getInteger of a Real", "getInteger", [output.valueReference]
        yield "getBoolean of a Real", "getBoolean", [output.valueReference]
        yield "setReal of a fixed parameter", "setReal", [fixed.valueReference], [2.0 * float(fixed.start or 1.0)]
        yield "doStep with h = 0", "doStep", 0.0, 0.0
        yield "doStep with h = NaN", "doStep", 0.0, math.nan
        yield "doStep with h < 0", "doStep", 0.0, -0.01
        yield "doStep at a time the instance is not at", "doStep", 5.0, 0.01
        yield "a valid doStep", "doStep", 0.0, 0.001
        fmu.terminate()
        yield "doStep after terminate", "doStep", 0.001, 0.001

    fmu = open_fmu(path, model, "misuse")
    for label, call, *args in tries(fmu):
        MESSAGES.clear()
        status, _ = attempt(fmu, call, *args)
        alive, _ = attempt(fmu, "getReal", [output.valueReference])
        print(json.dumps({"try": label, "status": status, "messages": [m for s, m in MESSAGES],
                          "log_status": max([s for s, _ in MESSAGES], default=0), "answers": alive == 0}),
              flush=True)
    fmu.freeInstance()

    bad = open_fmu(path, model, "bad")                # every bad parameter reported at once
    names = [v for v in reals if v.causality == "parameter" and v.variability == "fixed"][:2]
    bad.setupExperiment(startTime=0.0)
    bad.setReal([v.valueReference for v in names], [math.nan, math.nan])
    bad.enterInitializationMode()
    MESSAGES.clear()
    status, _ = attempt(bad, "exitInitializationMode")
    print(json.dumps({"try": "two non-finite parameters", "names": [v.name for v in names], "status": status,
                      "messages": [m for s, m in MESSAGES]}), flush=True)
    if status == 0:
        bad.terminate()
    bad.freeInstance()


if __name__ == "__main__":
    main(sys.argv[1])
