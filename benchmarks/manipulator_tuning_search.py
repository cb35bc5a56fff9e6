r"""Paper B: the declared tuning search (benchmarks/manipulator_tuning/DECLARATION.md).

Runs the paper's own tuning procedure on our plant, on our sweep engine as it stands, and
picks the pair of gains by the declared rule::

    python benchmarks/manipulator_tuning_search.py --write-sweeps   # the four sweep files
    python benchmarks/manipulator_tuning_search.py [--workers 1] [--fmu-dir build/fmus]
    python benchmarks/manipulator_tuning_search.py --write-scenarios  # from result.json

The second form runs ``cosim sweep`` on ``benchmarks/manipulator_tuning/{pid,adrc}_{step,e1}.toml``
into ``benchmarks/manipulator_tuning/out/`` (a rerun skips completed runs), reads the four
``summary.csv``, applies the declaration's selection and writes ``result.json`` and
``result.md`` beside the declaration. It prints the chosen gains and the numbers.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "benchmarks" / "manipulator_tuning"

#: the declared space (DECLARATION.md); both joints get the same values
PID_KP = (50.0, 100.0, 150.0, 300.0, 600.0)
PID_KD = (0.5, 1.0, 2.0, 4.0)
ADRC_B_HAT = (2.0, 8.0, 32.0, 128.0, 512.0)
ADRC_OMEGA_SCALE = (1.0, 2.0, 4.0)
ADRC_KP = (150.0, 600.0, 2400.0)
ADRC_KD = (4.0, 16.0, 64.0)
PAPER_OMEGA = (12.5, 9.0)
#: the declared rules
MAX_OVERSHOOT = 0.10
SIMILAR = (2.0 / 3.0, 1.5)
E1_METRICS = ("cpe_rms_mm", "cpe_max_mm", "control_energy_v2s", "u1_saturated_fraction")


def pid_points():
    """``[{target: value}]`` of the PID grid."""
    return [{"joint1.kp": kp, "joint2.kp": kp, "joint1.kd": kd, "joint2.kd": kd}
            for kp, kd in itertools.product(PID_KP, PID_KD)]


def adrc_points():
    """``[{target: value}]`` of the ADRC grid."""
    return [{"joint1.b0": b, "joint2.b0": b, "joint1.omega_o": c * PAPER_OMEGA[0],
             "joint2.omega_o": c * PAPER_OMEGA[1], "joint1.kp": kp, "joint2.kp": kp,
             "joint1.kd": kd, "joint2.kd": kd}
            for b, c, kp, kd in itertools.product(ADRC_B_HAT, ADRC_OMEGA_SCALE, ADRC_KP, ADRC_KD)]


def _sweep_text(name, ctrl, test, points, metrics):
    scenario = f"{test}_{ctrl}_motor"
    lines = [f"# Paper B tuning search (benchmarks/manipulator_tuning/DECLARATION.md): {ctrl.upper()} "
             f"points on {scenario}.", "# Written by benchmarks/manipulator_tuning_search.py --write-sweeps.",
             "", "[sweep]", f'name = "{name}"',
             f'description = "Paper B tuning search, {ctrl.upper()}, {test} runs (motor-shaft angles)"',
             "metrics = [" + ", ".join(f'"{m}"' for m in metrics) + "]", 'mode = "zip"', "",
             "[sweep.series]", f'{ctrl} = "../../scenarios/manipulator/{scenario}.toml"', ""]
    for target in points[0]:
        lines += ["[[parameters]]", f'target = "{target}"',
                  "values = [" + ", ".join(repr(p[target]) for p in points) + "]", ""]
    return "\n".join(lines)


def sweep_files():
    """``{file stem: (controller, test, points, metrics)}`` of the four sweeps."""
    return {f"{ctrl}_{test}": (ctrl, test, pts, metrics)
            for ctrl, pts in (("pid", pid_points()), ("adrc", adrc_points()))
            for test, metrics in (("step", ("overshoot",)), ("e1", E1_METRICS))}


def write_sweeps():
    for stem, (ctrl, test, pts, metrics) in sweep_files().items():
        (HERE / f"{stem}.toml").write_text(_sweep_text(f"manipulator_tuning_{stem}", ctrl, test, pts, metrics))
        print(f"wrote {HERE / stem}.toml ({len(pts)} points)")


def run_sweeps(workers, fmu_dir):
    for stem in sweep_files():
        cmd = [sys.executable, "-m", "cosim", "sweep", str(HERE / f"{stem}.toml"), "--workers", str(workers),
               "--out", str(HERE / "out" / stem)]
        if fmu_dir:
            cmd += ["--fmu-dir", fmu_dir]
        print(" ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, cwd=ROOT)


def _number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def read_summary(stem):
    """Rows of one sweep's summary.csv with the values and metrics as floats."""
    with open(HERE / "out" / stem / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (_number(v) if k not in ("id", "series", "run_status", "run_error") else v)
             for k, v in r.items()} for r in rows]


