r"""Paper B, E1: why the decentralized ADRC does not beat the PID here (issue 14).

Re-runs the E1 scenarios (and a few plant and controller variants of them, none of which
changes the shipped scenarios or the plant of the claims) and writes a markdown document
with its figures::

    python benchmarks/manipulator_cause_study.py [--out benchmarks/cause_study] [--workers 2]

What it measures, all over cycles 2-3 (6-18 s) as the claims do:

* **CPE by joint.** The end-effector error of joint :math:`j` alone: the CPE of
  :math:`FK(q_j, q_{d,k})` (joint :math:`j` as run, the other joint exactly on its reference
  :math:`q_{d,k}`), against the side of the designed point of the same sample.
* **CPE by segment.** Samples in an LSPB blend (within :math:`T_b = T/24` = 0.25 s of a
  section boundary: the corners of the rectangle, a third of the time) against those on
  the constant-speed part of a side; RMS of each and the corners' share of
  :math:`\sum CPE^2`.
* **ESO lag against the PD.** The total disturbance the ESO of joint :math:`j` estimates,
  :math:`f_j = \ddot q_j - \hat b\,u_j` (from the plant's true angle, differentiated twice),
  against :math:`\hat f_j = \hat x_3`: cross-correlation lag and RMS error; and the lag of
  each joint behind its reference for the ADRC and the PID.
* **omega_o and kd.** E1 ADRC CPE_RMS with both observer bandwidths scaled by 0.5-8 and
  with kd = 2-24 (kp, b_hat as the paper's).
* **Plant variants** (the review's): no friction, triple friction, 4x and 8x rotor
  inertia, and b_hat equal to the true gain b at q = (0, 0).
* **Drive reserve.** The voltages that follow the E1 and E2 reference trajectories
  exactly: :math:`u = B(q)^{-1}(\ddot q_d - a_0(q, \dot q))` from the plant model's own
  right-hand side (affine in :math:`u`), peak over 6-18 s.
"""
from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.outputs.metrics import cross_correlation_lag  # noqa: E402
from cosim.reproduction.papers._manipulator_metrics import corner_mask, curvature_projection_error  # noqa: E402

CENTRE, SIZE = (0.25, 0.0), (0.15, 0.5)
WINDOW = (6.0, 18.0004)
LAG_WINDOW = (6.0, 17.4)  # leaves the +-0.5 s of shifts inside the record
SECTION, BLEND = 1.5, 0.25
FRICTION = ("F_m[1]", "F_m[2]", "beta_m[1]", "beta_m[2]", "F_j[1]", "F_j[2]", "beta_j[1]", "beta_j[2]")
OMEGA = (12.5, 9.0)  # the paper's observer bandwidths (Table 3)
OMEGA_FACTORS = (0.5, 1.0, 2.0, 4.0, 8.0)
KD_VALUES = (2.0, 4.0, 8.0, 16.0, 24.0)
SHARE = "corners' share of sum CPE^2"


def _plant_defaults():
    from plants_fmu.models.manipulator import ManipulatorParameters

    p = ManipulatorParameters()
    out = {}
    for name in ("F_m", "beta_m", "F_j", "beta_j", "J_m"):
        for j in (0, 1):
            out[f"{name}[{j + 1}]"] = getattr(p, name)[j]
    return out


def variants():
    """``{label: (scenario key, {target: value})}`` of every run of the study."""
    base = _plant_defaults()
    from plants_fmu.models.manipulator import ManipulatorParameters, input_gain

    b_true = input_gain(ManipulatorParameters())
    runs = {"adrc": ("e1_adrc", {}), "pid": ("e1_pid", {})}
    for ctrl in ("adrc", "pid"):
        runs[f"{ctrl}, no friction"] = (f"e1_{ctrl}", {f"plant.{n}": 0.0 for n in FRICTION})
        runs[f"{ctrl}, 3x friction"] = (f"e1_{ctrl}", {f"plant.{n}": 3.0 * base[n] for n in FRICTION})
        for k in (4, 8):
            runs[f"{ctrl}, {k}x rotor inertia"] = (f"e1_{ctrl}", {f"plant.J_m[{j}]": k * base[f"J_m[{j}]"]
                                                                  for j in (1, 2)})
    runs["adrc, motor angles"] = ("e1_adrc_motor", {})
    runs["pid, motor angles"] = ("e1_pid_motor", {})
    runs["adrc, b_hat = true b"] = ("e1_adrc", {"joint1.b0": b_true[0], "joint2.b0": b_true[1]})
    for f in OMEGA_FACTORS:
        runs[f"adrc, omega_o x {f:g}"] = ("e1_adrc", {"joint1.omega_o": f * OMEGA[0], "joint2.omega_o": f * OMEGA[1]})
    for kd in KD_VALUES:
        runs[f"adrc, kd = {kd:g}"] = ("e1_adrc", {"joint1.kd": kd, "joint2.kd": kd})
    return runs


