"""Paper B (2-DOF manipulator PM2R, ADRC against PID): the ``manipulator.*`` claims and the
manipulator part of the report.

Every CPE is measured on the true end-effector position of the plant against the side of
the designed point of the same sample (the paper's same-side rule, see
:mod:`cosim.metrics_manipulator`), over cycles 2-3 (6-18 s): the first cycle holds the
approach from the rest point (0, -0.43) m, 0.25 m from the path, which the paper also
leaves out ("neglecting the transitional state"). The plant parameters were fixed before
any controller run (plants_fmu/models/manipulator.py); the controllers use the paper's
gains (Tables 2 and 3).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..claims import Claim, metric
from ._manipulator_metrics import curvature_projection_error, polar_errors, rectangle_sides

_E1P, _E1A, _E2P, _E2A = ("manipulator/e1_pid", "manipulator/e1_adrc",
                          "manipulator/e2_pid", "manipulator/e2_adrc")

_WINDOW = "over 6-18 s (cycles 2-3; the first cycle holds the approach from the rest point)"
_GAINS = ("the true joint input gains of the plant at q = (0, 0) are b = (6.9, 32) rad/s^2/V "
          "in E1 and (6.6, 16) in E2 (plants_fmu/models/manipulator.py: no plausible drive "
          "that can hold the E2 payload gives b_2 near 2), against the paper's b_hat = 2")


def _claim_value(ctx, cid):
    return ctx.claims.get(cid)


CLAIMS = [
    Claim("manipulator.E1.cpe_rms_mm.pid", 4.86, "mm", f"{_E1P}.toml", metric(_E1P, "cpe_rms_mm"),
          lambda v, _: v is not None and v < 10.0, "< 10",
          f"CPE_RMS of the PID run, {_WINDOW}, true end-effector position against the designed "
          "rectangle side of the same sample."),
    Claim("manipulator.E1.cpe_rms_mm.adrc", 3.55, "mm", f"{_E1A}.toml", metric(_E1A, "cpe_rms_mm"),
          lambda v, ctx: v is not None and _claim_value(ctx, "manipulator.E1.cpe_rms_mm.pid") is not None
          and v < ctx.claims["manipulator.E1.cpe_rms_mm.pid"],
          "< manipulator.E1.cpe_rms_mm.pid",
          f"CPE_RMS of the ADRC run (backward-Euler LESO, PD on the measured angle), {_WINDOW}.",
          why_not=(f"on this plant the PID tracks better in E1: {_GAINS}. The PID's stiffness "
                   "kp*b (kp = 150 V/rad) gives joint loops of about 32 and 69 rad/s, while the "
                   "ADRC's closed loop is set by its PD on the compensated double integrator, "
                   "s^2 + 4 s + 150 (12 rad/s, damping 0.16, no acceleration feed-forward), "
                   "and its 9-12.5 rad/s observer is not faster than that loop: the ADRC lags "
                   "most in the LSPB blends at the corners.")),
    Claim("manipulator.E2.cpe_rms_mm.pid", 47.12, "mm", f"{_E2P}.toml", metric(_E2P, "cpe_rms_mm"),
          lambda v, ctx: v is not None and _claim_value(ctx, "manipulator.E1.cpe_rms_mm.pid") is not None
          and v > 2.0 * ctx.claims["manipulator.E1.cpe_rms_mm.pid"],
          "> 2 x manipulator.E1.cpe_rms_mm.pid",
          f"CPE_RMS of the PID run with the 0.2 kg payload, no retuning, {_WINDOW}.",
          why_not=("the payload raises the joint-2 inertia about the elbow 3.8-fold and its "
                   "gravity torque 5-fold; the PID's error grows, but on this plant by less "
                   "than a factor 2.")),
    Claim("manipulator.E2.cpe_rms_mm.adrc", 9.06, "mm", f"{_E2A}.toml", metric(_E2A, "cpe_rms_mm"),
          lambda v, ctx: v is not None and _claim_value(ctx, "manipulator.E2.cpe_rms_mm.pid") is not None
          and v < 0.5 * ctx.claims["manipulator.E2.cpe_rms_mm.pid"],
          "< 0.5 x manipulator.E2.cpe_rms_mm.pid",
          f"CPE_RMS of the ADRC run with the 0.2 kg payload, no retuning, {_WINDOW}.",
          why_not=("the direction of the paper's result holds (the payload worsens the ADRC "
                   "much less than the PID, and in E2 the ADRC is the more accurate), but not "
                   "its size: the PID on this plant does not break down (its joint-2 voltage "
                   "saturates in the approach only, not 'most of the time'), because the "
                   f"joint-2 drive, sized for 1.5 x the E2 torque, has reserve; {_GAINS}.")),
    Claim("manipulator.E2.pid_u2_saturated_fraction", None, "1", f"{_E2P}.toml",
          metric(_E2P, "u2_saturated_fraction"), lambda v, _: v is not None, "measured",
          "fraction of the 1.1 ms samples of the whole 18 s run with abs(u_2) >= 12 V - 1e-6 V "
          "(PID joint 2, E2); the paper saw it saturated most of the time, here it saturates "
          "only briefly, when the reference leaves the singular start (metric "
          "u2_saturated_fraction_after_6s gives the fraction after the first cycle)."),
    Claim("manipulator.E2.adrc_phase_error_rad", [-0.2, 0.11], "rad", f"{_E2A}.toml",
          metric(_E2A, "e_phi_range_rad"), lambda v, _: v is not None, "measured",
          "[min, max] of e_phi = phi_d - phi about (0.25, 0) m (continuous atan2), ADRC with "
          "the payload, after the first cycle (6-18 s)."),
]


_TITLES = {
    _E1P: "E1 (no payload), PID (Table 2)",
    _E1A: "E1 (no payload), ADRC (Table 3)",
    _E2P: "E2 (0.2 kg payload), PID, no retuning",
    _E2A: "E2 (0.2 kg payload), ADRC, no retuning",
}
_RECT = ((0.25, 0.0), (0.15, 0.5))
_FIGS = {"e1": ("6", "7", "8", "9", "10"), "e2": ("11", "12", "13", "14", "15")}


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _series(res):
    s = res.signals
    centre, size = _RECT
    cpe = curvature_projection_error(s["plant.x"], s["plant.y"], s["trajectory.side"], centre, size)
    e_rho, e_phi = polar_errors(s["plant.x"], s["plant.y"], s["trajectory.x_d"], s["trajectory.y_d"], centre)
    return {"t": s["time"], "x": s["plant.x"], "y": s["plant.y"], "xd": s["trajectory.x_d"],
            "yd": s["trajectory.y_d"], "cpe_mm": 1e3 * cpe, "e_rho": e_rho, "e_phi": e_phi,
            "u1": s["joint1.u"], "u2": s["joint2.u"]}


def _late(t, since):
    """Samples from ``since`` on (all samples of a run shorter than that)."""
    return t >= since if t[-1] > since else np.ones(t.shape, dtype=bool)


def _experiment_figures(out_dir, exp, runs):
    """The paper's Figs. 6-10 (E1) or 11-15 (E2) for the runs ``[(label, series), ...]``."""
    plt = _mpl()
    n = _FIGS[exp]
    names = []
    sides = rectangle_sides(*_RECT)

    fig, ax = plt.subplots(figsize=(5.2, 6.4))
    for k, (x0, y0, x1, y1) in sides.items():
        ax.plot([x0, x1], [y0, y1], "k-", linewidth=1.6, label="designed path" if k == 1 else None)
    for label, s in runs:
        ax.plot(s["x"], s["y"], linewidth=0.9, label=label)
    ax.plot([0.0], [-0.43], "ko", markersize=4)
    ax.annotate("start (0, -0.43)", (0.0, -0.43), textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"{exp.upper()}: designed and achieved end-effector paths (paper Fig. {n[0]})", fontsize=9)
    fig.tight_layout()
    names.append(f"manipulator_{exp}_xy.png")
    fig.savefig(Path(out_dir) / names[-1], dpi=110)
    plt.close(fig)

    for key, fno, ylabel, title in (
            ("cpe_mm", n[1], "CPE [mm]", "curvature projection error"),
            ("e_rho", n[2], "e_rho [m]", "modulus error e_rho = rho_d - rho"),
            ("e_phi", n[3], "e_phi [rad]", "phase error e_phi = phi_d - phi")):
        fig, ax = plt.subplots(figsize=(8, 3.2))
        for label, s in runs:
            ax.plot(s["t"], s[key], linewidth=0.8, label=label)
        for m in (6.0, 12.0):
            ax.axvline(m, color="k", linestyle="--", linewidth=0.6)
        if key == "cpe_mm":
            ax.set_ylim(0.0, max(10.0, 1.1 * max(float(np.max(s[key][_late(s["t"], 6.0)])) for _, s in runs)))
            ax.axhline(10.0, color="r", linestyle=":", linewidth=0.8)
        else:
            sel = [s[key][_late(s["t"], 1.5)] for _, s in runs]
            lo, hi = min(float(np.min(v)) for v in sel), max(float(np.max(v)) for v in sel)
            pad = 0.1 * (hi - lo) + 1e-6
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{exp.upper()}: {title} (paper Fig. {fno}; the first 1.5 s, the approach, "
                     "is off the scale)" if key != "cpe_mm" else
                     f"{exp.upper()}: {title} (paper Fig. {fno}; approach off the scale, red: 10 mm)",
                     fontsize=9)
        fig.tight_layout()
        names.append(f"manipulator_{exp}_{key}.png")
        fig.savefig(Path(out_dir) / names[-1], dpi=110)
        plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.0), sharex=True)
    for j, ax in enumerate(axes, 1):
        for label, s in runs:
            ax.plot(s["t"], s[f"u{j}"], linewidth=0.6, label=label)
        ax.set_ylabel(f"u_{j} [V]")
        ax.set_ylim(-13.0, 13.0)
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{exp.upper()}: motor voltages, limit +-12 V (paper Fig. {n[4]})", fontsize=9)
    fig.tight_layout()
    names.append(f"manipulator_{exp}_voltages.png")
    fig.savefig(Path(out_dir) / names[-1], dpi=110)
    plt.close(fig)
    return names


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def _plant_lines(results):
    """The plant parameter table (from the plant FMU's modelDescription: cosim knows FMUs only
    as files) and the true input gains the plant reports, against the paper's b_hat = 2."""
    from fmpy import read_model_description

    lines = []
    e1, e2 = results.get("manipulator/e1_adrc"), results.get("manipulator/e2_adrc")
    res = e1 or e2
    if res is None:
        return lines
    md = read_model_description(str(res.scenario.component("plant").fmu_path), validate=False)
    lines += ["### Plant parameters (fixed before any controller run)", "",
              "| parameter | value | unit | source and reason |", "|---|---|---|---|"]
    for v in md.modelVariables:
        if v.causality == "parameter":
            lines.append(f"| `{v.name}` | {v.start} | {v.unit or ''} | "
                         f"{' '.join((v.description or '').split()).replace('|', chr(92) + '|')} |")
    gains = {k: [r.signals[f"plant.b0_true[{j}]"][0] for j in (1, 2)] for k, r in (("E1", e1), ("E2", e2))
             if r is not None and "plant.b0_true[1]" in r.signals.dtype.names}
    if gains:
        lines += ["", "True input gain b_j = [M^-1]_jj k_I/(R eta) at q = (0, 0), as the plant FMU reports "
                  "it, against the paper's b_hat = 2 (rad/s^2 per V):", "",
                  "| joint | " + " | ".join(gains) + " |", "|---|" + "---|" * len(gains)]
        for j in (0, 1):
            lines.append(f"| {j + 1} | " + " | ".join(f"{g[j]:.3g}" for g in gains.values()) + " |")
        lines.append("")
    return lines


