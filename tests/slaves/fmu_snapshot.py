"""Record what each built FMU declares and computes, to prove a refactoring changed nothing.

Per FMU: every modelDescription variable (name, value reference, type, causality,
variability, initial, start, unit, description), the default experiment, the state
capabilities, and the outputs of a short fmpy run (50 communication steps of the default
step, every Real input started at 0.05 (k + 1) for the k-th input, parameters at their
defaults).

``python tests/slaves/fmu_snapshot.py OUT.json FMU...`` writes the snapshot of the FMUs
(all in this one process) and leaves with ``os._exit`` (the stock pythonfmu layer may
abort at interpreter exit). ``tests/slaves/data/fmu_snapshot.json`` was written this way
from the FMUs built from the slaves before they were rewritten as declarations.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

#: communication steps of the short run
N_STEPS = 50


def _variables(md):
    return [dict(name=v.name, vr=v.valueReference, type=v.type, causality=v.causality,
                 variability=v.variability, initial=v.initial, start=v.start, unit=v.unit,
                 description=v.description) for v in md.modelVariables]


def _short_run(fmu, md):
    """The outputs at the start and after each of N_STEPS steps, up to the first step that
    fails (a plant driven by constant inputs may leave its domain: the AUV reaches its
    attitude singularity at 0.446 s; pythonfmu's stock layer reported such a step as the
    simulation's end, so the recorded run ends there too)."""
    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    de = md.defaultExperiment
    step, start = float(de.stepSize), float(de.startTime or 0.0)
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    getters = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean"}
    unzipped = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="snapshot")
    slave.instantiate()
    slave.setupExperiment(startTime=start)
    slave.enterInitializationMode()
    if inputs:
        slave.setReal([v.valueReference for v in inputs], [0.05 * (k + 1) for k in range(len(inputs))])
    slave.exitInitializationMode()
    rows = {v.name: [] for v in outputs}

    def sample():
        for v in outputs:
            rows[v.name].append(float(getattr(slave, getters[v.type])([v.valueReference])[0]))

    sample()
    for k in range(N_STEPS):
        try:
            slave.doStep(currentCommunicationPoint=start + k * step, communicationStepSize=step)
        except FMICallException:  # the failed step's outputs are recorded, as fmpy did when the stock
            sample()              # layer ended the simulation there
            break
        sample()
    slave.freeInstance()
    return rows


def snapshot_one(fmu):
    """The record of one FMU file (see the module docstring)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    de, cs = md.defaultExperiment, md.coSimulation
    return dict(
        variables=_variables(md),
        default_experiment=dict(start=de.startTime, stop=de.stopTime, step=de.stepSize),
        options=dict(canGetAndSetFMUstate=cs.canGetAndSetFMUstate,
                     canSerializeFMUstate=cs.canSerializeFMUstate),
        description=md.description,
        outputs=_short_run(fmu, md),
    )


def main(argv):
    out, fmus = argv[0], argv[1:]
    records = {Path(f).stem: snapshot_one(f) for f in fmus}
    Path(out).write_text(json.dumps(records, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(0)