def _run(job):
    """One run without output files: ``(label, signals, metrics)``."""
    from cosim.fmubuild.build import default_fmu_dir
    from cosim.engine.run import run
    from cosim.engine.scenario import load_scenario, with_values

    label, (key, values), fmu_dir = job
    scn = load_scenario(ROOT / "scenarios" / "manipulator" / f"{key}.toml", fmu_dir=fmu_dir or default_fmu_dir())
    if values:
        scn = with_values(scn, values)
    res = run(scn)
    return label, res.signals, res.metrics


def _win(t):
    return (t >= WINDOW[0] - 1e-9) & (t <= WINDOW[1] + 1e-9)


def _fk(q1, q2):
    from plants_fmu.models.manipulator import ManipulatorParameters

    p = ManipulatorParameters()
    return p.L1 * np.sin(q1) + p.L2 * np.sin(q1 + q2), -p.L1 * np.cos(q1) - p.L2 * np.cos(q1 + q2)


def _cpe_mm(x, y, side):
    return 1e3 * curvature_projection_error(x, y, side, CENTRE, SIZE)


def _rms(v):
    return float(np.sqrt(np.mean(np.square(v)))) if len(v) else float("nan")


def breakdown(s):
    """Per-joint and per-segment CPE of one run (mm) and the corners' share of sum CPE^2."""
    t = s["time"]
    w = _win(t)
    side = s["trajectory.side"][w]
    q = [s[f"plant.q_true[{j}]"][w] for j in (1, 2)]
    qd = [s[f"trajectory.q_d[{j}]"][w] for j in (1, 2)]
    total = _cpe_mm(s["plant.x"][w], s["plant.y"][w], side)
    joint1 = _cpe_mm(*_fk(q[0], qd[1]), side)
    joint2 = _cpe_mm(*_fk(qd[0], q[1]), side)
    corner = corner_mask(t[w], SECTION, BLEND)
    return {"rms": _rms(total), "max": float(total.max()),
            "joint 1 alone rms": _rms(joint1), "joint 2 alone rms": _rms(joint2),
            "corners rms": _rms(total[corner]), "straights rms": _rms(total[~corner]),
            "corners max": float(total[corner].max()), "straights max": float(total[~corner].max()),
            SHARE: float(np.sum(total[corner] ** 2) / np.sum(total ** 2)),
            "corner time fraction": float(np.mean(corner))}


def eso_lag(s, b_hat=2.0):
    """ESO estimate against the total disturbance it estimates, per joint: lag (s), RMS
    error over RMS of f; and the lag of each joint behind its reference (s)."""
    t = s["time"]
    out = {}
    for j in (1, 2):
        q = s[f"plant.q_true[{j}]"]
        acc = np.gradient(np.gradient(q, t), t)
        f = acc - b_hat * s[f"joint{j}.u"]
        w = _win(t)
        if f"joint{j}.f_hat" in s.dtype.names:
            fh = s[f"joint{j}.f_hat"]
            out[f"f_hat lag j{j} [ms]"] = 1e3 * cross_correlation_lag(t, fh, f, LAG_WINDOW, 0.5)
            out[f"f_hat rms error / rms f j{j}"] = _rms((fh - f)[w]) / _rms(f[w])
        out[f"q lag behind q_d j{j} [ms]"] = 1e3 * cross_correlation_lag(t, q, s[f"trajectory.q_d[{j}]"], LAG_WINDOW, 0.5)
    return out


