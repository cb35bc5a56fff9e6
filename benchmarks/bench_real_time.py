"""A real-time AUV hover run (hardware-in-the-loop pacing): jitter p50/p99/max, overruns, lateness.

    python benchmarks/bench_real_time.py [--stop 60] [--speed 1]

Runs scenarios/auv/hover.toml for --stop simulated seconds paced to the wall clock (base step
10 ms) and prints run.json's ``real_time`` record and the machine's load average, which the
jitter depends on.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
from pathlib import Path

import cosim
from cosim.realtime import RealTimeSettings

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--speed", type=float, default=1.0)
    a = ap.parse_args()
    scn = cosim.load_scenario(ROOT / "scenarios" / "auv" / "hover.toml")
    n = round((a.stop - scn.start) / scn.base_step)
    scn = dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)
    with tempfile.TemporaryDirectory() as tmp:
        res = cosim.run(scn, out_dir=Path(tmp) / "rt", figures=False, real_time=RealTimeSettings(speed=a.speed))
        rt = json.loads((Path(tmp) / "rt" / "run.json").read_text())["real_time"]
    print(f"AUV hover, {a.stop:g} s at speed {a.speed:g}: {res.steps_done} steps, wall {res.wall_time:.2f} s, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"  jitter p50 {rt['jitter_p50_s'] * 1e6:.1f} us, p99 {rt['jitter_p99_s'] * 1e6:.1f} us, "
          f"max {rt['jitter_max_s'] * 1e6:.1f} us; overruns {rt['overruns']} of {rt['steps']}; "
          f"worst lateness {rt['worst_lateness_s'] * 1e6:.1f} us")


if __name__ == "__main__":
    main()