def _key(row, targets):
    return tuple(row[t] for t in targets)


def controller_points(ctrl):
    """Each point of ``ctrl``: its gains, its overshoot and its E1 metrics (None if failed)."""
    targets = list(pid_points()[0] if ctrl == "pid" else adrc_points()[0])
    step = {_key(r, targets): r for r in read_summary(f"{ctrl}_step")}
    e1 = {_key(r, targets): r for r in read_summary(f"{ctrl}_e1")}
    out = []
    for k, s in step.items():
        e = e1.get(k, {})
        point = {"gains": dict(zip(targets, k)), "overshoot": s.get("overshoot"),
                 "status": (s["run_status"], e.get("run_status"))}
        point.update({m: e.get(m) for m in E1_METRICS})
        out.append(point)
    return out


def _kept(points):
    return [p for p in points if p["overshoot"] is not None and p["overshoot"] <= MAX_OVERSHOOT
            and p["cpe_rms_mm"] is not None and p["control_energy_v2s"]]


def _ratios(a, p):
    return a["cpe_rms_mm"] / p["cpe_rms_mm"], a["control_energy_v2s"] / p["control_energy_v2s"]


def select(pid, adrc):
    """The declared selection: ``(pid_point, adrc_point, similar, counts)``."""
    kp, ka = _kept(pid), _kept(adrc)
    lo, hi = SIMILAR
    pairs = [(p, a) for p in kp for a in ka if all(lo <= r <= hi for r in _ratios(a, p))]
    counts = {"pid_points": len(pid), "adrc_points": len(adrc), "pid_pass_overshoot": len(kp),
              "adrc_pass_overshoot": len(ka), "similar_pairs": len(pairs)}
    if pairs:
        p, a = min(pairs, key=lambda pa: (max(pa[0]["cpe_rms_mm"], pa[1]["cpe_rms_mm"]),
                                          pa[0]["control_energy_v2s"] + pa[1]["control_energy_v2s"]))
        return p, a, True, counts
    if not kp or not ka:
        return None, None, False, counts
    p, a = min(((p, a) for p in kp for a in ka),
               key=lambda pa: max(abs(math.log(r)) for r in _ratios(pa[1], pa[0])))
    return p, a, False, counts


def _gains_line(point):
    g = point["gains"]
    keys = sorted({k.split(".")[1] for k in g})
    return ", ".join(f"{k} = " + "/".join(f"{g[f'joint{j}.{k}']:g}" for j in (1, 2)) for k in keys)