def exact_voltages(s, payload):
    """Peak |u_j| (V) that follows the run's reference q_d exactly over 6-18 s, from the
    plant model's right-hand side (affine in u: a(u) = a0 + B u)."""
    from plants_fmu.models.manipulator import ManipulatorParameters, ManipulatorPlant

    plant = ManipulatorPlant(params=ManipulatorParameters(m_payload=payload))
    t = s["time"]
    q = np.stack([s[f"trajectory.q_d[{j}]"] for j in (1, 2)], axis=1)
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    peak = np.zeros(2)
    for i in np.flatnonzero(_win(t)):
        st = (q[i, 0], q[i, 1], qd[i, 0], qd[i, 1])
        a0 = np.array(plant.derivative(st, 0.0, 0.0)[2:])
        B = np.column_stack([np.array(plant.derivative(st, *e)[2:]) - a0 for e in ((1.0, 0.0), (0.0, 1.0))])
        peak = np.maximum(peak, np.abs(np.linalg.solve(B, qdd[i] - a0)))
    return peak


def _figures(out, sig, scans):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    fig, ax = plt.subplots(figsize=(9, 3.4))
    for label in ("adrc", "pid"):
        s = sig[label]
        w = _win(s["time"])
        ax.plot(s["time"][w], _cpe_mm(s["plant.x"][w], s["plant.y"][w], s["trajectory.side"][w]),
                linewidth=0.8, label=label.upper())
    t = sig["adrc"]["time"]
    corner = corner_mask(t, SECTION, BLEND) & _win(t)
    ax.fill_between(t, 0, 1, where=corner, transform=ax.get_xaxis_transform(), color="0.85", label="corner blends")
    ax.axhline(10.0, color="r", linestyle=":", linewidth=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("CPE [mm]")
    ax.legend(fontsize=8)
    ax.set_title("E1: CPE over cycles 2-3, corner blends shaded (red: the paper's 10 mm)", fontsize=9)
    fig.tight_layout()
    names.append("cpe_segments.png")
    fig.savefig(out / names[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
    for ax, (title, xs, key) in zip(axes, (("omega_o scale (x (12.5, 9) rad/s)", OMEGA_FACTORS, "omega_o x {:g}"),
                                           ("kd (both joints)", KD_VALUES, "kd = {:g}"))):
        ax.plot(xs, [scans[f"adrc, {key.format(x)}"] for x in xs], "o-", label="ADRC CPE_RMS")
        ax.axhline(scans["pid"], color="C1", linestyle="--", label="PID (paper's gains)")
        ax.set_xscale("log")
        ax.set_xlabel(title)
        ax.grid(True, linewidth=0.3)
    axes[0].set_ylabel("CPE_RMS [mm]")
    axes[0].legend(fontsize=8)
    fig.suptitle("E1 ADRC: CPE_RMS against the observer bandwidth and kd (kp = 150, b_hat = 2)", fontsize=9)
    fig.tight_layout()
    names.append("omega_kd.png")
    fig.savefig(out / names[-1], dpi=110)
    plt.close(fig)

    s = sig["adrc"]
    t = s["time"]
    sel = (t >= 6.0) & (t <= 12.0)
    fig, axes = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True)
    for j, ax in zip((1, 2), axes):
        f = np.gradient(np.gradient(s[f"plant.q_true[{j}]"], t), t) - 2.0 * s[f"joint{j}.u"]
        ax.plot(t[sel], f[sel], linewidth=0.7, label=f"f_{j} = q''_{j} - b_hat u_{j}")
        ax.plot(t[sel], s[f"joint{j}.f_hat"][sel], linewidth=0.9, label=f"f_hat_{j} (ESO)")
        ax.set_ylabel(f"joint {j} [rad/s^2]")
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("E1 ADRC, cycle 2: the ESO's estimate against the total disturbance it estimates", fontsize=9)
    fig.tight_layout()
    names.append("eso_lag.png")
    fig.savefig(out / names[-1], dpi=110)
    plt.close(fig)
    return names


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r) + " |")
    return lines + [""]


