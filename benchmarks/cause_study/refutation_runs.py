r"""The refutation runs of every cause and every ``differs`` reason (issue 23).

Each entry names a row, the hypothesis its reason rests on, the knob that would flip the
row if the hypothesis were wrong, the run (a shipped scenario with parameters changed via
:func:`cosim.engine.scenario.with_values`; the shipped files are not touched) and the metric read.
The script runs them all and writes ``benchmarks/cause_study/refutations.json`` (the
numbers) and ``refutations.md`` (the table the report links)::

    python benchmarks/cause_study/refutation_runs.py [--fmu-dir build/fmus] [--only PREFIX]

Cost: about 40 runs, a few minutes on one core (the manipulator runs take ~3 s each, the
AGV tracking run ~20 s).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
HERE = ROOT / "benchmarks" / "cause_study"
TUNING = ROOT / "benchmarks" / "manipulator_tuning" / "result.json"


def _tuned(ctrl):
    return json.loads(TUNING.read_text())[ctrl]["gains"] if TUNING.exists() else {}


def _b(b1, b2=None):
    return {"joint1.b0": b1, "joint2.b0": b1 if b2 is None else b2}


#: (row, hypothesis, knob, scenario key, [(label, {target: value}), ...], metric names)
REFUTATIONS = [
    ("agv.eso.converge_s.vppeso",
     "the 0.16 s is set by the poles near 0.5 and by the 5 % threshold of 'converged', not by the schedule",
     "VPPESO schedule gain delta (x0, x10) and the threshold (5/10/20 %, MEASURED rows)", "agv/eso_test",
     [("delta = 100 (shipped)", {}), ("delta = 0 (fixed poles)", {"ctrl_vpp.delta": 0.0}),
      ("delta = 1000", {"ctrl_vpp.delta": 1000.0})],
     ("converge_vppeso", "converge10_vppeso", "converge20_vppeso", "converge_fixed", "pole_variation")),
    ("agv.eso.faster_than_fixed",
     "a pole change of 0.002 leaves the VPPESO the fixed-pole ESO; a larger schedule would make it faster",
     "delta x10 (poles move ~0.02)", "agv/eso_test",
     [("delta = 100 (shipped)", {}), ("delta = 1000", {"ctrl_vpp.delta": 1000.0})],
     ("converge_vppeso", "converge_fixed", "pole_variation", "peak_u_vppeso", "peak_u_fixed")),
    ("agv.eso.less_saturation",
     "the peaks are equal because the poles barely move; a larger schedule would lower the VPPESO's peak",
     "delta x10", "agv/eso_test",
     [("delta = 100 (shipped)", {}), ("delta = 1000", {"ctrl_vpp.delta": 1000.0})],
     ("peak_u_vppeso", "peak_u_fixed")),
    ("agv.eso.rms.vs_fixed",
     "the noise moves the VPPESO's poles towards p_min (a faster, noisier observer); without the schedule "
     "the two are the same observer",
     "delta = 0; p_min = p0 (no room to move)", "agv/eso_table2",
     [("shipped", {}), ("delta = 0", {"ctrl_vpp.delta": 0.0}), ("p_min = 0.50", {"ctrl_vpp.p_min": 0.5})],
     ("rms_vppeso", "rms_fixed", "pole_variation")),
    ("agv.tracking.converges",
     "the P speed loop (k = 160, no integral action) trails the moving target; a stiffer loop would cut the RMS",
     "speed gain k (160 -> 640) and the outer gains k1 = k2 (0.5 -> 2)", "agv/tracking",
     [("shipped", {}), ("k = 640", {"speed.k": 640.0}), ("k1 = k2 = 2", {"guidance.k1": 2.0, "guidance.k2": 2.0})],
     ("rms_pos_second_half", "max_pos_second_half")),
    ("auv.torque_violence",
     "the torque's rate is set by the sensor noise, alike with the LESO on and off",
     "sensor noise off (xi_noise_std = omega_noise_std = 0); omega_o x4", "auv/hover",
     [("shipped", {}), ("no sensor noise", {"plant.xi_noise_std": 0.0, "plant.omega_noise_std": 0.0}),
      ("omega_o = 6", {"controller.omega_o": 6.0})],
     ("torque_rate_rms_leso_off", "torque_rate_rms_leso_on")),
]

#: what each entry's runs show (written after the runs, from their numbers)
OUTCOMES = {
    "agv.eso.converge_s.vppeso": "holds: the 5 % time is 0.16 s with delta 0, 100 and 1000; only the threshold "
                                 "(20 %: 0.12 s) moves it inside the bound",
    "agv.eso.faster_than_fixed": "holds, and more: a 10x schedule (poles move 0.017) still converges at the fixed "
                                 "poles' 0.16 s; eq. 43 does not make the observer faster here",
    "agv.eso.less_saturation": "refutes 'a larger schedule would lower the peak': with delta x10 the VPPESO's peak "
                               "rises (0.01385 V against the fixed 0.01372 V)",
    "agv.eso.rms.vs_fixed": "holds: delta = 0 gives the fixed-pole values exactly; p_min = 0.50 (less room) "
                            "brings the VPPESO within 1.2 % of them",
    "agv.tracking.converges": "refutes the speed loop (k = 640: 0.0262 m, unchanged); the knob is the paper's "
                              "outer gains k1 = k2 = 0.5: at 2 the RMS is 0.0071 m and the row would hold",
    "auv.torque_violence": "holds: without sensor noise both rates are below 1e-15 N m/s; omega_o x4 leaves "
                           "the ratio at 1.00",
    "manipulator.literal.E1.cpe_rms_mm.adrc": "holds for the saturation (u_1 at the limit 97 % at b_hat = 2, 1 % "
                                              "at 32, 0 above); the CPE is best at b_hat = 32 (5.3 mm) and worse at "
                                              "the true gains (28.8 mm): with the paper's kp = 150, kd = 4 a "
                                              "correct b_hat leaves a soft PD",
    "manipulator.literal.E1.cpe_rms_ranking": "holds: omega_o x4 and kd = 16 do not flip it; b_hat = 32 with "
                                              "kp = 600 gives 1.37 mm, still above the PID's 0.14 mm",
    "manipulator.E2.cpe_rms_mm.pid": "partly: at 10 V the tuned PID's E2 CPE_RMS triples (3.1 mm, max 16 mm) "
                                     "but does not break down as in the paper (47 mm): the reserve is part of "
                                     "the cause, not all of it",
    "manipulator.literal.E2.cpe_rms_mm.pid": "partly, as for the primary reading: 10 V gives 2.7 mm (max 16 mm)",
    "manipulator.E1.adrc_rugged": "partly: a 5 ms derivative filter cuts the PID's du/dt RMS 7.5-fold (279 V/s) "
                                  "without changing its CPE, but it stays 10x the ADRC's (29 V/s): the ADRC's "
                                  "voltage is the smoother one on this plant",
    "manipulator.E1.cpe_rms_ranking": "nearly flips: omega_o x2 (outside the declared space) gives 0.374 mm "
                                      "against the PID's 0.367 mm; the observer's lag is the knob",
    "manipulator.E2.cpe_rms_mm.adrc": "b_hat matters (x0.5: 0.44 mm, x2: 1.33 mm) but no b_hat brings the E2 "
                                      "error near the paper's 9 mm: the size is the plant's",
}

_E1A, _E1P, _E2A, _E2P = ("manipulator/e1_adrc_motor", "manipulator/e1_pid_motor",
                          "manipulator/e2_adrc_motor", "manipulator/e2_pid_motor")
_CPE = ("cpe_rms_mm", "cpe_max_mm", "control_energy_v2s", "u1_saturated_fraction")
_E2 = ("cpe_rms_mm", "cpe_max_mm", "u2_saturated_fraction", "e_phi_range_rad")


def _manipulator_refutations():
    """The paper-B entries: b_hat among the knobs (the gains of the tuning result are read
    from benchmarks/manipulator_tuning/result.json)."""
    adrc = _tuned("adrc")
    return [
        ("manipulator.literal.E1.cpe_rms_mm.adrc",
         "with the paper's b_hat = 2 against true motor-angle gains of 123 and 321 rad/s^2/V the ADRC's "
         "u = (u_bar - f_hat)/b_hat saturates u_1; b_hat near the true gain removes that",
         "b_hat (2, 8, 32, 128, true gains) with the paper's kp, kd, omega_o", _E1A,
         [("b_hat = 2 (paper)", {}), ("b_hat = 8", _b(8.0)), ("b_hat = 32", _b(32.0)),
          ("b_hat = 128", _b(128.0)), ("b_hat = (123, 321)", _b(123.0, 321.0))], _CPE),
        ("manipulator.literal.E1.cpe_rms_ranking",
         "the ranking is set by b_hat and the PD stiffness, not by omega_o or kd",
         "omega_o x4, kd x4, b_hat = 32 with kp = 600", _E1A,
         [("paper's gains", {}), ("omega_o x 4", {"joint1.omega_o": 50.0, "joint2.omega_o": 36.0}),
          ("kd = 16", {"joint1.kd": 16.0, "joint2.kd": 16.0}),
          ("b_hat = 32, kp = 600", {**_b(32.0), "joint1.kp": 600.0, "joint2.kp": 600.0})], _CPE),
        ("manipulator.E2.cpe_rms_mm.pid",
         "the PID keeps the path in E2 because the drives have 1.5x reserve over the E2 torques (10.9 V of 12 V "
         "needed); a smaller reserve would make it break down as in the paper",
         "drive reserve: the controllers' voltage limit u_max 12 -> 10 V (below the 10.9 V needed)",
         "manipulator/e2_pid_tuned",
         [("tuned PID", {}), ("tuned PID, u_max = 10 V", {"joint1.u_max": 10.0, "joint2.u_max": 10.0})], _E2),
        ("manipulator.literal.E2.cpe_rms_mm.pid", "as for the primary reading: the drive reserve",
         "u_max 12 -> 10 V, the paper's gains", _E2P,
         [("paper's PID", {}), ("u_max = 10 V", {"joint1.u_max": 10.0, "joint2.u_max": 10.0})], _E2),
        ("manipulator.E1.adrc_rugged",
         "the PID's derivative of the quantised encoder angle (kd/Ts times one encoder step) makes the PID's "
         "voltage the rugged one; filtering the PID's derivative would let the ADRC's be the more rugged",
         "PID derivative filter tau (0 -> 5 ms), tuned gains", "manipulator/e1_pid_tuned",
         [("tuned PID", {}), ("tuned PID, derivative filter 5 ms",
                             {"joint1.derivative_filter_tau": 0.005, "joint2.derivative_filter_tau": 0.005})],
         ("u_rate_rms_v_per_s", "cpe_rms_mm")),
        ("manipulator.E1.cpe_rms_ranking",
         "no ADRC tuning in the declared space that passes the overshoot test reaches the PID's CPE; the "
         "ADRC's best point is limited by its observer lag at omega_o = (50, 36) rad/s",
         "omega_o x2 (100, 72 rad/s) on the chosen ADRC (outside the declared space)", "manipulator/e1_adrc_tuned",
         [("chosen ADRC", {}), ("omega_o x 2", {"joint1.omega_o": 100.0, "joint2.omega_o": 72.0})],
         ("cpe_rms_mm", "cpe_max_mm", "control_energy_v2s")),
        ("manipulator.E2.cpe_rms_mm.adrc",
         "the ADRC's E2 error stays small because b_hat = 128 is near the true motor-angle gains; its size "
         "(0.65 mm, not 9 mm) is the plant's, not b_hat's",
         "b_hat of the tuned ADRC x0.5 and x2", "manipulator/e2_adrc_tuned",
         [("tuned ADRC", {}), ("b_hat x 0.5", _b(0.5 * adrc.get("joint1.b0", 2.0), 0.5 * adrc.get("joint2.b0", 2.0))),
          ("b_hat x 2", _b(2.0 * adrc.get("joint1.b0", 2.0), 2.0 * adrc.get("joint2.b0", 2.0)))], _E2),
    ]


def _run_one(key, values, names, fmu_dir):
    from cosim.engine.run import run
    from cosim.engine.scenario import load_scenario, with_values

    scn = load_scenario(ROOT / "scenarios" / f"{key}.toml", fmu_dir=fmu_dir)
    if values:
        scn = with_values(scn, values)
    res = run(scn, figures=False, keep_signals=False)
    return {n: res.metrics.get(n) for n in names}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu-dir", default=None)
    ap.add_argument("--only", default="", help="only the rows whose id starts with this")
    ap.add_argument("--outcomes-only", action="store_true",
                    help="do not run: add OUTCOMES to refutations.json and rewrite refutations.md")
    args = ap.parse_args(argv)
    if args.outcomes_only:
        out = json.loads((HERE / "refutations.json").read_text())
        for e in out:
            e["outcome"] = OUTCOMES.get(e["row"], "-")
        _write(out, "")
        return
    out = []
    for row, hyp, knob, key, runs, names in [*REFUTATIONS, *_manipulator_refutations()]:
        if not row.startswith(args.only):
            continue
        results = []
        for label, values in runs:
            print(f"{row}: {label}", flush=True)
            results.append({"label": label, "values": values, "metrics": _run_one(key, values, names, args.fmu_dir)})
        out.append({"row": row, "hypothesis": hyp, "knob": knob, "scenario": f"scenarios/{key}.toml",
                    "runs": results, "outcome": OUTCOMES.get(row, "-")})
    _write(out, args.only)


def _write(out, only):
    path = HERE / ("refutations.json" if not only else f"refutations_{only}.json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    lines = ["# Refutation runs (issue 23)", "",
             "Written by `python benchmarks/cause_study/refutation_runs.py`: for each reason a row gives, "
             "the hypothesis, the knob that would flip the row if the hypothesis were wrong, the runs "
             "(shipped scenario with the parameters changed) and what they gave.", ""]
    for e in out:
        lines += [f"## `{e['row']}`", "", f"Hypothesis: {e['hypothesis']}.", "", f"Knob: {e['knob']}; "
                  f"runs of `{e['scenario']}`.", "", f"Outcome: {e.get('outcome', '-')}.", ""]
        names = list(e["runs"][0]["metrics"])
        lines += ["| run | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for r in e["runs"]:
            lines.append(f"| {r['label']} | " + " | ".join(_fmt(r["metrics"][n]) for n in names) + " |")
        lines.append("")
    (HERE / ("refutations.md" if not only else f"refutations_{only}.md")).write_text("\n".join(lines))
    print("\n".join(lines))


def _fmt(v):
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


if __name__ == "__main__":
    main()
