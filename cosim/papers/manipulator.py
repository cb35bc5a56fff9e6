"""Paper B (2-DOF manipulator PM2R, decentralized ADRC against PID): the ``manipulator.*``
claims, the measured rows and the manipulator part of the report.

Every CPE is measured on the true end-effector position of the plant against the side of
the designed point of the same sample (the paper's same-side rule, see
:mod:`cosim.papers._manipulator_metrics`), over cycles 2-3 (6-18 s): the first cycle holds
the approach from the rest point (0, -0.43) m, 0.25 m from the path, which the paper also
leaves out ("neglecting the transitional state"). The plant parameters were fixed before
any controller run (plants_fmu/models/manipulator.py); the controllers use the paper's
gains (Tables 2 and 3).

Controlled angle: the claims run on scenarios that control the **joint** angles q_j
(``scenarios/manipulator/e?_*.toml``); the paper controls the **motor-shaft** angles
q_m,j = q_j/eta_j (sec. 3.2, eq. 14, eq. 21), which ``e?_*_motor.toml`` do with the same
gains. Both are run; the motor-angle results are measured rows and a report table.

Cause of the E1 ranking: ``benchmarks/manipulator_cause_study.py`` (re-runs, figures,
``benchmarks/cause_study/manipulator_cause_study.md``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..claims import Claim, Measured, metric
from ._manipulator_metrics import curvature_projection_error, polar_errors, rectangle_sides
from ._sections import fmt, run_lines

_E1P, _E1A, _E2P, _E2A = ("manipulator/e1_pid", "manipulator/e1_adrc",
                          "manipulator/e2_pid", "manipulator/e2_adrc")
_MOTOR = {k: f"{k}_motor" for k in (_E1P, _E1A, _E2P, _E2A)}

_WINDOW = "over 6-18 s (cycles 2-3; the first cycle holds the approach from the rest point)"
_JOINT = "joint angles controlled (the paper: motor angles, see the motor-angle table)"
_RESERVE = ("following the E2 reference exactly needs a peak of 10.9 V (joint 1) and 10.5 V "
            "(joint 2) of the 12 V (cause study: the plant model solved for u along q_d), since "
            "the drives were sized, before any run, for 1.5 x the peak E2 joint torque; the PID's "
            "joint-2 voltage meets the limit only in the first cycle (none of the samples after "
            "6 s). With a drive margin of 1.15 instead of 1.5 the PID's E2 CPE_RMS is 37.6 mm and "
            "its max CPE 143 mm, the ADRC's 14.1 mm (sweep "
            "scenarios/sweeps/manipulator_drive_margin.toml)")


def _value(ctx, cid):
    return ctx.claims.get(cid)


def _lt(limit):
    return lambda v, _: v is not None and v < limit


def _le(limit):
    return lambda v, _: v is not None and v <= limit


def _gt(limit):
    return lambda v, _: v is not None and v > limit


def _ratio(num, den):
    """``measure``: metric ``num`` over metric ``den`` (``(scenario, name)`` pairs)."""
    def measure(ms):
        a, b = ms[num[0]][num[1]], ms[den[0]][den[1]]
        return None if a is None or not b else a / b
    return measure


def _max_abs(scenario, name):
    """``measure``: max |.| of a ``[min, max]`` range metric."""
    def measure(ms):
        v = ms[scenario][name]
        return None if v is None else max(abs(v[0]), abs(v[1]))
    return measure


def _last_of_range(scenario, name):
    def measure(ms):
        v = ms[scenario][name]
        return None if v is None else v[1]
    return measure


def _within_factor(target, factor):
    """Rule: ``target / factor <= v <= target * factor``."""
    return lambda v, _: v is not None and target / factor <= v <= target * factor


def _inside(lo, hi):
    return lambda v, _: v is not None and lo <= v[0] and v[1] <= hi


_TUNNEL = ("both controllers guaranteed that CPE was within ± 10 mm tunnel for each sample of "
           "the experiment")
_MODULUS_E1 = ("Neglecting the transitional state, both: ADRC and PID do not exceed ±1×10^-2 m "
               "deviation from the designed trajectory. The modulus error, shown on Fig. 8, "
               "confirm this characteristic.")

CLAIMS = [
    Claim(id="manipulator.E1.cpe_max_mm.pid", statement=_TUNNEL, source="Sec. 7.1, Fig. 7",
          paper=10.0, unit="mm", scenario=f"{_E1P}.toml", measure=metric(_E1P, "cpe_max_mm"),
          holds=_le(10.0), rule="<= 10 mm",
          method=f"max CPE of the PID run, {_WINDOW}; {_JOINT}.",
          why_not=("the PID's CPE exceeds 10 mm only in the blends at the corners of the "
                   "rectangle, where the reference turns through 90 degrees in T/24 = 0.25 s "
                   "(see the cause study's per-segment breakdown).")),
    Claim(id="manipulator.E1.cpe_max_mm.adrc", statement=_TUNNEL, source="Sec. 7.1, Fig. 7",
          paper=10.0, unit="mm", scenario=f"{_E1A}.toml", measure=metric(_E1A, "cpe_max_mm"),
          holds=_le(10.0), rule="<= 10 mm",
          method=f"max CPE of the ADRC run, {_WINDOW}; {_JOINT}.",
          why_not=("the ADRC's CPE reaches 23.1 mm in the corner blends and 16.2 mm on the "
                   "straight parts (cause study, per-segment breakdown); its loop, the PD "
                   "s^2 + 4 s + 150 on the compensated plant (12 rad/s, damping 0.16, no "
                   "acceleration feed-forward), is slower than the PID's, and omega_o x 0.5-8 or "
                   "kd = 2-24 leave its CPE_RMS at 6.3-9.7 mm.")),
    Claim(id="manipulator.E1.cpe_rms_mm.pid", statement="For the PID it is equal 4.86 mm",
          source="Sec. 7.1", paper=4.86, unit="mm", scenario=f"{_E1P}.toml",
          measure=metric(_E1P, "cpe_rms_mm"), holds=_lt(10.0), rule="< 10 mm (inside the paper's tunnel)",
          method=f"CPE_RMS of the PID run, {_WINDOW}, true end-effector position against the "
                 f"designed rectangle side of the same sample; {_JOINT}."),
    Claim(id="manipulator.E1.cpe_rms_mm.adrc",
          statement="ADRC seems to be more efficient, what is proven by the CPE_RMS values. "
                    "For the PID it is equal 4.86 mm and for ADRC it is 3.55 mm.",
          source="Sec. 7.1", paper=3.55, unit="mm", scenario=f"{_E1A}.toml",
          measure=metric(_E1A, "cpe_rms_mm"),
          holds=lambda v, ctx: v is not None and _value(ctx, "manipulator.E1.cpe_rms_mm.pid") is not None
          and v < ctx.claims["manipulator.E1.cpe_rms_mm.pid"],
          rule="< manipulator.E1.cpe_rms_mm.pid",
          method=f"CPE_RMS of the ADRC run (backward-Euler LESO, PD on the measured angle), {_WINDOW}; {_JOINT}.",
          why_not=("the PID's stiffness kp*b (kp = 150 V/rad on joint gains b of 7 and 32 "
                   "rad/s^2/V) gives joint loops of about 32 and 69 rad/s, while the ADRC's "
                   "loop is the PD s^2 + 4 s + 150 (12 rad/s, damping 0.16) on the compensated "
                   "plant; the ranking fails without friction, with triple friction and with "
                   "4-8x rotor inertia, and on the motor angles the PID's lead is larger still "
                   "(cause study: benchmarks/cause_study/manipulator_cause_study.md).")),
    Claim(id="manipulator.E1.e_rho_max_m.pid", statement=_MODULUS_E1, source="Sec. 7.1, Fig. 8",
          paper=0.01, unit="m", scenario=f"{_E1P}.toml", measure=_max_abs(_E1P, "e_rho_range_m"),
          holds=_le(0.01), rule="max |e_rho| <= 0.01 m",
          method=f"max |e_rho| (e_rho = rho_d - rho about (0.25, 0) m), PID, {_WINDOW}.",
          why_not=("max |e_rho| is 11.9 mm, as large on the straight parts as in the corner "
                   "blends (re-run); no single cause isolated.")),
    Claim(id="manipulator.E1.e_rho_max_m.adrc", statement=_MODULUS_E1, source="Sec. 7.1, Fig. 8",
          paper=0.01, unit="m", scenario=f"{_E1A}.toml", measure=_max_abs(_E1A, "e_rho_range_m"),
          holds=_le(0.01), rule="max |e_rho| <= 0.01 m",
          method=f"max |e_rho|, ADRC, {_WINDOW}.",
          why_not=("max |e_rho| is 18.2 mm on the straight parts (15.4 mm in the corner blends, "
                   "re-run); the ADRC's slower loop (see manipulator.E1.cpe_rms_mm.adrc).")),
    Claim(id="manipulator.E1.energy_ratio_adrc_pid",
          statement="control methods were first tuned and tested to give similar results in terms "
                    "of tracking quality and energy efficiency (experiment E1)",
          source="Sec. 8; Sec. 6 (E1)", paper="similar energy", unit="1",
          scenario=f"{_E1A}.toml", measure=_ratio((_E1A, "control_energy_v2s"), (_E1P, "control_energy_v2s")),
          holds=lambda v, _: v is not None and 2.0 / 3.0 <= v <= 1.5, rule="in [2/3, 1.5]",
          method="int(u_1^2 + u_2^2) dt of the ADRC run over that of the PID run, 6-18 s (both "
                 "with the paper's gains); 'similar' read as within a factor 1.5."),
    Claim(id="manipulator.fig4.reference_gap_mm",
          statement="Two different trajectories must be distinguished: the designed trajectory "
                    "[...] and the reference trajectory (i.e. the result of inverse kinematics "
                    "process). Comparison between the designed trajectory and the reference "
                    "trajectory is presented on Fig. 4.",
          source="Sec. 5, Fig. 4a", paper="the reference leaves the rest point and joins the designed path",
          unit="mm", scenario=f"{_E1A}.toml", measure=metric(_E1A, "reference_gap_max_mm"),
          holds=lambda v, ctx: v is not None and v < 1.0
          and ctx.metrics[_E1A]["reference_gap_max_mm_first_section"] > 100.0,
          rule="max gap < 1 mm over 6-18 s, and > 100 mm in the first section",
          method="distance between the direct kinematics of the IK's q_d (the reference "
                 "trajectory) and the designed point of the same sample; the figure "
                 "manipulator_fig4_reference.png draws both."),
    Claim(id="manipulator.E2.cpe_rms_mm.pid", statement="For the PID it is equal to 47.12 mm",
          source="Sec. 7.2, Fig. 12", paper=47.12, unit="mm", scenario=f"{_E2P}.toml",
          measure=metric(_E2P, "cpe_rms_mm"), holds=_within_factor(47.12, 1.5),
          rule="within a factor 1.5 of 47.12 mm (31.4-70.7 mm)",
          method=(f"CPE_RMS of the PID run with the 0.2 kg payload, no retuning, {_WINDOW}. "
                  "A factor 1.5, as for 'similar' energy: the plant parameters the paper omits "
                  "were fixed independently, so its exact value is not expected, but the band "
                  "excludes a PID that merely degrades (the E1 value, 4.86 mm, is 10x below it)."),
          why_not=("the payload raises the joint-2 inertia about the elbow 3.8-fold and its "
                   "gravity torque 5-fold and the PID's error grows, but to about a quarter of "
                   f"the paper's 47.12 mm: {_RESERVE}.")),
    Claim(id="manipulator.E2.cpe_max_mm.pid",
          statement="CPE for PID controller, which maximum value reached more than 80 mm",
          source="Sec. 7.2, Fig. 12", paper=80.0, unit="mm", scenario=f"{_E2P}.toml",
          measure=metric(_E2P, "cpe_max_mm"), holds=_gt(80.0), rule="> 80 mm",
          method=f"max CPE of the PID run with the payload, {_WINDOW}.",
          why_not=f"the PID does not break down on this plant: {_RESERVE}."),
    Claim(id="manipulator.E2.cpe_max_ratio.pid",
          statement="(the value increased eight times in relation to E1)", source="Sec. 7.2, Fig. 12",
          paper=8.0, unit="1", scenario=f"{_E2P}.toml",
          measure=_ratio((_E2P, "cpe_max_mm"), (_E1P, "cpe_max_mm")),
          holds=lambda v, _: v is not None and 4.0 <= v <= 12.0, rule="in [4, 12] (8 within 50 %)",
          method="max CPE of the E2 PID run over that of the E1 PID run, both over 6-18 s.",
          why_not=f"the PID's error only doubles with the payload: {_RESERVE}."),
    Claim(id="manipulator.E2.cpe_max_ratio.adrc",
          statement="ADRC managed to keep the shape of the path sufficiently, as the maximum "
                    "absolute value of CPE increased only two times with the reference to E1",
          source="Sec. 7.2, Fig. 12", paper=2.0, unit="1", scenario=f"{_E2A}.toml",
          measure=_ratio((_E2A, "cpe_max_mm"), (_E1A, "cpe_max_mm")),
          holds=lambda v, _: v is not None and 1.0 <= v <= 3.0, rule="in [1, 3] (2 within 50 %)",
          method="max CPE of the E2 ADRC run over that of the E1 ADRC run, both over 6-18 s."),
    Claim(id="manipulator.E2.cpe_rms_mm.adrc", statement="and for ADRC it is 9.06 mm",
          source="Sec. 7.2, Fig. 12", paper=9.06, unit="mm", scenario=f"{_E2A}.toml",
          measure=metric(_E2A, "cpe_rms_mm"),
          holds=lambda v, ctx: v is not None and _value(ctx, "manipulator.E2.cpe_rms_mm.pid") is not None
          and v < 0.5 * ctx.claims["manipulator.E2.cpe_rms_mm.pid"],
          rule="< 0.5 x manipulator.E2.cpe_rms_mm.pid",
          method=f"CPE_RMS of the ADRC run with the 0.2 kg payload, no retuning, {_WINDOW}.",
          why_not=("the direction of the paper's result holds (the payload worsens the ADRC "
                   "less than the PID, and in E2 the ADRC is the more accurate), but not its "
                   f"size: {_RESERVE}.")),
    Claim(id="manipulator.E2.e_rho_max_m.pid",
          statement="The maximum value of modulus error for PID controller is greater than 1×10^-1 m.",
          source="Sec. 7.2, Fig. 13", paper=0.1, unit="m", scenario=f"{_E2P}.toml",
          measure=_max_abs(_E2P, "e_rho_range_m"), holds=_gt(0.1), rule="max |e_rho| > 0.1 m",
          method=f"max |e_rho|, PID with the payload, {_WINDOW}.",
          why_not=f"the PID does not break down on this plant: {_RESERVE}."),
    Claim(id="manipulator.E2.pid_third_cycle",
          statement="The phase error shows that the PID control system did not perform the whole third cycle.",
          source="Sec. 7.2, Fig. 14", paper="third cycle not completed", unit="rad", scenario=f"{_E2P}.toml",
          measure=_last_of_range(_E2P, "e_phi_end_rad"), holds=_gt(0.1),
          rule="e_phi > 0.1 rad at the end of the third cycle",
          method="largest e_phi = phi_d - phi over the last 0.1 s of the run (17.9-18 s): how far "
                 "behind the designed point the PID ends; 0.1 rad is 1.6 % of a cycle.",
          why_not=f"the PID ends the third cycle with the designed point: {_RESERVE}."),
    Claim(id="manipulator.E2.pid_u2_saturated_fraction",
          statement="This phenomenon, in case of PID results, was setting the control signal at the "
                    "saturation level for most of the experiment time.",
          source="Sec. 7.2, Fig. 15 (joint 2)", paper="most of the time", unit="1", scenario=f"{_E2P}.toml",
          measure=metric(_E2P, "u2_saturated_fraction"), holds=_gt(0.5), rule="> 0.5",
          method="fraction of the 1.1 ms samples of the whole 18 s run with |u_2| >= 12 V - 1e-6 V "
                 "(PID, joint 2, E2).",
          why_not=f"the joint-2 voltage saturates only in the approach from the rest point: {_RESERVE}."),
    Claim(id="manipulator.E2.adrc_phase_error_rad",
          statement="The same graph presents that ADRC phase error is in the range of "
                    "(φmin = -0.2 rad, φmax = 0.11 rad).",
          source="Sec. 7.2, Fig. 14", paper=[-0.2, 0.11], unit="rad", scenario=f"{_E2A}.toml",
          measure=metric(_E2A, "e_phi_range_rad"), holds=_inside(-0.2, 0.11),
          rule="[min, max] inside [-0.2, 0.11]",
          method="[min, max] of e_phi = phi_d - phi about (0.25, 0) m (continuous atan2), ADRC "
                 "with the payload, 6-18 s.",
          why_not=("the ADRC lags by up to 0.119 rad on the straight parts of the sides (0.026 rad "
                   "in the corner blends, re-run), 0.009 rad beyond the paper's upper bound; its "
                   "lower bound, -0.114 rad, is inside.")),
]


def _motor_row(key, name, what, unit):
    exp, ctrl = key.split("/")[1].split("_")
    return Measured(id=f"manipulator.{exp.upper()}.motor_angle.{name}.{ctrl}",
                    what=f"{what}, motor-shaft angles controlled (as in the paper), paper's gains",
                    unit=unit, scenario=f"{_MOTOR[key]}.toml", measure=metric(_MOTOR[key], name),
                    method=f"as for the joint-angle row, on scenarios/{_MOTOR[key]}.toml")


MEASURED = [
    Measured(id="manipulator.E2.pid_u2_saturated_fraction_after_6s",
             what="fraction of samples with PID joint-2 voltage at the 12 V limit after the first cycle",
             unit="1", scenario=f"{_E2P}.toml", measure=metric(_E2P, "u2_saturated_fraction_after_6s"),
             method="|u_2| >= 12 V - 1e-6 V over 6-18 s."),
    Measured(id="manipulator.E1.control_energy_v2s.pid", what="control energy of the PID in E1", unit="V^2 s",
             scenario=f"{_E1P}.toml", measure=metric(_E1P, "control_energy_v2s"),
             method="int(u_1^2 + u_2^2) dt over 6-18 s."),
    Measured(id="manipulator.E1.control_energy_v2s.adrc", what="control energy of the ADRC in E1", unit="V^2 s",
             scenario=f"{_E1A}.toml", measure=metric(_E1A, "control_energy_v2s"),
             method="int(u_1^2 + u_2^2) dt over 6-18 s."),
    *[_motor_row(k, "cpe_rms_mm", "CPE_RMS", "mm") for k in (_E1P, _E1A, _E2P, _E2A)],
    *[_motor_row(k, "u1_saturated_fraction", "fraction of samples with u_1 at the limit", "1")
      for k in (_E1A, _E2A)],
]


_TITLES = {
    _E1P: "E1 (no payload), PID (Table 2)",
    _E1A: "E1 (no payload), ADRC (Table 3)",
    _E2P: "E2 (0.2 kg payload), PID, no retuning",
    _E2A: "E2 (0.2 kg payload), ADRC, no retuning",
    **{_MOTOR[k]: f"{t}, motor-shaft angles controlled" for k, t in (
        (_E1P, "E1, PID"), (_E1A, "E1, ADRC"), (_E2P, "E2, PID"), (_E2A, "E2, ADRC"))},
}
_CAUSE_STUDY = "benchmarks/cause_study/manipulator_cause_study.md"
_RECT = ((0.25, 0.0), (0.15, 0.5))
_FIGS = {"e1": ("6", "7", "8", "9", "10"), "e2": ("11", "12", "13", "14", "15")}


def _mpl():
    from .. import plots

    return plots._mpl()  # Agg, whatever $MPLBACKEND says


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

    fig, axes = plt.subplots(2 * len(runs), 1, figsize=(8, 1.9 * 2 * len(runs) + 0.6), sharex=True)
    for ax, (j, (k, (label, s))) in zip(axes, ((j, r) for j in (1, 2) for r in enumerate(runs))):
        ax.plot(s["t"], s[f"u{j}"], linewidth=0.6, color=f"C{k}", label=f"u_{j}, {label}")
        for limit in (12.0, -12.0):
            ax.axhline(limit, color="r", linestyle=":", linewidth=1.0,
                       label="+-12 V limit" if limit > 0 else None)
        ax.set_ylabel(f"u_{j} [V]")
        ax.set_ylim(-13.5, 13.5)
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{exp.upper()}: motor voltages, one panel per motor and controller, limit "
                      f"+-12 V dotted (paper Fig. {n[4]})", fontsize=9)
    fig.tight_layout()
    names.append(f"manipulator_{exp}_voltages.png")
    fig.savefig(Path(out_dir) / names[-1], dpi=110)
    plt.close(fig)
    return names


def _plant_lines(results):
    """The plant parameter table (from the plant FMU's modelDescription: cosim knows FMUs only
    as files) and the true input gains the plant reports, against the paper's b_hat = 2."""
    from ..engine.modeldesc import read_model_description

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


