"""Paper B (2-DOF manipulator PM2R, decentralized ADRC against PID): the ``manipulator.*``
claims, the measured rows and the manipulator part of the report.

Rules (issue 23), one per kind: a **numeric** statement holds when the measured value is
within :data:`TOLERANCE` (40 %, reason at its definition) of the paper's number, or of its
bound ("within 10 mm" -> <= 14 mm, "more than 80 mm" -> >= 48 mm); a **qualitative**
statement gets a numeric rule declared before its value was computed; a **ranking** or a
ratio is a row of its own.

Two readings, both on the **motor-shaft angles** q_m,j = q_j/eta_j the paper controls
(sec. 3.2, eq. 14, eq. 21):

* **primary** (ids ``manipulator.E1...``): the gains chosen on our plant by the paper's own
  procedure, the tuning search declared in ``benchmarks/manipulator_tuning/DECLARATION.md``
  before it ran (scenarios ``e?_*_tuned.toml``, written from its result);
* **literal** (ids ``manipulator.literal.E1...``): the paper's gains, Tables 2 and 3
  (scenarios ``e?_*_motor.toml``).

The joint-angle runs (``e?_*.toml``, the paper's gains on q_j) are "beyond the paper":
measured rows and a report table only.

Every CPE is measured on the true end-effector position of the plant against the side of
the designed point of the same sample (the paper's same-side rule, see
:mod:`cosim.reproduction.papers._manipulator_metrics`), over cycles 2-3 (6-18 s): the first cycle holds
the approach from the rest point (0, -0.43) m, 0.25 m from the path, which the paper also
leaves out ("neglecting the transitional state"). The plant parameters were fixed before
any controller run (plants_fmu/models/manipulator.py).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..claims import Claim, Measured, bound_rule, metric, numeric_rule
from ._manipulator_metrics import curvature_projection_error, polar_errors, rectangle_sides
from ._sections import fmt, refutation_lines, run_lines

_E1P, _E1A, _E2P, _E2A = ("manipulator/e1_pid", "manipulator/e1_adrc",
                          "manipulator/e2_pid", "manipulator/e2_adrc")
_MOTOR = {k: f"{k}_motor" for k in (_E1P, _E1A, _E2P, _E2A)}
_TUNED = {k: f"{k}_tuned" for k in (_E1P, _E1A, _E2P, _E2A)}

#: Paper B's one relative tolerance for every numeric row (issue 23). Our plant is a
#: stand-in for the paper's laboratory arm: its masses, motor constants and friction, which
#: the paper does not give, were chosen independently (plants_fmu/models/manipulator.py),
#: so a close match is not expected. 40 % still keeps every band off the statement's
#: opposite: "increased only two times" becomes [1.2, 2.8] (no increase is outside), "eight
#: times" [4.8, 11.2] (a mere doubling is outside), the E1 PID's 4.86 mm [2.9, 6.8] mm.
TOLERANCE = 0.4

#: the two readings: the paper's procedure on our plant (primary) and its gains (literal);
#: both control the motor-shaft angles, as the paper does (eqs. 14, 21)
READINGS = {
    "primary": ("", _TUNED, "gains chosen by the declared tuning search "
                "(benchmarks/manipulator_tuning/DECLARATION.md, result.md): the paper's procedure on our plant"),
    "literal": ("literal.", _MOTOR, "the paper's gains (Tables 2 and 3) on our plant"),
}
_WINDOW = "over 6-18 s (cycles 2-3; the first cycle holds the approach from the rest point)"
_ANGLE = "motor-shaft angles controlled, as in the paper"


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


def _gt(limit):
    return lambda v, _: v is not None and v > limit


def _less_than(scenario, name):
    """Ranking rule: the value < metric ``name`` of ``scenario``."""
    return lambda v, ctx: v is not None and ctx.metrics[scenario].get(name) is not None \
        and v < ctx.metrics[scenario][name]


def _range_rule(target, rel):
    holds = numeric_rule(list(target), rel)[0]
    return holds, f"min and max each within {100 * rel:.0f} % of the paper's [{target[0]:g}, {target[1]:g}]"


_TUNNEL = ("both controllers guaranteed that CPE was within ± 10 mm tunnel for each sample of "
           "the experiment")
_MODULUS_E1 = ("Neglecting the transitional state, both: ADRC and PID do not exceed ±1×10^-2 m "
               "deviation from the designed trajectory. The modulus error, shown on Fig. 8, "
               "confirm this characteristic.")
_SIMILAR = ("control methods were first tuned and tested to give similar results in terms of tracking "
            "quality and energy efficiency (experiment E1)")
_BY_SEARCH = ("the tuning search kept only pairs inside this band (DECLARATION.md, 'similar'), so the "
              "primary reading meets it by construction")


def _numeric(rid, statement, source, paper, unit, key, measure, method, *, bound=None):
    """A numeric row: the paper's number within TOLERANCE (``bound``: 'above'/'below' for a
    number stated as a bound)."""
    if bound is None:
        holds, rule = numeric_rule(paper, TOLERANCE)
    else:
        holds, rule = bound_rule(paper, TOLERANCE, above=bound == "above")
    return dict(id=rid, kind="numeric", statement=statement, source=source, paper=paper, unit=unit,
                scenario=f"{key}.toml", measure=measure, holds=holds, rule=rule, method=method)


def _reading_rows(reading):
    """The rows of one reading (plain dicts of Claim fields; ``why_not`` and ``implied_by``
    are added from ``_WHY``)."""
    pre, scn, how = READINGS[reading]
    e1p, e1a, e2p, e2a = (scn[k] for k in (_E1P, _E1A, _E2P, _E2A))
    m = f"{_ANGLE}; {how}; {_WINDOW}"
    rows = [
        _numeric(f"manipulator.{pre}E1.cpe_rms_mm.pid", "For the PID it is equal 4.86 mm", "Sec. 7.1",
                 4.86, "mm", e1p, metric(e1p, "cpe_rms_mm"), f"CPE_RMS of the PID, {m}."),
        _numeric(f"manipulator.{pre}E1.cpe_rms_mm.adrc", "and for ADRC it is 3.55 mm", "Sec. 7.1",
                 3.55, "mm", e1a, metric(e1a, "cpe_rms_mm"), f"CPE_RMS of the ADRC, {m}."),
        dict(id=f"manipulator.{pre}E1.cpe_rms_ranking", kind="ranking",
             statement="ADRC seems to be more efficient, what is proven by the CPE_RMS values",
             source="Sec. 7.1", paper="ADRC below PID (3.55 < 4.86 mm)", unit="mm", scenario=f"{e1a}.toml",
             measure=metric(e1a, "cpe_rms_mm"), holds=_less_than(e1p, "cpe_rms_mm"),
             rule="ADRC CPE_RMS < PID CPE_RMS", method=f"E1 CPE_RMS of both, {m}."),
        _numeric(f"manipulator.{pre}E1.cpe_max_mm.pid", _TUNNEL, "Sec. 7.1, Fig. 7", 10.0, "mm", e1p,
                 metric(e1p, "cpe_max_mm"), f"max CPE of the PID, {m}.", bound="below"),
        _numeric(f"manipulator.{pre}E1.cpe_max_mm.adrc", _TUNNEL, "Sec. 7.1, Fig. 7", 10.0, "mm", e1a,
                 metric(e1a, "cpe_max_mm"), f"max CPE of the ADRC, {m}.", bound="below"),
        _numeric(f"manipulator.{pre}E1.e_rho_max_m.pid", _MODULUS_E1, "Sec. 7.1, Fig. 8", 0.01, "m", e1p,
                 _max_abs(e1p, "e_rho_range_m"), f"max |e_rho| (about (0.25, 0) m), PID, {m}.", bound="below"),
        _numeric(f"manipulator.{pre}E1.e_rho_max_m.adrc", _MODULUS_E1, "Sec. 7.1, Fig. 8", 0.01, "m", e1a,
                 _max_abs(e1a, "e_rho_range_m"), f"max |e_rho|, ADRC, {m}.", bound="below"),
        dict(id=f"manipulator.{pre}E1.modulus_ranking", kind="ranking",
             statement="the ADRC modulus error is bound within smaller area as compared to PID",
             source="Sec. 7.1, Fig. 8", paper="ADRC's |e_rho| below the PID's", unit="m", scenario=f"{e1a}.toml",
             measure=_max_abs(e1a, "e_rho_range_m"),
             holds=lambda v, ctx, k=e1p: v is not None and _max_abs(k, "e_rho_range_m")(ctx.metrics) is not None
             and v < _max_abs(k, "e_rho_range_m")(ctx.metrics),
             rule="max |e_rho| of the ADRC < the PID's (declared before its value was computed)",
             method=f"max |e_rho| of both, {m}."),
        dict(id=f"manipulator.{pre}E1.negative_phase_ranking", kind="ranking",
             statement="negative value gives information that the trajectory passes the designed one, "
                       "which is more frequent for ADRC than PID",
             source="Sec. 7.1, Fig. 9", paper="e_phi < 0 more often for the ADRC", unit="1", scenario=f"{e1a}.toml",
             measure=metric(e1a, "e_phi_negative_fraction"),
             holds=lambda v, ctx, k=e1p: v is not None and ctx.metrics[k].get("e_phi_negative_fraction") is not None
             and v > ctx.metrics[k]["e_phi_negative_fraction"],
             rule="fraction of samples with e_phi < 0: ADRC > PID (declared before its value was computed)",
             method=f"polar_error negative_fraction of both, {m}."),
        dict(id=f"manipulator.{pre}E1.pid_phase_peaks_at_modulus_peaks", kind="qualitative",
             statement="One should notice the high peaks of phase error for the PID system. They are "
                       "correlated to peaks of the modulus error.",
             source="Sec. 7.1, Figs. 8-9", paper="correlated", unit="1", scenario=f"{e1p}.toml",
             measure=metric(e1p, "polar_peaks_correlation"), holds=_gt(0.5),
             rule="Pearson correlation of |e_rho| and |e_phi| of the PID > 0.5 (declared before its value "
                  "was computed)",
             method=f"polar_error abs_correlation, PID, {m}."),
        dict(id=f"manipulator.{pre}E1.adrc_rugged", kind="ranking",
             statement="For the ADRC, we obtained rugged character but we can assume that the PID and "
                       "ADRC do not differ much.",
             source="Sec. 7.1, Fig. 10", paper="ADRC's control signal more rugged", unit="1", scenario=f"{e1a}.toml",
             measure=_ratio((e1a, "u_rate_rms_v_per_s"), (e1p, "u_rate_rms_v_per_s")), holds=lambda v, _: v is not None and v >= 1.25,
             rule="RMS of du/dt, ADRC over PID, >= 1.25 (visibly more rugged; the AUV's threshold for "
                  "'more violent'; declared before its value was computed)",
             method=f"rate_rms of u1, u2 over 6-18 s, ADRC over PID; {_ANGLE}; {how}."),
        dict(id=f"manipulator.{pre}E1.energy_ratio_adrc_pid", kind="qualitative", statement=_SIMILAR,
             source="Sec. 8; Sec. 6.1", paper="similar energy", unit="1", scenario=f"{e1a}.toml",
             measure=_ratio((e1a, "control_energy_v2s"), (e1p, "control_energy_v2s")),
             holds=lambda v, _: v is not None and 2.0 / 3.0 <= v <= 1.5, rule="in [2/3, 3/2]",
             method=f"int(u_1^2 + u_2^2) dt, ADRC over PID, {m}."),
        dict(id=f"manipulator.{pre}E1.cpe_ratio_adrc_pid", kind="qualitative", statement=_SIMILAR,
             source="Sec. 8; Sec. 6.1", paper="similar tracking quality", unit="1", scenario=f"{e1a}.toml",
             measure=_ratio((e1a, "cpe_rms_mm"), (e1p, "cpe_rms_mm")),
             holds=lambda v, _: v is not None and 2.0 / 3.0 <= v <= 1.5, rule="in [2/3, 3/2]",
             method=f"CPE_RMS, ADRC over PID, {m}."),
        _numeric(f"manipulator.{pre}pid_overshoot",
                 "the proportional term being increased until the desired level of output signal was "
                 "obtained with not more than 10% output signal overshoot",
                 "Sec. 6.1", 0.10, "1", f"manipulator/step_pid_{'tuned' if reading == 'primary' else 'motor'}",
                 metric(f"manipulator/step_pid_{'tuned' if reading == 'primary' else 'motor'}", "overshoot"),
                 f"largest relative overshoot of the two joints for the declared 0.1 rad step of both "
                 f"motor-shaft references from rest (DECLARATION.md); {how}.", bound="below"),
        _numeric(f"manipulator.{pre}E2.cpe_rms_mm.pid", "For the PID it is equal to 47.12 mm",
                 "Sec. 7.2, Fig. 12", 47.12, "mm", e2p, metric(e2p, "cpe_rms_mm"),
                 f"CPE_RMS of the PID with the 0.2 kg payload, no retuning, {m}."),
        _numeric(f"manipulator.{pre}E2.cpe_rms_mm.adrc", "and for ADRC it is 9.06 mm", "Sec. 7.2, Fig. 12",
                 9.06, "mm", e2a, metric(e2a, "cpe_rms_mm"),
                 f"CPE_RMS of the ADRC with the payload, no retuning, {m}."),
        dict(id=f"manipulator.{pre}E2.cpe_rms_ranking", kind="ranking",
             statement="This phenomenon can be easily concluded by comparison of values of CPE_RMS. For the "
                       "PID it is equal to 47.12 mm and for ADRC it is 9.06 mm.",
             source="Sec. 7.2, Fig. 12", paper="ADRC below PID (9.06 < 47.12 mm)", unit="mm", scenario=f"{e2a}.toml",
             measure=metric(e2a, "cpe_rms_mm"), holds=_less_than(e2p, "cpe_rms_mm"),
             rule="ADRC CPE_RMS < PID CPE_RMS", method=f"E2 CPE_RMS of both, {m}."),
        _numeric(f"manipulator.{pre}E2.cpe_max_mm.pid",
                 "CPE for PID controller, which maximum value reached more than 80 mm", "Sec. 7.2, Fig. 12",
                 80.0, "mm", e2p, metric(e2p, "cpe_max_mm"), f"max CPE of the PID with the payload, {m}.",
                 bound="above"),
        _numeric(f"manipulator.{pre}E2.cpe_max_ratio.pid", "(the value increased eight times in relation to E1)",
                 "Sec. 7.2, Fig. 12", 8.0, "1", e2p, _ratio((e2p, "cpe_max_mm"), (e1p, "cpe_max_mm")),
                 f"max CPE of the E2 PID run over that of the E1 PID run; {how}."),
        _numeric(f"manipulator.{pre}E2.cpe_max_ratio.adrc",
                 "ADRC managed to keep the shape of the path sufficiently, as the maximum absolute value of "
                 "CPE increased only two times with the reference to E1", "Sec. 7.2, Fig. 12", 2.0, "1", e2a,
                 _ratio((e2a, "cpe_max_mm"), (e1a, "cpe_max_mm")),
                 f"max CPE of the E2 ADRC run over that of the E1 ADRC run; {how}."),
        _numeric(f"manipulator.{pre}E2.e_rho_max_m.pid",
                 "The maximum value of modulus error for PID controller is greater than 1×10^-1 m.",
                 "Sec. 7.2, Fig. 13", 0.1, "m", e2p, _max_abs(e2p, "e_rho_range_m"),
                 f"max |e_rho|, PID with the payload, {m}.", bound="above"),
        dict(id=f"manipulator.{pre}E2.adrc_modulus_tunnel_as_e1", kind="ranking",
             statement="On the contrary, ADRC error is kept within a tunnel of a similar width to the one in E1.",
             source="Sec. 7.2, Fig. 13", paper="similar width in E2 and E1", unit="1", scenario=f"{e2a}.toml",
             measure=lambda ms, a2=e2a, a1=e1a: (None if _max_abs(a2, "e_rho_range_m")(ms) is None
                                                 or not _max_abs(a1, "e_rho_range_m")(ms)
                                                 else _max_abs(a2, "e_rho_range_m")(ms) / _max_abs(a1, "e_rho_range_m")(ms)),
             holds=lambda v, _: v is not None and 2.0 / 3.0 <= v <= 1.5,
             rule="max |e_rho| of the ADRC, E2 over E1, in [2/3, 3/2] ('similar' as for the tuning; "
                  "declared before its value was computed)",
             method=f"max |e_rho| over 6-18 s of both ADRC runs; {_ANGLE}; {how}."),
        dict(id=f"manipulator.{pre}E2.pid_third_cycle", kind="qualitative",
             statement="The phase error shows that the PID control system did not perform the whole third cycle.",
             source="Sec. 7.2, Fig. 14", paper="third cycle not completed", unit="rad", scenario=f"{e2p}.toml",
             measure=_last_of_range(e2p, "e_phi_end_rad"), holds=_gt(0.1),
             rule="e_phi > 0.1 rad at the end of the third cycle",
             method="largest e_phi = phi_d - phi over the last 0.1 s of the run (17.9-18 s): how far "
                    f"behind the designed point the PID ends; 0.1 rad is 1.6 % of a cycle; {how}."),
        dict(id=f"manipulator.{pre}E2.adrc_phase_error_rad", kind="numeric",
             statement="The same graph presents that ADRC phase error is in the range of "
                       "(φmin = -0.2 rad, φmax = 0.11 rad).",
             source="Sec. 7.2, Fig. 14", paper=[-0.2, 0.11], unit="rad", scenario=f"{e2a}.toml",
             measure=metric(e2a, "e_phi_range_rad"), holds=_range_rule((-0.2, 0.11), TOLERANCE)[0],
             rule=_range_rule((-0.2, 0.11), TOLERANCE)[1],
             method=f"[min, max] of e_phi = phi_d - phi (continuous atan2), ADRC with the payload, {m}."),
        dict(id=f"manipulator.{pre}E2.pid_u2_saturated_fraction", kind="qualitative",
             statement="This phenomenon, in case of PID results, was setting the control signal at the "
                       "saturation level for most of the experiment time.",
             source="Sec. 7.2, Fig. 15 (joint 2)", paper="most of the time", unit="1", scenario=f"{e2p}.toml",
             measure=metric(e2p, "u2_saturated_fraction"), holds=_gt(0.5), rule="> 0.5",
             method="fraction of the 1.1 ms samples of the whole 18 s run with |u_2| >= 12 V - 1e-6 V "
                    f"(PID, joint 2, E2); {how}."),
        dict(id=f"manipulator.{pre}E2.motor1_similar", kind="ranking",
             statement="control signals for the first motor do not differ much", source="Sec. 7.2, Fig. 15",
             paper="u_1 of both similar", unit="1", scenario=f"{e2a}.toml",
             measure=_ratio((e2a, "u1_rms_v"), (e2p, "u1_rms_v")),
             holds=lambda v, _: v is not None and 2.0 / 3.0 <= v <= 1.5,
             rule="RMS u_1, ADRC over PID, in [2/3, 3/2] (declared before its value was computed)",
             method=f"RMS of u_1 over 6-18 s with the payload; {_ANGLE}; {how}."),
        dict(id=f"manipulator.{pre}E2.no_link_oscillation", kind="qualitative",
             statement="The oscillatory motion of the links was not observed here.", source="Sec. 7.2, Fig. 15",
             paper="no oscillation (ADRC, E2)", unit="1", scenario=f"{e2a}.toml",
             measure=metric(e2a, "joint_error_crossings"), holds=lambda v, _: v is not None and v <= 24,
             rule="each joint's tracking error crosses a +-1 mrad band at most 24 times over cycles 2-3 "
                  "(twice per LSPB section; declared before its value was computed)",
             method=f"error_crossings of q_d - q (true joint angles), ADRC with the payload; {_ANGLE}; {how}."),
        dict(id=f"manipulator.{pre}eso_estimates_total_disturbance", kind="qualitative",
             statement="The Extended State Observer (ESO) effectively estimated the total disturbance",
             source="Sec. 8", paper="effective estimate", unit="1", scenario=f"{e1a}.toml",
             measure=metric(e1a, "eso_error_ratio"), holds=lambda v, _: v is not None and v < 0.5,
             rule="RMS(f_hat - f)/RMS(f) < 0.5 for both joints, E1 (declared before its value was computed)",
             method="eso_error_ratio: f = d^2(q_m)/dt^2 - b_hat u from the true motor-shaft angle, "
                    f"against the ESO's f_hat, 6-18 s; {how}."),
    ]
    return rows


def _fig4_row():
    key = _TUNED[_E1A]
    return Claim(
        id="manipulator.fig4.reference_gap_mm", kind="qualitative",
        statement="Two different trajectories must be distinguished: the designed trajectory [...] and the "
                  "reference trajectory (i.e. the result of inverse kinematics process). Comparison between the "
                  "designed trajectory and the reference trajectory is presented on Fig. 4.",
        source="Sec. 5, Fig. 4a", paper="the reference leaves the rest point and joins the designed path",
        unit="mm", scenario=f"{key}.toml", measure=metric(key, "reference_gap_max_mm"),
        holds=lambda v, ctx: v is not None and v < 1.0
        and ctx.metrics[key]["reference_gap_max_mm_first_section"] > 100.0,
        rule="max gap < 1 mm over 6-18 s, and > 100 mm in the first section",
        method="distance between the direct kinematics of the IK's q_d (the reference trajectory) and the "
               "designed point of the same sample (the trajectory FMU alone: no controller is involved); the "
               "figure manipulator_fig4_reference.png draws both.",
        implied_by="the paper's closed-loop IK with alpha = 5 1/s starts at the rest point 0.25 m off the path "
                   "and closes the gap as e^(-5 t): below 1 mm after about 1.1 s; the figure has no number",
        rule_changed="the rule was written after its value was seen (issue 23); the row is implied, not evidence.")


def _claims():
    out = [_fig4_row()]
    for reading in READINGS:
        for row in _reading_rows(reading):
            extra = _WHY.get(reading, {}).get(row["id"].replace("manipulator.literal.", "manipulator."), {})
            if reading == "literal" and "declared before" in row["rule"]:
                row = {**row, "method": row["method"] + " (Literal reading: this metric's values on "
                       "e1_adrc_motor and e2_pid_motor were seen while its code was tested, before the rule "
                       "was written down.)"}
            out.append(Claim(**{**row, **extra}))
    return out


#: the reasons of the rows that differ and the derivations of the implied ones, by reading
#: (filled from the runs and their refutation runs; see the report's refutation list)
_REF = "refutation runs: benchmarks/cause_study/refutations.md"
_PRECISE = ("on the motor-shaft angle the joint error reaches the controller multiplied by the gear "
            "ratio (36, 20.25), and our stand-in arm has no backlash or elasticity (not modelled), so both "
            "controllers track to well under a millimetre: every PID point of the declared search gives "
            "0.06-0.49 mm and the ADRC points passing the overshoot test 0.63-95 mm (result.md); no gain "
            "in the space brings the PID near the paper's mm-level errors")
_RESERVE = ("the drives were sized, before any run, for 1.5x the peak E2 joint torque (following the E2 "
            "reference needs 10.9 V of the 12 V), so the payload does not drive the PID into saturation; "
            f"{_REF}: with the voltage limit at 10 V, below what the reference needs, the PID's E2 CPE_RMS "
            "triples (to about 3 mm, max 16 mm) but it does not break down as the paper's (47 mm): the "
            "reserve is part of the cause, not all of it")
_SEARCH = ("the tuning search chose the pair by these two ratios (DECLARATION.md; no pair met both bands, "
           "the declared fallback took the nearest: CPE ratio 1.72, energy ratio 0.83), so the row follows "
           "from the selection, not from an independent run")
_BHAT = ("with the paper's b_hat = 2 against true motor-angle input gains of 123 and 321 rad/s^2/V the "
         "ADRC's u = (u_bar - f_hat)/b_hat is 60-160 times too large: u_1 sits at the 12 V limit 97 % of "
         f"the time; {_REF}: b_hat (8, 32, 128, the true gains) with the paper's kp, kd, omega_o")
_WHY = {
    "primary": {
        "manipulator.E1.cpe_rms_mm.pid": {"why_not": _PRECISE + "."},
        "manipulator.E1.cpe_rms_mm.adrc": {"why_not": _PRECISE + "."},
        "manipulator.E1.cpe_rms_ranking": {"why_not": (
            "in the declared space no ADRC point that passes the 10 % overshoot test beats even the least "
            "accurate overshoot-passing PID point (0.63 mm against 0.49 mm at worst); the most accurate ADRC "
            "(0.37 mm, b_hat = 32, kp = 2400, kd = 4) overshoots 51 %. " + _REF + ": omega_o x 2 on the "
            "chosen ADRC (outside the declared space) gives 0.374 mm against the PID's 0.367 mm: the "
            "observer's lag is the knob that nearly flips it.")},
        "manipulator.E1.modulus_ranking": {"why_not": "as for manipulator.E1.cpe_rms_ranking: the chosen "
                                           "ADRC's path error (2.5 mm) is twice the PID's (1.2 mm)."},
        "manipulator.E1.pid_phase_peaks_at_modulus_peaks": {"why_not": (
            "the correlation of |e_phi| and |e_rho| is 0.39: both peak in the corner blends, but the PID's "
            "phase error also follows the speed along the sides; no single cause isolated, no refutation "
            "run made.")},
        "manipulator.E1.adrc_rugged": {"why_not": (
            "the tuned PID differentiates the quantised encoder angle (kd/Ts times one encoder step) and its "
            "voltage is the rugged one: 72 times the ADRC's du/dt RMS; " + _REF + ": a 5 ms derivative "
            "filter cuts the PID's 7.5-fold, still 10 times the ADRC's: on this plant the ADRC's voltage "
            "is the smoother one.")},
        "manipulator.E1.energy_ratio_adrc_pid": {"implied_by": _SEARCH},
        "manipulator.E1.cpe_ratio_adrc_pid": {"implied_by": _SEARCH},
        "manipulator.pid_overshoot": {"implied_by": "the tuning search kept only points with overshoot "
                                      "<= 10 % (DECLARATION.md), so the chosen PID passes by construction"},
        "manipulator.E2.cpe_rms_mm.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.cpe_rms_mm.adrc": {"why_not": _PRECISE + "; " + _REF + ": b_hat x 0.5 and x 2."},
        "manipulator.E2.cpe_max_mm.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.cpe_max_ratio.pid": {"why_not": "the PID's max CPE grows 2.8-fold with the payload, "
                                             "not eightfold: " + _RESERVE + "."},
        "manipulator.E2.cpe_max_ratio.adrc": {"why_not": (
            "the chosen ADRC's max CPE grows only 1.11-fold with the payload: b_hat = 128 lies between the "
            "E1 and E2 motor-angle gains, so the payload changes its loop little; " + _REF + ": b_hat x 0.5 "
            "and x 2.")},
        "manipulator.E2.e_rho_max_m.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.pid_third_cycle": {"why_not": "the PID ends the third cycle with the designed "
                                           "point: " + _RESERVE + "."},
        "manipulator.E2.adrc_phase_error_rad": {"why_not": (
            "the ADRC's phase error, [-0.025, 0.011] rad, lies far inside the paper's [-0.2, 0.11]: the "
            "whole E2 error is sub-millimetre on this plant (" + _PRECISE + ").")},
        "manipulator.E2.pid_u2_saturated_fraction": {"why_not": "u_2 reaches the limit only in the approach "
                                                     "from the rest point: " + _RESERVE + "."},
    },
    "literal": {
        "manipulator.E1.cpe_rms_mm.pid": {"why_not": _PRECISE + "."},
        "manipulator.E1.cpe_rms_mm.adrc": {"why_not": _BHAT + "."},
        "manipulator.E1.cpe_rms_ranking": {"why_not": _BHAT + "; b_hat = 32 (5.3 mm) or b_hat = 32 with "
                                           "kp = 600 (1.37 mm) lower it but do not flip it against the PID's "
                                           "0.14 mm, nor do omega_o x 4 and kd = 16."},
        "manipulator.E1.cpe_max_mm.adrc": {"why_not": _BHAT + "."},
        "manipulator.E1.e_rho_max_m.adrc": {"why_not": _BHAT + "."},
        "manipulator.E1.modulus_ranking": {"why_not": _BHAT + "."},
        "manipulator.E1.pid_phase_peaks_at_modulus_peaks": {"why_not": (
            "the correlation of |e_phi| and |e_rho| is 0.32; no single cause isolated, no refutation run made.")},
        "manipulator.E1.adrc_rugged": {"why_not": (
            "the PID (kd = 2 on the quantised encoder angle) is the rugged one, and the ADRC's u_1 sits at "
            "the limit: " + _BHAT + ".")},
        "manipulator.E1.energy_ratio_adrc_pid": {"why_not": "the ADRC's saturated u_1 spends 3.7 times the "
                                                 "PID's energy: " + _BHAT + "."},
        "manipulator.E1.cpe_ratio_adrc_pid": {"why_not": "the paper's gains are not 'similar' on our plant "
                                              "(80x): " + _BHAT + "; this is why the primary reading tunes."},
        "manipulator.E2.cpe_rms_mm.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.cpe_rms_mm.adrc": {"why_not": _BHAT + "."},
        "manipulator.E2.cpe_rms_ranking": {"why_not": _BHAT + "."},
        "manipulator.E2.cpe_max_mm.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.cpe_max_ratio.pid": {"why_not": "2.6-fold, not eightfold: " + _RESERVE + "."},
        "manipulator.E2.e_rho_max_m.pid": {"why_not": _RESERVE + "."},
        "manipulator.E2.adrc_modulus_tunnel_as_e1": {"why_not": "the saturated ADRC's |e_rho| doubles with "
                                                     "the payload: " + _BHAT + "."},
        "manipulator.E2.pid_third_cycle": {"why_not": _RESERVE + "."},
        "manipulator.E2.adrc_phase_error_rad": {"why_not": "the saturated ADRC lags by up to 0.35 rad: "
                                                + _BHAT + "."},
        "manipulator.E2.pid_u2_saturated_fraction": {"why_not": _RESERVE + "."},
        "manipulator.E2.motor1_similar": {"why_not": "the ADRC's u_1 sits at the limit: " + _BHAT + "."},
        "manipulator.E2.no_link_oscillation": {"why_not": "the saturated ADRC's joint errors cross the +-1 "
                                               "mrad band 126 times (a limit cycle of the saturated loop): "
                                               + _BHAT + "."},
        "manipulator.eso_estimates_total_disturbance": {"why_not": "the ESO's estimate error is as large as "
                                                        "the disturbance (ratio 1.02) with u_1 saturated: "
                                                        + _BHAT + "."},
    },
}

CLAIMS = _claims()


def _joint_row(key, name, what, unit):
    exp, ctrl = key.split("/")[1].split("_")
    return Measured(id=f"manipulator.beyond.{exp.upper()}.joint_angle.{name}.{ctrl}",
                    what=f"beyond the paper: {what}, JOINT angles controlled, paper's gains",
                    unit=unit, scenario=f"{key}.toml", measure=metric(key, name),
                    method=f"scenarios/{key}.toml: the same loops closed on q_j instead of q_m,j = q_j/eta_j.")


MEASURED = [
    *[Measured(id=f"manipulator.{pre}{exp}.control_energy_v2s.{ctrl}",
               what=f"control energy, {exp}, {ctrl.upper()} ({reading} reading)", unit="V^2 s",
               scenario=f"{scn[k]}.toml", measure=metric(scn[k], "control_energy_v2s"),
               method="int(u_1^2 + u_2^2) dt over 6-18 s.")
      for reading, (pre, scn, _) in READINGS.items()
      for exp, ctrl, k in (("E1", "pid", _E1P), ("E1", "adrc", _E1A), ("E2", "pid", _E2P), ("E2", "adrc", _E2A))],
    *[Measured(id=f"manipulator.{pre}E2.pid_u2_saturated_fraction_after_6s",
               what=f"fraction of samples with PID joint-2 voltage at the limit after the first cycle ({reading})",
               unit="1", scenario=f"{scn[_E2P]}.toml", measure=metric(scn[_E2P], "u2_saturated_fraction_after_6s"),
               method="|u_2| >= 12 V - 1e-6 V over 6-18 s.") for reading, (pre, scn, _) in READINGS.items()],
    *[Measured(id=f"manipulator.{pre}{exp}.u1_saturated_fraction.adrc",
               what=f"fraction of samples with the ADRC's u_1 at the limit, {exp} ({reading})", unit="1",
               scenario=f"{scn[k]}.toml", measure=metric(scn[k], "u1_saturated_fraction"), method="whole run.")
      for reading, (pre, scn, _) in READINGS.items() for exp, k in (("E1", _E1A), ("E2", _E2A))],
    *[_joint_row(k, "cpe_rms_mm", "CPE_RMS", "mm") for k in (_E1P, _E1A, _E2P, _E2A)],
    *[_joint_row(k, "cpe_max_mm", "max CPE", "mm") for k in (_E1P, _E1A, _E2P, _E2A)],
]


#: units of the metrics whose names do not end in one (report tables)
METRIC_UNITS = {"e_phi_range_rad": "rad", "e_rho_range_m": "m", "e_phi_end_rad": "rad",
                "reference_gap_max_mm*": "mm", "cpe_rms_mm*": "mm", "q_final_rad": "rad",
                "u_rate_rms_v_per_s": "V/s", "eso_error_ratio": "1", "polar_peaks_correlation": "1"}

_TITLES = {
    _E1P: "Beyond the paper: E1 (no payload), PID (Table 2), joint angles",
    _E1A: "Beyond the paper: E1 (no payload), ADRC (Table 3), joint angles",
    _E2P: "Beyond the paper: E2 (0.2 kg payload), PID, no retuning, joint angles",
    _E2A: "Beyond the paper: E2 (0.2 kg payload), ADRC, no retuning, joint angles",
    **{_TUNED[k]: f"Primary reading: {t}, gains of the tuning search, motor-shaft angles" for k, t in (
        (_E1P, "E1, PID"), (_E1A, "E1, ADRC"), (_E2P, "E2, PID"), (_E2A, "E2, ADRC"))},
    "manipulator/step_pid_motor": "Overshoot test (0.1 rad step), PID, paper's gains",
    "manipulator/step_pid_tuned": "Overshoot test (0.1 rad step), PID, gains of the tuning search",
    **{_MOTOR[k]: f"Literal reading: {t}, paper's gains, motor-shaft angles" for k, t in (
        (_E1P, "E1, PID"), (_E1A, "E1, ADRC"), (_E2P, "E2, PID"), (_E2A, "E2, ADRC"))},
}
_CAUSE_STUDY = "benchmarks/cause_study/manipulator_cause_study.md"
_RECT = ((0.25, 0.0), (0.15, 0.5))
_FIGS = {"e1": ("6", "7", "8", "9", "10"), "e2": ("11", "12", "13", "14", "15")}


def _mpl():
    from ...outputs import plots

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
    from ...engine.modeldesc import read_model_description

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
              "`python benchmarks/manipulator_cause_study.py` (joint angles, the paper's gains; its conclusion, "
              "a slow 12 rad/s PD, leaves out b_hat: the refutation runs below show b_hat is the knob that moves "
              "the literal reading most); the tuning search of the primary reading: "
              "[benchmarks/manipulator_tuning/result.md](../../benchmarks/manipulator_tuning/result.md).", ""]
    lines += refutation_lines("manipulator.")
    if _E1A in results and "trajectory.x_ik" in results[_E1A].signals.dtype.names:
        name = _reference_figure(out_dir, results[_E1A])
        lines += ["### Designed and reference trajectory (paper Fig. 4)", "", f"![{name}]({name})", ""]
    lines += _angle_lines(metrics)
    for exp in ("e1", "e2"):
        runs = [(lab, _series(results[k])) for lab, k in (("ADRC", f"manipulator/{exp}_adrc_tuned"),
                                                           ("PID", f"manipulator/{exp}_pid_tuned"))
                if k in results]
        if not runs:
            continue
        names = _experiment_figures(out_dir, exp, runs)
        lines += [f"### {exp.upper()}: {'no payload' if exp == 'e1' else '0.2 kg payload at the end effector'}"
                  " (primary reading: tuned gains, motor-shaft angles)", ""]
        lines += [f"![{n}]({n})" for n in names] + [""]
    for key in [*_TITLES, *sorted(k for k in results if k not in _TITLES)]:  # a fixed order
        res = results.get(key)
        if res is not None and key.startswith("manipulator/"):
            lines += run_lines(_TITLES.get(key, key), key, res, metrics, heading="####", figures=False, units=METRIC_UNITS)
    lines += _plant_lines(results)
    return lines
