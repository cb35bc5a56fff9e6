"""The FMU-state C hosts (tests/integration/c_host/state_host2.c, state_host3.c) under valgrind.

For each FMU and edition: the host's ``restore`` mode (state got, instance freed, a fresh
instance given the state) and ``save`` then ``load`` (serialised into a file, deserialised into a
fresh instance of another process), each under ``valgrind --leak-check=full`` with
``PYTHONMALLOC=malloc``; prints the exit code, the number of invalid reads, writes and frees, and
the number of leak records ("definitely lost") whose stack passes through the layers' FMU-state
code (python_slave.h, python_runtime.h: get_state, set_state, store_box, serialize_state,
deserialize_state, ...). Python itself makes valgrind report uses of uninitialised values and
blocks it never frees (it is never finalised), so valgrind's own exit code is not the measure.
Also checks, without valgrind, that the three runs print the same lines (see state_host.h).

Run: ``python benchmarks/bench_state_host_valgrind.py [--fmi 2.0,3.0] [--only LinearADRC,AgvPlant]
[--fmu-dir DIR]`` (without --fmu-dir the FMUs are built into a temporary folder). Takes minutes.
Not a test: it prints, it does not assert.
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

VALGRIND = ("valgrind", "--error-exitcode=99", "--leak-check=full", "--num-callers=40")
#: the functions of the layers' FMU-state code a leak's stack may pass through
STATE_CODE = ("get_state", "set_state", "free_state", "store_box", "py_store_box", "state_data", "state_size",
              "serialize_state", "deserialize_state", "FMUstate", "FMUState")


def _state_leaks(report):
    """The number of "definitely lost" records whose stack passes through the FMU-state code."""
    blocks = re.split(r"==\d+== \n", report)
    return sum(1 for b in blocks if "definitely lost" in b and any(f in b for f in STATE_CODE))


def _run(host, mode, args, state_file, wrapper):
    from c_host import run_state_host

    return run_state_host(host, mode, args, state_file=state_file if mode in ("save", "load") else None,
                          wrapper=wrapper, timeout=7200)


def measure(fmi, name, folder, tmp, steps, log=None):
    """Print one FMU's line: each mode's exit code, invalid accesses and state-code leaks (valgrind's
    reports into ``log.<fmi>.<name>.<mode>`` when ``log`` is given)."""
    from bench_c_host_valgrind import _invalid_accesses
    from c_host import compile_state_host, state_arguments

    host = compile_state_host(fmi, tmp / f"state_host{fmi[0]}")
    args = state_arguments(folder / f"{name}.fmu", tmp / f"{name}{fmi[0]}", 0.5, steps, steps)
    plain = {m: _run(host, m, args, tmp / "plain.bin", ()) for m in ("continue", "restore", "save", "load")}
    same = plain["continue"].stdout == plain["restore"].stdout == plain["load"].stdout
    parts = []
    for mode in ("restore", "save", "load"):
        t0 = time.perf_counter()
        proc = _run(host, mode, args, tmp / "valgrind.bin", VALGRIND)
        counts, in_loader = _invalid_accesses(proc.stderr)
        if log:
            Path(f"{log}.{fmi}.{name}.{mode}").write_text(proc.stderr)
        parts.append(f"{mode}: exit {proc.returncode}, invalid {sum(counts.values())} (of them {in_loader} in "
                     f"glibc's loader, a known false positive), state-code leaks {_state_leaks(proc.stderr)} "
                     f"({time.perf_counter() - t0:.0f} s)")
    print(f"FMI {fmi} {name}: runs equal without valgrind: {same}; " + "; ".join(parts), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmi", default="2.0,3.0", help="editions, comma-separated (default both)")
    ap.add_argument("--only", default="LinearADRC,AgvPlant", help="comma-separated FMU names")
    ap.add_argument("--steps", type=int, default=3, help="steps before and after the state (default 3)")
    ap.add_argument("--fmu-dir", help="an FMU folder already built (with fmi3/ for FMI 3.0)")
    ap.add_argument("--log", help="write valgrind's reports to LOG.<fmi>.<name>.<mode>")
    args = ap.parse_args(argv)
    from cosim.fmubuild.build import FMI3_FOLDER, build_all

    editions = args.fmi.split(",")
    with tempfile.TemporaryDirectory(prefix="bench_state_valgrind_") as tmp:
        tmp = Path(tmp)
        fmus = Path(args.fmu_dir) if args.fmu_dir else tmp / "fmus"
        if not args.fmu_dir:
            build_all(fmus, editions=tuple(editions))
        for fmi in editions:
            folder = fmus / FMI3_FOLDER if fmi == "3.0" else fmus
            for name in args.only.split(","):
                measure(fmi, name, folder, tmp, args.steps, args.log)


if __name__ == "__main__":
    main()
