"""Wall time and real-time factor of one paper-B manipulator run (4 FMUs, 1.1 ms).

Runs scenario ``scenarios/manipulator/e1_adrc.toml`` (JointADRC x2, ManipulatorPlant,
ManipulatorTrajectory: 18.0004 s = 16364 base steps of 1.1 ms, the scenario's recorded
signals, no files written) ``--repeat`` times through the cosim master and takes the best
wall time; does the same for the PID scenario and for the monolithic loop of
``tests/reference_loops_manipulator.py`` (the same pure algorithms without FMI). Prints
the wall time, us per base step and the real-time factor RTF = simulated time / wall time
(the project targets RTF >= 20, i.e. <= 55 us per base step for all four FMUs together).

Run: ``python benchmarks/bench_manipulator.py [--repeat N] [--scenario NAME ...]``. Not a
test: it prints, it does not assert.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import cosim  # noqa: E402
import cosim.engine.native  # noqa: E402
from cosim.fmubuild.build import build_all  # noqa: E402
from reference_loops_manipulator import manipulator_loop  # noqa: E402


def best_of_interleaved(fns, repeat):
    """Best wall time of each of ``fns`` over ``repeat`` rounds in which each runs once (so
    that a change in the machine's load hits all alike)."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", nargs="*", default=["e1_adrc", "e1_pid"])
    args = ap.parse_args(argv)
    fmu_dir = ROOT / "build" / "fmus"
    build_all(fmu_dir)
    for name in args.scenario:
        scn = cosim.load_scenario(ROOT / "scenarios" / "manipulator" / f"{name}.toml", fmu_dir=fmu_dir)
        # metrics and figures are post-processing: time the co-simulation itself
        scn = dataclasses.replace(scn, metrics=(), figures=())
        n, sim = scn.n_steps, scn.stop - scn.start
        cosim.run(dataclasses.replace(scn, stop=scn.start + 100 * scn.base_step, n_steps=100))  # warm-up
        t_master, t_mono = best_of_interleaved([lambda: cosim.run(scn), lambda: manipulator_loop(scn)],
                                               args.repeat)
        us = lambda t: 1e6 * t / n  # noqa: E731
        print(f"{name}: {sim:g} s simulated, {n} steps of {scn.base_step * 1e3:g} ms, "
              f"{len(scn.components)} FMUs, {len(scn.record)} recorded signals, best of {args.repeat}")
        print(f"  cosim master      {t_master:7.3f} s  {us(t_master):6.1f} us/step   RTF {sim / t_master:6.1f}"
              f"   (target >= 20; per-step calls by the "
              f"{'compiled helper' if cosim.engine.native.step_function() else 'Python loop'})")
        print(f"  monolithic loop   {t_mono:7.3f} s  {us(t_mono):6.1f} us/step   RTF {sim / t_mono:6.1f}")
        print(f"  master / monolithic = {t_master / t_mono:.2f}   (FMI-boundary overhead)")


if __name__ == "__main__":
    main()
