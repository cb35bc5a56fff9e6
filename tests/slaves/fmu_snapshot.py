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
    from fmpy import simulate_fmu

    de = md.defaultExperiment
    step, start = float(de.stepSize), float(de.startTime or 0.0)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    start_values = {v.name: 0.05 * (k + 1) for k, v in enumerate(inputs)}
    res = simulate_fmu(str(fmu), start_time=start, stop_time=start + N_STEPS * step,
                       output_interval=step, output=outputs, start_values=start_values)
    return {name: [float(x) for x in res[name]] for name in outputs}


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
