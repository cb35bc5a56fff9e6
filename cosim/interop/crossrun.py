"""Run an exported SSP in other FMI tools: libcosim, ecos and fmpy's SSP simulator.

Each runner returns a structured array like :class:`~cosim.outputs.results.RunResult.signals`
(field ``time`` plus the requested ``component.variable`` fields) with one row per
communication point **after** each step, stamped with the time the values describe
(``t_k = t0 + k h``, k = 1..n), so that row ``k-1`` of a runner compares with row ``k``
of ``cosim run --coupling jacobi``.

How the tools differ (each is accounted for here or in the tolerance of the tests):

* libcosim applies the ``.ssd``'s inline ParameterBindings itself;
* ecos ignores them: the values are set through ``set_real/...`` before ``init``;
* fmpy's ``simulate_ssp`` ignores them too (they are passed as ``parameter_set``), starts
  every connected input at 0 instead of the source's initial output, and stamps each row
  with the time *before* the step whose results it holds;
* all three step every FMU with the outputs of the previous communication point (Jacobi);
* ecos and fmpy accumulate time (``t += h``), libcosim counts integer nanoseconds;
* all three unload an FMU's library when they free it; a pythonfmu FMU does not survive
  that in the same process (a later instantiation fails or the process crashes at exit),
  so each run happens in a child process (``isolated=True``, the default).
"""
from __future__ import annotations

import numpy as np

from ..outputs.results import structured
from .ssp import parameter_set as _parameter_set


def _experiment(scenario):
    return {"start": scenario.start, "stop": scenario.stop, "base_step": scenario.base_step,
            "n_steps": scenario.n_steps, "parameters": _parameter_set(scenario)}


def _times(exp, n):
    return [exp["start"] + (k + 1) * exp["base_step"] for k in range(n)]


def _libcosim(ssp_path, exp, signals):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    plan = {}
    for col, name in enumerate(signals):
        comp, var = name.split(".", 1)
        refs = {v.name.decode(): v.reference for v in ex.slave_variables(index[comp])}
        plan.setdefault(index[comp], []).append((col, refs[var]))
    n = exp["n_steps"]
    rows = np.empty((n, len(signals) + 1))
    rows[:, 0] = _times(exp, n)
    for k in range(n):
        if not ex.step():
            raise RuntimeError(f"libcosim: step {k} failed")
        for slave, cols in plan.items():
            vals = obs.last_real_values(slave, [r for _, r in cols])
            for (col, _), v in zip(cols, vals):
                rows[k, col + 1] = v
    return rows


def _ecos(ssp_path, exp, signals):
    from ecospy import EcosSimulation

    sim = EcosSimulation(step_size=exp["base_step"], ssp_path=str(ssp_path))
    try:
        for name, value in exp["parameters"].items():
            ident = name.replace(".", "::", 1)
            if isinstance(value, bool):
                sim.set_bool(ident, value)
            elif isinstance(value, int):
                sim.set_integer(ident, value)
            elif isinstance(value, str):
                sim.set_string(ident, value)
            else:
                sim.set_real(ident, float(value))
        sim.init(exp["start"])
        idents = [s.replace(".", "::", 1) for s in signals]
        n = exp["n_steps"]
        rows = np.empty((n, len(signals) + 1))
        rows[:, 0] = _times(exp, n)
        get = sim.get_real
        for k in range(n):
            sim.step()
            for col, ident in enumerate(idents, 1):
                rows[k, col] = get(ident)
    finally:
        sim.terminate()
        sim.free()
    return rows


def _fmpy(ssp_path, exp, signals):
    from fmpy.ssp import simulation
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    bindings = ParameterSet(parameters=[Parameter(name=k, value=v) for k, v in exp["parameters"].items()])
    by_prefix, simulation.set_parameters = simulation.set_parameters, _set_parameters_by_component
    try:  # fmpy 0.3 matches a parameter to a component by prefix
        res = simulate_ssp(str(ssp_path), start_time=exp["start"], stop_time=exp["stop"],
                           step_size=exp["base_step"], parameter_set=bindings)
    finally:
        simulation.set_parameters = by_prefix
    n = min(len(res), exp["n_steps"])
    rows = np.empty((n, len(signals) + 1))
    rows[:, 0] = _times(exp, n)
    for col, name in enumerate(signals, 1):
        rows[:, col] = np.asarray(res[name][:n], dtype=float)
    return rows


def _set_parameters_by_component(component, parameter_set):
    """fmpy's ``set_parameters`` with a parameter matched to its component by the component's
    path and a dot: fmpy 0.3 matches by the path alone, so component ``ctrl`` also took the
    parameters of ``ctrl_rate2`` and failed (:func:`cosim.interop.ssp.fmpy_prefix_clashes`). It is
    fmpy's own only while the cross-run's ``simulate_ssp`` runs."""
    from fmpy.ssp.simulation import set_value

    path, parent = component.name, component.parent
    while parent.parent is not None:
        path, parent = f"{parent.name}.{path}", parent.parent
    for parameter in parameter_set.parameters:
        if parameter.name.startswith(path + "."):
            set_value(component, parameter.name[len(path) + 1:], parameter.value)


_RUNNERS = {"libcosim": _libcosim, "ecos": _ecos, "fmpy": _fmpy}


def _run(kind, ssp_path, scenario, signals, isolated):
    exp = _experiment(scenario)
    if not isolated:
        return structured(["time", *signals], _RUNNERS[kind](ssp_path, exp, signals))
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory(prefix="cosim_crossrun_") as tmp:
        spec = Path(tmp) / "spec.json"
        spec.write_text(json.dumps({"kind": kind, "ssp": str(ssp_path), "exp": exp, "signals": list(signals)}))
        out = Path(tmp) / "rows.npy"
        proc = subprocess.run([sys.executable, "-m", "cosim.interop.crossrun", str(spec), str(out)],
                              capture_output=True, text=True)
        if proc.returncode != 0 or not out.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"{kind} run of {ssp_path} failed (exit {proc.returncode}): {tail[0]}")
        return structured(["time", *signals], np.load(out))


def run_libcosim(ssp_path, scenario, signals, *, isolated=True):
    """Run ``ssp_path`` in libcosim (libcosimpy); record ``signals`` after every step."""
    return _run("libcosim", ssp_path, scenario, signals, isolated)


def run_ecos(ssp_path, scenario, signals, *, isolated=True):
    """Run ``ssp_path`` in ecos (ecospy), bindings set before ``init``; record ``signals``."""
    return _run("ecos", ssp_path, scenario, signals, isolated)


def run_fmpy_ssp(ssp_path, scenario, signals, *, isolated=True):
    """Run ``ssp_path`` with ``fmpy.ssp.simulate_ssp``; rows re-stamped to ``t_k``."""
    return _run("fmpy", ssp_path, scenario, signals, isolated)


def _main(argv):  # child process: python -m cosim.interop.crossrun SPEC.json OUT.npy
    import json

    spec = json.loads(open(argv[0]).read())
    rows = _RUNNERS[spec["kind"]](spec["ssp"], spec["exp"], spec["signals"])
    np.save(argv[1], rows)


if __name__ == "__main__":
    import sys

    _main(sys.argv[1:])
