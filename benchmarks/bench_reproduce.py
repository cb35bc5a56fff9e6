"""Wall and CPU time of ``cosim reproduce``: a fresh output folder, then a rerun into it.

Usage::

    python benchmarks/bench_reproduce.py [--base SRC] [--workers 2] [--repeat 1]

``--base SRC`` also times another source tree (e.g. ``git archive main | tar -x -C SRC``)
on the same machine, run with ``PYTHONPATH=SRC`` and its own FMU folder, and prints the
ratios, and checks that both trees wrote the same ``reproduction.json`` and
``measured.json`` (a speed change must not change a status or a value; exit code 1 if
they differ). CPU is the user + system time of the process and its children. The machine is
shared: the load average is printed with each line, and the figure to trust is the
smallest wall time of the repeats.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(src, out, fmu_dir, workers):
    """``(wall, cpu)`` of one ``python -m cosim reproduce`` of the tree ``src`` into ``out``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    cmd = [sys.executable, "-m", "cosim", "reproduce", "--out", str(out), "--fmu-dir", str(fmu_dir)]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    c0, t0 = _cpu(), time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=src, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    if p.returncode != 0:
        raise SystemExit(f"{src}: reproduce failed: {p.stderr.strip()[-500:]}")
    return wall, cpu


def bench(src, label, workers, repeat, tmp):
    fmu_dir = Path(tmp) / f"fmus-{label}"
    subprocess.run([sys.executable, "-m", "cosim", "build", "--fmu-dir", str(fmu_dir)], cwd=src,
                   env={**os.environ, "PYTHONPATH": str(src)}, capture_output=True, check=True)
    best = {}
    for i in range(repeat):
        out = Path(tmp) / f"out-{label}-{i}"
        for case in ("fresh", "rerun"):
            wall, cpu = timed(src, out, fmu_dir, workers)
            load = os.getloadavg()[0]
            print(f"{label:8s} {case:6s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  (load {load:.1f})", flush=True)
            best[case] = min(best.get(case, wall), wall)
    return best


def _rows(data):
    return data["rows"] if isinstance(data, dict) and "rows" in data else data


def check_same_rows(base_out, this_out):
    """Exit 1 unless the two reproductions have the same claim rows and measured rows."""
    for name in ("reproduction.json", "measured.json"):
        # the rows only: reproduction.json keeps its metadata (version, commit, time, FMU
        # hashes) apart from them, and an older tree writes the bare list of rows
        a, b = (_rows(json.loads((d / name).read_text())) for d in (base_out, this_out))
        if a != b:
            differ = [x.get("id") for x, y in zip(a, b) if x != y] or ["(row count)"]
            raise SystemExit(f"{name}: base and this differ in {', '.join(map(str, differ))}")
    print("reproduction.json and measured.json: identical in both trees")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None, help="another source tree to compare with")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.base is not None:
            base = bench(args.base.resolve(), "base", None, args.repeat, tmp)
        new = bench(ROOT, "this", args.workers, args.repeat, tmp)
        if args.base is not None:
            check_same_rows(Path(tmp) / "out-base-0", Path(tmp) / "out-this-0")
        for case, wall in new.items():
            line = f"best {case}: {wall:.2f} s wall"
            if args.base is not None:
                line += f", base {base[case]:.2f} s, ratio base/this {base[case] / wall:.2f}"
            print(line)


if __name__ == "__main__":
    main()
