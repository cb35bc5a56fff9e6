"""Per-step costs of the cosim master, a bare fmpy loop, the monolithic loop, libcosim and ecos;
wall time of ``cosim reproduce``; sweep wall time with 1 and 2 workers.

All three run the same AUV hover experiment (paper C: controller + plant at 100 Hz, 70 s,
7000 steps, LESO switched on at 30 s, the same 18 signals recorded every step) on the same
FMUs. Each is run ``--repeat`` times; the best wall time is used. Prints per-step costs and
the ratios the project targets:

* master / bare fmpy loop   (target <= 1.1)
* master / monolithic loop  (the FMI-boundary overhead, target <= 1.5)
* libcosim / master, ecos / master (same FMUs, from the SSP export; target >= 5)

and, with ``--all``, the wall time of ``cosim reproduce`` (target <= 30 s on 2 cores) and
of a 16-run sweep with 1 and with 2 workers, best of ``--sweep-repeat`` interleaved rounds
(target speed-up >= 1.8).

With ``--fmi3`` it prints only the editions' ratio: the same AUV hover run with every
component's FMI 3.0 edition and with its FMI 2.0 edition, ``--steps`` base steps (default
100 000: the hover's stop moved to 1000 s), best of ``--repeat`` interleaved runs each,

* FMI 3.0 editions / FMI 2.0   (target <= 1.2)

and the FMI 3.0 run in the Python loop (``COSIM_NATIVE=0``) for comparison.

Run: ``python benchmarks/bench_master.py [--repeat N] [--all | --fmi3 [--steps N]]``. Not a
test: it prints, it does not assert.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import cosim  # noqa: E402
import cosim.engine.native  # noqa: E402
from cosim.fmubuild.build import build_all  # noqa: E402
from cosim.engine.options import RunOptions  # noqa: E402
from reference_loops import auv_loop  # noqa: E402


def bare_fmpy_loop(scn):
    """The same experiment written by hand against fmpy's FMU2Slave API."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    comps = {c.name: c for c in scn.components}
    fmus = {}
    for name in ("controller", "plant"):
        c = comps[name]
        d = extract(str(c.fmu_path), unzipdir=tempfile.mkdtemp(prefix="bench_"))
        f = FMU2Slave(guid=c.guid, unzipDirectory=d, modelIdentifier=c.model_identifier, instanceName=name)
        f.instantiate()
        f.setupExperiment(startTime=scn.start, stopTime=scn.stop)
        f.enterInitializationMode()
        for k, v in {**c.parameters, **c.inputs}.items():
            var = c.variables[k]
            {"Real": f.setReal, "Integer": f.setInteger, "Boolean": f.setBoolean}[var.type](
                [var.value_reference], [v])
        f.exitInitializationMode()
        fmus[name] = f
    ctrl, plant = fmus["controller"], fmus["plant"]
    cv, pv = comps["controller"].variables, comps["plant"].variables
    vr = lambda vs, names: [vs[n].value_reference for n in names]  # noqa: E731
    ax = ("[1]", "[2]", "[3]")
    c_in = vr(cv, [f"xi{a}" for a in ax] + [f"omega{a}" for a in ax])
    c_out = vr(cv, [f"tau{a}" for a in ax] + [f"d_e{a}" for a in ax])
    p_in = vr(pv, [f"tau{a}" for a in ax])
    p_out = vr(pv, [f"{s}{a}" for s in ("xi", "omega", "xi_true", "omega_true", "d") for a in ax])
    leso = cv["leso_on"].value_reference
    on_step = {ev.step for ev in scn.events}
    h = scn.base_step
    y = plant.getReal(p_out)
    u = ctrl.getReal(c_out)
    rows = []
    for k in range(scn.n_steps + 1):
        t = scn.start + k * h
        if k in on_step:
            ctrl.setBoolean([leso], [True])
        rows.append([t] + y[6:15] + y[0:3] + u)
        if k == scn.n_steps:
            break
        ctrl.setReal(c_in, y[0:6])
        ctrl.doStep(t, h)
        u = ctrl.getReal(c_out)
        plant.setReal(p_in, u[0:3])
        plant.doStep(t, h)
        y = plant.getReal(p_out)
    for f in fmus.values():
        f.terminate()
        f.fmi2FreeInstance(f.component)  # no dlclose: pythonfmu libraries must stay loaded
    return rows