def write_result(pid, adrc):
    p, a, similar, counts = select(pid, adrc)
    result = {"declaration": "benchmarks/manipulator_tuning/DECLARATION.md", "counts": counts,
              "similar": similar, "pid": p, "adrc": a,
              "ratios": None if p is None else dict(zip(("cpe_rms", "energy"), _ratios(a, p))),
              "best_pid_alone": min(_kept(pid), key=lambda x: x["cpe_rms_mm"], default=None),
              "best_adrc_alone": min(_kept(adrc), key=lambda x: x["cpe_rms_mm"], default=None)}
    (HERE / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    lines = ["# Paper B tuning search: result", "",
             "Written by `python benchmarks/manipulator_tuning_search.py` from the sweeps declared in "
             "[DECLARATION.md](DECLARATION.md) (committed before this result).", "",
             "| count | value |", "|---|---|", *[f"| {k} | {v} |" for k, v in counts.items()], ""]
    if p is None:
        lines += ["No point of one controller passes the overshoot test: nothing chosen.", ""]
    else:
        r = result["ratios"]
        lines += [("A similar pair exists; the chosen one:" if similar else
                   "**No similar pair**: the pair nearest to similar (declared fallback):"), "",
                  "| controller | gains | overshoot [1] | CPE_RMS [mm] | CPE max [mm] | energy [V^2 s] | u1 saturated [1] |",
                  "|---|---|---|---|---|---|---|"]
        for name, pt in (("PID", p), ("ADRC", a)):
            lines.append(f"| {name} | {_gains_line(pt)} | {pt['overshoot']:.4g} | {pt['cpe_rms_mm']:.4g} | "
                         f"{pt['cpe_max_mm']:.4g} | {pt['control_energy_v2s']:.4g} | {pt['u1_saturated_fraction']:.3g} |")
        lines += ["", f"Ratios ADRC/PID: CPE_RMS {r['cpe_rms']:.3f}, energy {r['energy']:.3f} "
                      f"(similar: both in [{SIMILAR[0]:.3f}, {SIMILAR[1]:.3f}]).", ""]
        for name, key in (("PID", "best_pid_alone"), ("ADRC", "best_adrc_alone")):
            b = result[key]
            lines.append(f"Best {name} alone (overshoot <= 10 %): {_gains_line(b)}, CPE_RMS "
                         f"{b['cpe_rms_mm']:.4g} mm, energy {b['control_energy_v2s']:.4g} V^2 s.")
        lines.append("")
    (HERE / "result.md").write_text("\n".join(lines))
    print("\n".join(lines))


_TUNED_HEAD = """# Paper B, PRIMARY READING: gains chosen by the declared tuning search (benchmarks/manipulator_tuning/
# DECLARATION.md, committed before its result; result in result.md / result.json), the
# paper's own procedure on our plant. Written by benchmarks/manipulator_tuning_search.py
# --write-scenarios from {source}: only the joint controllers' gains differ.
"""


def _joint_line(ctrl, gains, joint, line):
    """``line`` (a ``parameters = {...}`` line of component ``joint``) with the chosen gains."""
    import re

    for name in (("kp", "kd") if ctrl == "pid" else ("kp", "kd", "omega_o", "b0")):
        value = gains[f"joint{joint}.{name}"]
        line = re.sub(rf"\b{name} = [-+0-9.eE]+", f"{name} = {value!r}", line)
    return line


def tuned_text(source_text, ctrl, gains, source):
    """The scenario text of ``source_text`` with the chosen gains (and the ESO metric's b_hat)."""
    out, comp = [], None
    for line in source_text.splitlines():
        if line.startswith("[components."):
            comp = line.strip()[len("[components."):-1]
        if comp in ("joint1", "joint2") and line.startswith("parameters = "):
            line = _joint_line(ctrl, gains, int(comp[-1]), line)
        if line.startswith("b_hat = [") and ctrl == "adrc":
            line = f"b_hat = [{gains['joint1.b0']!r}, {gains['joint2.b0']!r}]"
        if line.startswith("name = \"") and comp is None:
            line = line.replace("_motor\"", "_tuned\"")
        out.append(line)
    return _TUNED_HEAD.format(source=source) + "\n".join(out) + "\n"


def write_scenarios():
    result = json.loads((HERE / "result.json").read_text())
    scn = ROOT / "scenarios" / "manipulator"
    names = [(f"{e}_{c}_motor", f"{e}_{c}_tuned", c) for e in ("e1", "e2") for c in ("pid", "adrc")]
    names.append(("step_pid_motor", "step_pid_tuned", "pid"))
    for src, dst, ctrl in names:
        text = tuned_text((scn / f"{src}.toml").read_text(), ctrl, result[ctrl]["gains"],
                          f"scenarios/manipulator/{src}.toml")
        (scn / f"{dst}.toml").write_text(text)
        print(f"wrote scenarios/manipulator/{dst}.toml")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write-sweeps", action="store_true", help="write the four sweep files and stop")
    ap.add_argument("--select-only", action="store_true", help="do not run; select from the summaries")
    ap.add_argument("--write-scenarios", action="store_true",
                    help="write scenarios/manipulator/*_tuned.toml from result.json and stop")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--fmu-dir", default=None)
    args = ap.parse_args(argv)
    if args.write_sweeps:
        write_sweeps()
        return
    if args.write_scenarios:
        write_scenarios()
        return
    if not args.select_only:
        run_sweeps(args.workers, args.fmu_dir)
    write_result(controller_points("pid"), controller_points("adrc"))


if __name__ == "__main__":
    main()