def _summary(bd, lag, cpe, results, volts):
    a, p = bd["adrc"], bd["pid"]
    u1m = results["adrc, motor angles"][1]["u1_saturated_fraction"]
    best_w = min(OMEGA_FACTORS, key=lambda f: cpe[f"adrc, omega_o x {f:g}"])
    best_kd = min(KD_VALUES, key=lambda k: cpe[f"adrc, kd = {k:g}"])
    return [
        "## What the re-runs show", "",
        f"1. **The corners.** On the straight parts of the sides the two are close (CPE RMS "
        f"{a['straights rms']:.2f} mm ADRC, {p['straights rms']:.2f} mm PID); in the corner blends "
        f"(a third of the time) the ADRC's CPE RMS is {a['corners rms']:.2f} mm against "
        f"{p['corners rms']:.2f} mm, and the corners hold {100 * a[SHARE]:.0f} % "
        f"of the ADRC's sum of CPE^2 ({100 * p[SHARE]:.0f} % of the PID's).",
        f"2. **Joint 2.** With only joint 2 off its reference, the ADRC gives {a['joint 2 alone rms']:.2f} mm "
        f"and the PID {p['joint 2 alone rms']:.2f} mm; joint 1 alone {a['joint 1 alone rms']:.2f} against "
        f"{p['joint 1 alone rms']:.2f} mm. The PID's kp = 150 V/rad acts on joint gains b = (6.85, 31.7) "
        "rad/s^2/V, a stiff loop (about 32 and 69 rad/s); the ADRC's loop is the PD s^2 + 4 s + 150 "
        "(12.2 rad/s, damping 0.16) on the compensated plant, and its observers (12.5 and 9 rad/s) "
        f"are no faster: the estimate f_hat lags the total disturbance it estimates by "
        f"{lag['adrc']['f_hat lag j1 [ms]']:.0f} ms (joint 1) and {lag['adrc']['f_hat lag j2 [ms]']:.0f} ms "
        f"(joint 2), and its RMS error is {lag['adrc']['f_hat rms error / rms f j1']:.2f} and "
        f"{lag['adrc']['f_hat rms error / rms f j2']:.2f} times the RMS of that disturbance.",
        f"3. **omega_o and kd do not change the ranking.** omega_o x 0.5-8 gives "
        f"{min(cpe[f'adrc, omega_o x {f:g}'] for f in OMEGA_FACTORS):.2f}-"
        f"{max(cpe[f'adrc, omega_o x {f:g}'] for f in OMEGA_FACTORS):.2f} mm (best x {best_w:g}), "
        f"kd = 2-24 gives {min(cpe[f'adrc, kd = {k:g}'] for k in KD_VALUES):.2f}-"
        f"{max(cpe[f'adrc, kd = {k:g}'] for k in KD_VALUES):.2f} mm (best kd = {best_kd:g}); the PID "
        f"has {cpe['pid']:.2f} mm.",
        f"4. **Not the gain mismatch.** With b_hat equal to the true b the ADRC gives "
        f"{cpe['adrc, b_hat = true b']:.1f} mm; with 4x and 8x rotor inertia (b nearer b_hat) "
        f"{cpe['adrc, 4x rotor inertia']:.2f} and {cpe['adrc, 8x rotor inertia']:.2f} mm. The ADRC "
        "with the paper's gains works because b >> b_hat: u = (u_bar - f_hat)/b_hat multiplies the "
        "PD by b/b_hat.",
        f"5. **Motor angles** (the paper's choice, same gains): PID {cpe['pid, motor angles']:.2f} mm, "
        f"ADRC {cpe['adrc, motor angles']:.2f} mm with u_1 at the limit {100 * u1m:.0f} % of the time: "
        "there the gain the ADRC faces is b/eta, 36 and 20.25 times the joint's, against the same "
        "b_hat = 2.",
        f"6. **Drive reserve (E2).** Following the E2 reference exactly needs {volts['E2'][0]:.1f} V "
        f"(joint 1) and {volts['E2'][1]:.1f} V (joint 2) of 12 V; in E1 {volts['E1'][0]:.1f} and "
        f"{volts['E1'][1]:.1f} V. The sweep `scenarios/sweeps/manipulator_drive_margin.toml` shows "
        "the PID's E2 breakdown when the margin shrinks.", ""]