def in_python_loop(scn):
    """A function that runs ``scn`` with the master's Python loop (as ``COSIM_NATIVE=0``)."""

    python_loop = RunOptions(native=False)

    def go():
        cosim.run(scn, options=python_loop)

    return go


def best_of_interleaved(fns, repeat):
    """Best wall time of each of ``fns`` over ``repeat`` rounds in which each runs once."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--all", action="store_true", help="also time reproduce and a sweep")
    ap.add_argument("--sweep-repeat", type=int, default=3, help="rounds of the 1- and 2-worker sweeps")
    ap.add_argument("--fmi3", action="store_true", help="only the FMI 3.0 / FMI 2.0 editions ratio")
    ap.add_argument("--steps", type=int, default=100_000, help="base steps of the --fmi3 runs (>= 7000)")
    args = ap.parse_args(argv)
    if args.steps < 7000:
        ap.error(f"--steps: expected at least 7000 (the hover scenario's own 70 s: its events and metrics), "
                 f"got {args.steps}")
    fmu_dir = ROOT / "build" / "fmus"
    if args.fmi3:
        editions_ratio(fmu_dir, args.steps, args.repeat)
        return
    build_all(fmu_dir)
    scn = cosim.load_scenario(ROOT / "scenarios" / "auv" / "hover.toml", fmu_dir=fmu_dir)
    n = scn.n_steps
    cosim.run(scn)  # warm-up: extraction, library load, imports
    native = cosim.engine.native.step_function() is not None

    # the candidates take turns, so that a change in the machine's load hits all alike
    t_master, t_python, t_bare, t_mono = best_of_interleaved(
        [lambda: cosim.run(scn), in_python_loop(scn), lambda: bare_fmpy_loop(scn), lambda: auv_loop(scn)],
        args.repeat)
    us = lambda t: 1e6 * t / n  # noqa: E731
    print(f"AUV hover, {n} steps, 2 FMUs, 18 recorded signals, best of {args.repeat}")
    print(f"  cosim master       {us(t_master):8.1f} us/step   ({t_master:.3f} s)"
          f"   per-step calls by the {'compiled helper' if native else 'Python loop (no C compiler)'}")
    print(f"  ... Python loop    {us(t_python):8.1f} us/step   ({t_python:.3f} s)   (COSIM_NATIVE=0)")
    print(f"  bare fmpy loop     {us(t_bare):8.1f} us/step   ({t_bare:.3f} s)")
    print(f"  monolithic loop    {us(t_mono):8.1f} us/step   ({t_mono:.3f} s)")
    t_lc, t_ec = other_tools(scn, fmu_dir)
    print(f"  libcosim (SSP)     {us(t_lc):8.1f} us/step   ({t_lc:.3f} s)")
    print(f"  ecos (SSP)         {us(t_ec):8.1f} us/step   ({t_ec:.3f} s)")
    print(f"  master / bare fmpy  = {t_master / t_bare:.3f}   (target <= 1.1)")
    print(f"  master / monolithic = {t_master / t_mono:.3f}   (FMI-boundary overhead, target <= 1.5)")
    print(f"  libcosim / master   = {t_lc / t_master:.2f}    (target >= 5)")
    print(f"  ecos / master       = {t_ec / t_master:.2f}    (target >= 5)")
    if args.all:
        reproduce_and_sweep(fmu_dir, args.sweep_repeat)


def hover_in_edition(fmu_dir, steps, fmi, folder):
    """The AUV hover scenario run for ``steps`` base steps (its stop moved), every component
    in edition ``fmi`` ("2.0" or "3.0"), from a copy written into ``folder``."""
    text = (ROOT / "scenarios" / "auv" / "hover.toml").read_text()
    text = re.sub(r"(?m)^stop = .*$", f"stop = {steps * 0.01!r}", text)
    if fmi == "3.0":
        text = re.sub(r"(?m)^(\[components\.\w+\])[ \t]*$", r'\1\nfmi = "3.0"', text)
    path = Path(folder) / f"hover_fmi{fmi[0]}.toml"
    path.write_text(text)
    scn = cosim.load_scenario(path, fmu_dir=fmu_dir)
    assert scn.n_steps == steps and {c.fmi for c in scn.components} == {fmi}
    return scn


def editions_ratio(fmu_dir, steps, repeat):
    """Print the wall time of the AUV hover run in the FMI 3.0 and FMI 2.0 editions and
    their ratio (best of ``repeat`` interleaved runs each)."""
    build_all(fmu_dir, editions=("2.0", "3.0"))
    folder = tempfile.mkdtemp(prefix="bench_fmi3_")
    scn2, scn3 = (hover_in_edition(fmu_dir, steps, fmi, folder) for fmi in ("2.0", "3.0"))
    t2, t3, t3_python = best_of_interleaved([lambda: cosim.run(scn2), lambda: cosim.run(scn3),
                                             in_python_loop(scn3)], repeat)
    native = {}
    for scn in (scn2, scn3):  # run.json says how each edition stepped
        out = Path(tempfile.mkdtemp(dir=folder))
        cosim.run(dataclasses.replace(scn, stop=scn.start + 10 * scn.base_step, n_steps=10), out_dir=out,
                  figures=False)
        native[scn.components[0].fmi] = json.loads((out / "run.json").read_text())["native_step"]
    print(f"AUV hover, {steps} steps, 2 FMUs, best of {repeat}")
    print(f"  FMI 2.0 editions   {1e6 * t2 / steps:8.1f} us/step   ({t2:.3f} s)   native_step {native['2.0']}")
    print(f"  FMI 3.0 editions   {1e6 * t3 / steps:8.1f} us/step   ({t3:.3f} s)   native_step {native['3.0']}")
    print(f"  ... Python loop    {1e6 * t3_python / steps:8.1f} us/step   ({t3_python:.3f} s)   (COSIM_NATIVE=0)")
    print(f"  FMI 3.0 / FMI 2.0   = {t3 / t2:.3f}   (target <= 1.2)")
    print(f"  FMI 3.0, Python loop / FMI 2.0 = {t3_python / t2:.3f}")


def other_tools(scn, fmu_dir):
    """Whole-run wall time of libcosim and ecos on the SSP export of the same scenario
    (each tool's own loop, no per-step recording by Python)."""
    import subprocess

    from cosim.interop.ssp import export_ssp

    ssp = export_ssp(scn, Path(tempfile.mkdtemp()) / "bench.ssp", fmu_dir=fmu_dir)
    code = f"""
import time, sys
kind, ssp, n, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
if kind == "libcosim":
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp)
    t0 = time.perf_counter(); ex.step(n); print(time.perf_counter() - t0)
else:
    from cosim.interop.crossrun import _parameter_set
    import cosim
    from ecospy import EcosSimulation
    sim = EcosSimulation(step_size=h, ssp_path=ssp)
    scn = cosim.load_scenario({str(scn.path)!r}, fmu_dir={str(fmu_dir)!r})
    for k, v in _parameter_set(scn).items():
        i = k.replace(".", "::", 1)
        (sim.set_bool if isinstance(v, bool) else sim.set_integer if isinstance(v, int) else sim.set_real)(i, v)
    sim.init(0.0)
    t0 = time.perf_counter(); sim.step(n); print(time.perf_counter() - t0)
    sim.terminate()
"""
    out = []
    for kind in ("libcosim", "ecos"):  # each in its own process (pythonfmu + dlclose)
        p = subprocess.run([sys.executable, "-c", code, kind, str(ssp), str(scn.n_steps), str(scn.base_step)],
                           capture_output=True, text=True, check=True)
        out.append(float(p.stdout.strip().splitlines()[-1]))
    return out


def reproduce_and_sweep(fmu_dir, repeat=3):
    import subprocess

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", "reproduce", "--out", tempfile.mkdtemp(),
                    "--fmu-dir", str(fmu_dir)], check=True, capture_output=True)
    print(f"  cosim reproduce      {time.perf_counter() - t0:6.1f} s wall (target <= 30 s)")
    sweep = ROOT / "benchmarks" / "sweep16.toml"
    walls = {1: float("inf"), 2: float("inf")}
    for _ in range(repeat):  # 1 and 2 workers take turns; best of each
        for w in (1, 2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "cosim", "sweep", str(sweep), "--workers", str(w),
                            "--out", tempfile.mkdtemp(), "--fmu-dir", str(fmu_dir)], check=True,
                           capture_output=True)
            walls[w] = min(walls[w], time.perf_counter() - t0)
    for w in (1, 2):
        print(f"  16-run sweep, {w} worker(s) {walls[w]:6.1f} s wall (best of {repeat})")
    print(f"  sweep speed-up 2 vs 1 workers = {walls[1] / walls[2]:.2f} (target >= 1.8)")


if __name__ == "__main__":
    main()
