"""How scenarios/agv/eso_table2.toml's noise levels were found (paper A, Table 2); run by hand.

    python tests/agv_table2_fit.py [--fmu-dir DIR]

Runs eso_table2.toml over a grid of heading-noise std (sigma_n, rad) and white-disturbance
std (sigma_w, rad/s^2), three noise seeds each, and prints the mean RMS errors of the three
observers and the fit error sum_i log(rms_i / paper_i)^2 of the VPPESO row (the only row
fitted); then the alternative explanation, an initial heading error theta0 (with the
white disturbance or without), which fits worse: it cannot give x1 and x2 in the paper's
ratio. Not a test (no ``test_`` prefix): it takes about half a minute.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import cosim

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "agv" / "eso_table2.toml"
PAPER = {"vppeso": (0.0007, 0.0386, 0.8885), "vgeso": (0.0016, 0.0655, 1.0617)}
SHIPPED = "theta_noise_std = 3.8e-4, f_noise_std = 0.5, noise_seed = 0"


def rms_rows(sigma_n, sigma_w, seed, fmu_dir, tmp, theta0=0.0):
    """Metrics ``rms_vppeso``, ``rms_fixed``, ``rms_vgeso`` of one run (``theta0``: initial heading error)."""
    text = SCENARIO.read_text()
    assert text.count(SHIPPED) == 3, "eso_table2.toml no longer has the shipped noise line"
    text = text.replace(SHIPPED, f"theta_noise_std = {sigma_n!r}, f_noise_std = {sigma_w!r}, noise_seed = {seed}, "
                                 f"theta0 = {theta0!r}")
    if theta0:  # leave out the t = 0 sample, whose error is theta0 itself: the fairest window for it
        text = text.replace("window = [0.0, 2.0]", "window = [0.01, 2.0]")
    tmp.write_text(text)
    m = cosim.run(cosim.load_scenario(tmp, fmu_dir=fmu_dir), figures=False).metrics
    return {k: np.array(m[f"rms_{k}"]) for k in ("vppeso", "fixed", "vgeso")}


def fit_error(rms, paper):
    return float(sum(math.log(a / b) ** 2 for a, b in zip(rms, paper)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-dir", default=None)
    args = ap.parse_args(argv)
    tmp = Path("/tmp") / "agv_table2_fit.toml"
    rows = []
    grid = [(n, w) for n in (2e-4, 3e-4, 4e-4, 5e-4) for w in (0.0, 0.3, 0.6, 0.9)]   # coarse
    grid += [(n, w) for n in (3.6e-4, 3.8e-4, 4.2e-4) for w in (0.4, 0.5)]             # fine
    for sigma_n, sigma_w in grid:
            runs = [rms_rows(sigma_n, sigma_w, seed, args.fmu_dir, tmp) for seed in range(3)]
            mean = {k: np.mean([r[k] for r in runs], axis=0) for k in runs[0]}
            rows.append((fit_error(mean["vppeso"], PAPER["vppeso"]), sigma_n, sigma_w, mean))
    for err, sn, sw, mean in sorted(rows, key=lambda r: r[0]):
        print(f"fit {err:7.4f}  sigma_n {sn:.1e}  sigma_w {sw:.1f}  " + _fmt(mean))
    # the alternative: an initial heading error (observer starts at 0), no noise
    alt = []
    for theta0 in (0.45, 0.55, 0.65, 0.75, 0.9):
        for sigma_w in (0.0, 0.3):
            runs = [rms_rows(0.0, sigma_w, seed, args.fmu_dir, tmp, theta0) for seed in range(3)]
            mean = {k: np.mean([r[k] for r in runs], axis=0) for k in runs[0]}
            alt.append((fit_error(mean["vppeso"], PAPER["vppeso"]), theta0, sigma_w, mean))
    for err, th, sw, mean in sorted(alt, key=lambda r: r[0])[:3]:
        print(f"fit {err:7.4f}  theta0 {th:.2f} rad, no noise, sigma_w {sw:.1f}  " + _fmt(mean))


def _fmt(mean):
    return "  ".join(f"{k} [{', '.join(f'{v:.4g}' for v in mean[k])}]" for k in mean)


if __name__ == "__main__":
    main()