def write_study(out, results, fmu_dir):
    sig = {k: v[0] for k, v in results.items()}
    cpe = {k: v[1]["cpe_rms_mm"] for k, v in results.items()}
    bd = {k: breakdown(sig[k]) for k in ("adrc", "pid")}
    lag = {k: eso_lag(sig[k]) for k in ("adrc", "pid")}
    names = _figures(out, sig, cpe)
    volts = {"E1": exact_voltages(sig["pid"], 0.0), "E2": exact_voltages(results["e2 pid"][0], 0.2)}
    lines = ["# Paper B, E1: why the ADRC does not beat the PID on this plant", "",
             "Written by `benchmarks/manipulator_cause_study.py` from its own re-runs (joint angles "
             "controlled, as in the claims; the paper's gains; the plant of "
             "`plants_fmu/models/manipulator.py`). All numbers over cycles 2-3 (6-18 s).", "",
             *_summary(bd, lag, cpe, results, volts), "## CPE by joint and by segment", ""]
    keys = list(bd["adrc"])
    lines += _table(["quantity", "ADRC", "PID"], [(k, bd["adrc"][k], bd["pid"][k]) for k in keys])
    lines += [f"![CPE by segment]({names[0]})", "",
              "## The ESO's lag against the PD", "",
              "The PID's stiffness is kp*b: with kp = 150 V/rad and the joint gains b = (6.85, 31.7) "
              "rad/s^2/V its joint loops have natural frequencies sqrt(kp b) of about 32 and 69 rad/s. "
              "The ADRC's loop is the PD on the compensated plant, s^2 + kd s + kp = s^2 + 4 s + 150: "
              "12.2 rad/s, damping 0.16, with no acceleration feed-forward; its observers (12.5 and "
              "9 rad/s) are no faster than that loop.", ""]
    lk = sorted(set(lag["adrc"]) | set(lag["pid"]))
    lines += _table(["quantity", "ADRC", "PID"], [(k, lag["adrc"].get(k, "-"), lag["pid"].get(k, "-")) for k in lk])
    lines += [f"![ESO lag]({names[2]})", "", "## omega_o and kd", ""]
    lines += _table(["run", "CPE_RMS [mm]"], [(k, cpe[k]) for k in cpe if "omega_o" in k or "kd =" in k])
    lines += [f"![omega_o and kd]({names[1]})", "", "## Plant variants (the review's) and b_hat", ""]
    rows = []
    for v in ("", ", no friction", ", 3x friction", ", 4x rotor inertia", ", 8x rotor inertia"):
        rows.append((v.lstrip(", ") or "as shipped", cpe[f"adrc{v}"], cpe[f"pid{v}"],
                     "ADRC" if cpe[f"adrc{v}"] < cpe[f"pid{v}"] else "PID"))
    rows.append(("b_hat = true b (ADRC only)", cpe["adrc, b_hat = true b"], cpe["pid"], "-"))
    rows.append(("motor angles controlled (the paper's choice)", cpe["adrc, motor angles"], cpe["pid, motor angles"],
                 "ADRC" if cpe["adrc, motor angles"] < cpe["pid, motor angles"] else "PID"))
    lines += _table(["plant", "ADRC CPE_RMS [mm]", "PID CPE_RMS [mm]", "better"], rows)
    lines += ["## Drive reserve", "",
              "Peak voltage that follows the reference trajectory exactly (the plant model's "
              "right-hand side solved for u along q_d, 6-18 s), of the 12 V limit:", ""]
    lines += _table(["experiment", "joint 1 [V]", "joint 2 [V]"], [(k, float(v[0]), float(v[1])) for k, v in volts.items()])
    (out / "manipulator_cause_study.md").write_text("\n".join(lines) + "\n")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "cause_study")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--fmu-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = {**variants(), "e2 pid": ("e2_pid", {})}
    with ProcessPoolExecutor(args.workers) as pool:
        results = {label: (sig, met) for label, sig, met in
                   pool.map(_run, [(k, v, args.fmu_dir) for k, v in jobs.items()])}
    print("\n".join(write_study(args.out, results, args.fmu_dir)))


if __name__ == "__main__":
    main()