def _reference_figure(out_dir, res):
    """Paper Fig. 4a: the designed trajectory against the reference (direct kinematics of
    the IK's q_d), first cycle, with the rest point the reference starts from."""
    plt = _mpl()
    s = res.signals
    first = s["time"] <= 6.0
    fig, ax = plt.subplots(figsize=(5.2, 6.4))
    ax.plot(s["trajectory.x_d"][first], s["trajectory.y_d"][first], "k-", linewidth=1.6, label="designed")
    ax.plot(s["trajectory.x_ik"][first], s["trajectory.y_ik"][first], "C1--", linewidth=1.0,
            label="reference (IK, alpha = 5 1/s)")
    ax.plot([0.0], [-0.43], "ko", markersize=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Designed against reference trajectory, first cycle (paper Fig. 4a)", fontsize=9)
    fig.tight_layout()
    name = "manipulator_fig4_reference.png"
    fig.savefig(Path(out_dir) / name, dpi=110)
    plt.close(fig)
    return name


def _angle_lines(metrics):
    """The controlled-angle table: joint angles (the claims' runs) against motor angles."""
    rows = [(k, _MOTOR[k]) for k in (_E1P, _E1A, _E2P, _E2A) if k in metrics and _MOTOR[k] in metrics]
    if not rows:
        return []
    names = ("cpe_rms_mm", "cpe_max_mm", "u1_saturated_fraction", "u2_saturated_fraction")
    lines = ["### Controlled angle: joint angles q_j against motor-shaft angles q_m,j = q_j/eta_j", "",
             "The paper controls the motor-shaft angles (sec. 3.2, eq. 14: x11 = q_m1; eq. 21: the "
             "encoder on the motor shaft). The claims above run on joint-angle scenarios "
             "(`e?_*.toml`); `e?_*_motor.toml` feed the controllers q/eta (references, IK rates and "
             "encoder angles scaled by 36 and 20.25) with the same gains, so a joint error of "
             "1 mrad is 36 and 20 mrad of error at the controllers.", "",
             "| run | angle | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for joint, motor in rows:
        for key, angle in ((joint, "joint"), (motor, "motor")):
            lines.append(f"| {key.split('/')[1].removesuffix('_motor')} | {angle} | "
                         + " | ".join(fmt(metrics[key].get(n)) for n in names) + " |")
    return lines + [""]


def report_section(out_dir, results, metrics):
    """Markdown lines of the manipulator part of the report: figures, metrics, plant table."""
    out_dir = Path(out_dir)
    lines = []
    if not any(k.startswith("manipulator/") for k in results):
        return lines
    lines += ["## Paper B: 2-DOF manipulator, decentralized ADRC against PID", "",
              f"Cause study of the E1 ranking (re-runs, per-joint and per-segment CPE, ESO lag "
              f"against the PD, omega_o and kd, drive reserve): [{_CAUSE_STUDY}]"
              f"(../../{_CAUSE_STUDY}) in the source tree, written by "
              "`python benchmarks/manipulator_cause_study.py`.", ""]
    if _E1A in results and "trajectory.x_ik" in results[_E1A].signals.dtype.names:
        name = _reference_figure(out_dir, results[_E1A])
        lines += ["### Designed and reference trajectory (paper Fig. 4)", "", f"![{name}]({name})", ""]
    lines += _angle_lines(metrics)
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
        if key.startswith("manipulator/"):
            lines += run_lines(_TITLES.get(key, key), key, res, metrics, heading="####", figures=False)
    lines += _plant_lines(results)
    return lines
