"""The table of FMI 3.0 calls of tests/integration/test_fmi3_export_layer.py (``CASES``), run
against adrc-cosim's FMI 3.0 export layer and against pythonfmu3's stock binary.

Builds LinearADRC's FMI 3.0 edition twice (our layer; ``COSIM_EXPORT_LAYER=stock``) and the
test's ``Probe3`` slave twice (pythonfmu3's build, then our layer by
``cosim.fmubuild.export_layer.rewrite_fmu``), then runs every row in a process of its own (the stock
binary may abort), and prints one line per row: the expected status, ours, stock's. A row
whose own checks fail (an ``assert`` inside it, e.g. the step before the call) says so
instead of a status; a process killed by a signal says which. The stock binary needs
``LD_PRELOAD`` of libpython in a plain C host, not in this Python host.

Run: ``python benchmarks/fmi3_call_table.py [--only SUBSTRING]``. Not a test: it prints.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "integration"))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal"}


def _build(folder):
    """``{layer: {fmu: path}}`` for ``ours`` and ``stock``."""
    from pythonfmu3.builder import FmuBuilder

    import test_fmi3_export_layer as t
    from cosim.fmubuild import export_layer
    from cosim.fmubuild.build import build_one, discover_slaves

    slave = next(s for s in discover_slaves() if s.class_name == "LinearADRC")
    script = folder / "probe3.py"
    script.write_text(t._PROBE)
    probe_stock = Path(FmuBuilder.build_FMU(script, dest=folder / "stock"))
    out = {"ours": {"Probe3": export_layer.rewrite_fmu(probe_stock, folder / "Probe3.fmu",
                                                         export_layer.compiled_layer(fmi="3.0"))},
           "stock": {"Probe3": probe_stock}}
    out["ours"]["LinearADRC"] = build_one(slave, folder / "LinearADRC.fmu", edition="3.0")
    os.environ["COSIM_EXPORT_LAYER"] = "stock"
    try:
        (folder / "stock").mkdir(exist_ok=True)
        out["stock"]["LinearADRC"] = build_one(slave, folder / "stock" / "LinearADRC.fmu", edition="3.0")
    finally:
        del os.environ["COSIM_EXPORT_LAYER"]
    return out


def _one(name, fmu, tmp):
    """Run row ``name`` on ``fmu``; print its status (in a child process)."""
    import test_fmi3_export_layer as t

    kind, fn, _ = t.CASES[name]
    host = t.Host3(Path(fmu), Path(tmp))
    if not host.c:
        print("NULL from fmi3InstantiateCoSimulation")
        return
    try:
        status = fn(host)
    except AssertionError as exc:
        print(f"a check of the row failed ({str(exc).splitlines()[0][:60] if str(exc) else 'assert'})")
        return
    fatal = " (logged Fatal)" if any(s == 4 for s, _ in host.messages) else ""
    print(f"{_NAMES.get(status, status)}{fatal}")


def _child(name, fmu, tmp):
    proc = subprocess.run([sys.executable, __file__, "--one", name, str(fmu), str(tmp)], capture_output=True,
                          text=True, timeout=300)
    if proc.returncode < 0:
        return f"killed by {signal.Signals(-proc.returncode).name}"
    lines = proc.stdout.strip().splitlines()
    return lines[-1] if lines else f"exit code {proc.returncode}: {proc.stderr.strip().splitlines()[-1:]}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="rows whose name contains this")
    ap.add_argument("--one", nargs=3, metavar=("ROW", "FMU", "TMP"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        _one(*args.one)
        return
    import test_fmi3_export_layer as t

    with tempfile.TemporaryDirectory(prefix="fmi3_calls_") as tmp:
        tmp = Path(tmp)
        fmus = _build(tmp)
        print("| row | expected | adrc-cosim | pythonfmu3 stock |\n|---|---|---|---|")
        for i, (name, (kind, _, expected)) in enumerate(t.CASES.items()):
            if args.only and args.only not in name:
                continue
            got = [_child(name, fmus[layer][kind], tmp / f"{layer}{i}") for layer in ("ours", "stock")]
            print(f"| {name} | {_NAMES.get(expected, expected)} | {got[0]} | {got[1]} |", flush=True)


if __name__ == "__main__":
    main()