def report_section(out_dir, results, metrics):
    """Markdown lines of the manipulator part of the report: figures, metrics, plant table."""
    out_dir = Path(out_dir)
    lines = []
    if not any(k.startswith("manipulator/") for k in results):
        return lines
    lines += ["## Paper B: 2-DOF manipulator, decentralized ADRC against PID", ""]
    for exp in ("e1", "e2"):
        runs = [(lab, _series(results[k])) for lab, k in (("ADRC", f"manipulator/{exp}_adrc"),
                                                           ("PID", f"manipulator/{exp}_pid"))
                if k in results]
        if not runs:
            continue
        names = _experiment_figures(out_dir, exp, runs)
        lines += [f"### {exp.upper()}: {'no payload' if exp == 'e1' else '0.2 kg payload at the end effector'}", ""]
        lines += [f"![{n}]({n})" for n in names] + [""]
    for key, res in results.items():
        if not key.startswith("manipulator/"):
            continue
        lines += [f"#### {_TITLES.get(key, key)}", "",
                  f"Scenario `{res.scenario.path.name}`, {res.steps_done} steps, coupling "
                  f"{res.coupling}, {res.wall_time:.2f} s wall.", ""]
        if metrics.get(key):
            lines += ["| metric | value |", "|---|---|"]
            for k, v in metrics[key].items():
                lines.append(f"| {k} | {_fmt(v)} |")
            lines.append("")
    lines += _plant_lines(results)
    return lines
