"""Record every shipped scenario's ``signals.csv``, cut to a few seconds, to prove that a
change of the engine changed no value.

Per scenario (``scenarios/*/*.toml`` but the sweeps): the run is cut to
``min(stop, max(start + SECONDS, last event + 1 s), start + LONGEST)`` (an integer number
of base steps, so that every event of the first LONGEST seconds is in it), run with its own
coupling, no metrics, checks or figures, into a temporary folder. What is kept: the
SHA-256 of ``signals.csv``, its header, its row count and the values of at most
``ROWS`` rows (the first, the last and evenly spaced rows between) of every numeric column.

``python tests/scenario_snapshot.py OUT.json [--fmu-dir DIR]`` writes the snapshot with the
fingerprint of the machine (CPU model, Python, numpy and scipy versions): on a machine with
the same fingerprint the test holds the hash bit for bit; elsewhere the values to 1e-12
relative, as ``test_fmu_snapshot.py`` holds the FMUs.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
#: the shortest cut run, and the longest, in seconds of simulated time
SECONDS, LONGEST = 2.0, 40.0
#: the rows whose values are kept
ROWS = 60


def shipped_scenarios():
    """The shipped scenario files, named ``folder/stem``."""
    return {f"{p.parent.name}/{p.stem}": p for p in sorted(SCENARIOS.glob("*/*.toml"))
            if p.parent.name != "sweeps"}


def fingerprint():
    """What makes two machines compute the same bits: the CPU model and the versions."""
    import numpy
    import scipy

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu": cpu, "python": platform.python_version(),
            "numpy": numpy.__version__, "scipy": scipy.__version__}


def cut(scenario):
    """``scenario`` cut to a few seconds past its last event (at most LONGEST seconds),
    without metrics, checks or figures."""
    events = [ev.time for ev in scenario.events if ev.time <= scenario.start + LONGEST - 1.0]
    seconds = max([SECONDS] + [t + 1.0 - scenario.start for t in events])
    n = min(scenario.n_steps, round(seconds / scenario.base_step))
    return dataclasses.replace(scenario, stop=scenario.start + n * scenario.base_step, n_steps=n,
                               metrics=(), figures=(), checks=())


def record(path, fmu_dir=None):
    """The snapshot of one scenario file."""
    import numpy as np

    import cosim

    scn = cut(cosim.load_scenario(path, fmu_dir=fmu_dir))
    with tempfile.TemporaryDirectory() as tmp:
        cosim.run(scn, out_dir=Path(tmp) / "run", figures=False, fmu_dir=fmu_dir)
        csv = Path(tmp) / "run" / "signals.csv"
        raw = csv.read_bytes()
        sig = cosim.read_signals(csv)
    n = len(sig)
    rows = sorted(set(np.linspace(0, n - 1, min(ROWS, n)).round().astype(int).tolist()))
    values = {name: [float(sig[name][i]) for i in rows] for name in sig.dtype.names
              if sig.dtype[name].kind in "fiub"}
    return {"sha256": hashlib.sha256(raw).hexdigest(), "header": raw.split(b"\n", 1)[0].decode(),
            "n_rows": n, "rows": rows, "values": values}


def main(argv):
    out = Path(argv[0])
    fmu_dir = argv[argv.index("--fmu-dir") + 1] if "--fmu-dir" in argv else None
    snap = {"fingerprint": fingerprint(), "seconds": SECONDS,
            "scenarios": {name: record(p, fmu_dir) for name, p in shipped_scenarios().items()}}
    out.write_text(json.dumps(snap, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
