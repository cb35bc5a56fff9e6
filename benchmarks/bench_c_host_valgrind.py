"""The C test host (tests/integration/c_host/reload_host.c) on every FMU under valgrind.

Builds the FMUs (with adrc-cosim's export layer, or with ``--stock`` pythonfmu's stock
binary, which then needs ``LD_PRELOAD`` of libpython), runs the host (``--rounds`` rounds of
load / two instances and the next FMU alive / step / free / dlclose, then each FMU once more
left loaded until exit) under ``valgrind --error-exitcode=99`` with ``PYTHONMALLOC=malloc``,
and prints the host's exit code and the number of *invalid* reads, writes and frees valgrind
reports. Python itself makes valgrind report uses of uninitialised values (its allocator
and dict code; no suppression file is shipped), so valgrind's own exit code is not the
measure: "no invalid read or write" is. Takes minutes (valgrind runs Python ~50x slower).

With ``--fmi 3.0`` the same for the FMI 3.0 editions (adrc-cosim's FMI 3.0 layer, or with
``--stock`` pythonfmu3's stock binary) and their host ``tests/integration/c_host/fmi3_host.c``
(for the stock binary with ``FMI3_HOST_PRESET_FLAGS=0``: it writes neither ``earlyReturn`` nor
``eventHandlingNeeded`` of fmi3DoStep, which the host otherwise reports and stops at).

Run: ``python benchmarks/bench_c_host_valgrind.py [--fmi 2.0|3.0] [--rounds N] [--only A,B] [--stock]``.
Not a test: it prints, it does not assert.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

VALGRIND = ("valgrind", "--error-exitcode=99", "--leak-check=no", "--num-callers=30")
_KINDS = ("Invalid read", "Invalid write", "Invalid free", "Mismatched free")


def _invalid_accesses(report):
    """``({kind: count}, count in the dynamic loader)`` of valgrind's invalid-access reports."""
    counts = dict.fromkeys(_KINDS, 0)
    in_loader = 0
    for block in re.split(r"==\d+== \n", report):
        kind = next((k for k in _KINDS if re.search(rf"==\d+== {k}", block)), None)
        if kind is None:
            continue
        counts[kind] += 1
        first = next((line for line in block.splitlines() if " at 0x" in line), "")
        in_loader += "strcmp" in first and "is_dst (dl-load.c" in block
    return counts, in_loader


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--only", help="comma-separated FMU names (default: every FMU)")
    ap.add_argument("--stock", action="store_true", help="pythonfmu's stock binary instead of ours")
    ap.add_argument("--fmi", choices=("2.0", "3.0"), default="2.0", help="the FMUs' edition (default 2.0)")
    ap.add_argument("--no-valgrind", action="store_true", help="run the host alone (its exit code only)")
    ap.add_argument("--log", help="also write valgrind's full report here")
    args = ap.parse_args(argv)
    if args.stock:
        os.environ["COSIM_EXPORT_LAYER"] = "stock"
    from c_host import compile_host, fmu_argument, run_host

    from cosim.fmubuild.build import FMI3_FOLDER, build_all

    extra_env = {"PYTHONMALLOC": "malloc"}
    if args.fmi == "3.0":
        from integration.test_fmi3_export_layer import compile_fmi3_host, fmi3_argument

        compile_host, fmu_argument = compile_fmi3_host, fmi3_argument
        if args.stock:
            extra_env["FMI3_HOST_PRESET_FLAGS"] = "0"
    with tempfile.TemporaryDirectory(prefix="bench_valgrind_") as tmp:
        tmp = Path(tmp)
        built = build_all(tmp / "fmus", log=print, editions=(args.fmi,))
        folder = tmp / "fmus" / (FMI3_FOLDER if args.fmi == "3.0" else "")
        names = args.only.split(",") if args.only else [name for name, _, _ in built]
        host = compile_host(tmp / "host")
        fmu_args = [fmu_argument(folder / f"{n}.fmu", tmp / "x" / n) for n in names]
        t0 = time.perf_counter()
        proc = run_host(host, fmu_args, rounds=args.rounds, steps=args.steps, preload=args.stock,
                        wrapper=() if args.no_valgrind else VALGRIND, extra_env=extra_env, timeout=7200)
        wall = time.perf_counter() - t0
    if args.log:
        Path(args.log).write_text(proc.stderr)
    counts, in_loader = _invalid_accesses(proc.stderr)
    errors = re.search(r"ERROR SUMMARY: (\d+) errors", proc.stderr)
    stock = "pythonfmu3 stock" if args.fmi == "3.0" else "pythonfmu stock"
    print(f"FMI {args.fmi}; layer: {stock if args.stock else 'adrc-cosim'}; FMUs: {len(names)}; "
          f"rounds: {args.rounds}; wall {wall:.0f} s")
    print(f"host: exit code {proc.returncode} (99: valgrind found errors of any kind); stdout: {proc.stdout.strip()!r}")
    print("valgrind: " + ", ".join(f"{k}: {n}" for k, n in counts.items())
          + f"; all errors: {errors.group(1) if errors else '?'}")
    print(f"  of the invalid accesses, {in_loader} are glibc's dynamic loader reading past a string "
          "in strncmp (is_dst, dl-load.c) while Python imports numpy's extensions: a known false positive")
    tail = [line for line in proc.stderr.splitlines() if "==" not in line][-5:]
    if tail:
        print("host stderr (last lines): " + " | ".join(tail))


if __name__ == "__main__":
    main()
