"""Paper A (AGV, cascade ADRC with a VPPESO): the ``agv.*`` claims, measured numbers and report part.

Scenarios (``scenarios/agv/``), on the paper's own model unless said otherwise:
``speed_steps`` (Fig. 3, on the vehicle; not comparable), ``eso_test`` (Figs. 4-7: unit
step disturbance, no noise; the LQ gain), ``eso_table2`` (Table 2 under the conditions its
numbers imply: the step plus heading noise and a white disturbance, fitted to the VPPESO
row), ``step`` (Fig. 11 under those conditions), ``tracking`` (Fig. 12 on AgvPaperPlant).
The report section also shows ``step_pi_disturbance`` (Fig. 10) and ``tracking_vehicle``
(beyond the paper: the cascade on a physical vehicle with b0 matched to it), declared in
``REPORT_SCENARIOS`` so that ``cosim reproduce`` runs and reuses them as the rows' runs, and
the plants' parameter tables.

Rules (issue 23), one per kind: a **numeric** statement holds when the measured value is
within :data:`TOLERANCE` (25 %, reason at its definition) of the paper's number or bound; a
**qualitative** statement gets a numeric rule declared before its value was computed; a
**ranking** is a row of its own. Rows that follow from the paper's design without the
simulation are **implied** and name what they follow from; the VGESO rows are **not
comparable** (the paper does not define the VGESO) and give their spread over our
constants.

Eq. 43 is internally inconsistent with the paper's own figures: Figs. 4-5 show the poles
moving by about 0.002 around 0.5, on top of the fixed set [0.52, 0.53, 0.51] of Fig. 7. A
VPPESO whose poles stay within 0.002 of the fixed ones converges as the fixed ESO does, so
the paper cannot show it "much faster" (agv.eso.faster_than_fixed; convergence at 5, 10 and
20 % of the peak error in ``MEASURED``).
"""
from __future__ import annotations

from pathlib import Path

from ..claims import Claim, Measured, bound_rule, metric, numeric_rule
from ._sections import refutation_lines, run_lines

PAPER_K = (1.6188, 0.7541)
ESO = "agv/eso_test"
T2 = "agv/eso_table2"
STEP = "agv/step"
TRK = "agv/tracking"
VEH = "agv/tracking_vehicle"
TABLE2_VPPESO = (0.0007, 0.0386, 0.8885)
TABLE2_VGESO = (0.0016, 0.0655, 1.0617)
#: initial position error of the tracking runs, m (AGV at the origin, target at (0.5, 0.5))
START_OFFSET_M = 0.7071


#: Paper A's one relative tolerance for every numeric row (issue 23). Most rows run on the
#: paper's own model (AgvPaperPlant: theta_ddot = b0 u + f with the paper's b0, gains and
#: poles), so a close match is expected where the paper's statement is a number; 25 % leaves
#: room for what the paper does not give (its noise, its sample grid, its threshold of
#: "converged") without admitting the statement's opposite.
TOLERANCE = 0.25

#: VGESO variants of the Table 2 and Fig. 11 runs (our constants of ref. [16]'s observer)
VGESO_VARIANTS = ("", "_rate2", "_rate20", "_noramp")
SEEDS = ("", "_s1", "_s2", "_s3", "_s4")


def _below(key, mine, other):
    """Ranking rule: each element of metric ``mine`` below that of ``other`` (same run)."""
    def holds(v, ctx):
        o = ctx.metrics[key].get(other)
        return isinstance(v, list) and isinstance(o, list) and len(v) == len(o) and all(
            a < b for a, b in zip(v, o))
    return holds


def _difference(key, minuend, subtrahend):
    def measure(ms):
        m = ms[key]
        a, b = m.get(minuend), m.get(subtrahend)
        return None if a is None or b is None else a - b
    return measure


def spread_of(ms, key, names):
    """``[[min, max] per element]`` (or ``[min, max]``) of metric values over ``names``."""
    vals = [ms[key].get(n) for n in names if ms[key].get(n) is not None]
    if not vals:
        return None
    if isinstance(vals[0], list):
        return [[min(v[i] for v in vals), max(v[i] for v in vals)] for i in range(len(vals[0]))]
    return [min(vals), max(vals)]


def _settling_gains(ms):
    """VGESO minus VPPESO settling time for each VGESO variant of the step run, s."""
    m = ms[STEP]
    out = [m.get(f"settling_vgeso{v}") - m["settling_vppeso"] for v in VGESO_VARIANTS
           if m.get(f"settling_vgeso{v}") is not None and m.get("settling_vppeso") is not None]
    return [min(out), max(out)] if out else None


def _increasing_with_k(prefix, *, decreasing=False):
    def measure(ms):
        return [ms["agv/speed_steps"].get(f"{prefix}_k{k}") for k in (40, 80, 160, 320)]

    def holds(v, _):
        if not v or any(x is None for x in v):
            return False
        return all((b < a) if decreasing else (b > a) for a, b in zip(v, v[1:]))
    return measure, holds


_PEAK_U = _increasing_with_k("peak_u")
_RISE = _increasing_with_k("rise", decreasing=True)
_VG_SPREAD = ("measured over our VGESO constants (gain ramp rate 2, 5, 20 1/s; r_start = 48, no "
              "ramp): the paper does not define the VGESO, it cites ref. [16], so the value tests our "
              "constants, not the paper's observer")
_LQ = numeric_rule(list(PAPER_K), TOLERANCE)
_CONV = bound_rule(0.1, TOLERANCE, above=False)
_POLE = numeric_rule(0.002, TOLERANCE)
_GAIN = numeric_rule(0.6, TOLERANCE)
_T2 = numeric_rule(list(TABLE2_VPPESO), TOLERANCE)
_T2VG = numeric_rule(list(TABLE2_VGESO), TOLERANCE)
_SETTLE = numeric_rule(0.8, TOLERANCE)


def _tracking_rms_holds(v, _):
    return v is not None and v < 0.01


CLAIMS = [
    Claim(id="agv.lq_gain", kind="numeric",
          statement="when Q and R are given by diag (10, 2) and 1, respectively, the state feedback "
                    "coefficient is obtained as follows: K=[1.6188, 0.7541]",
          source="Sec. 4, after Table 2 (eqs. 39-41)",
          paper=list(PAPER_K), unit="V/rad, V.s/rad", scenario="agv/eso_test.toml",
          measure=metric(ESO, "lq_gain"), holds=_LQ[0], rule=_LQ[1],
          method="K of discrete_lqr on the forward-Euler model A0 = [[1, T], [0, 1]], B0 = [0, b0 T] "
                 "with T = 0.01 s, b0 T = 1, Q = diag(10, 2), R = 1, read from the steering FMU's K "
                 "outputs. Calibrated: T = 0.01 s and the forward-Euler discretisation were chosen "
                 "because they reproduce this K (the paper gives neither; ZOH gives [1.6189, 0.7460]). "
                 "No noise, so no seed spread.",
          rule_changed="was 'each element within 5e-4'; now the paper's one tolerance (issue 23).",
          calibrated=True),
    Claim(id="agv.speed.k160_unsaturated", kind="qualitative",
          statement="it is chosen to be k=160 so that the control voltage of the motor not to be "
                    "saturated",
          source="Sec. 4, Fig. 3", paper="k = 160 keeps the motor voltage below saturation",
          unit="V", scenario="agv/speed_steps.toml", measure=metric("agv/speed_steps", "peak_u_k160"),
          holds=lambda v, _: v is not None and v < 12.0, rule="peak |u_V| at k = 160 below the 12 V limit",
          method="Peak speed-loop voltage for a 0.05 m/s speed step (our choice) with k = 160.",
          not_comparable="Fig. 3's step amplitude and the voltage limit are not given, and the peak is "
                         "k times the step: any k saturates for a large enough step. (In the Fig. 12 "
                         "run u_V sits at 12 V for the first 0.97 s, closing the 0.71 m start offset.)"),
    Claim(id="agv.speed.faster_with_k", kind="ranking",
          statement="the higher the feedback coefficient, the faster the control response",
          source="Sec. 4, Fig. 3", paper="faster with larger k", unit="s", scenario="agv/speed_steps.toml",
          measure=_RISE[0], holds=_RISE[1],
          rule="time to 90 % of the final speed strictly decreasing over k = 40, 80, 160, 320",
          method="Speed loop on the vehicle (beyond the paper's model: Fig. 3's plant is not given), "
                 "0.05 m/s step at 0.5 s; rise time to 90 % of each loop's own final speed (metric "
                 "rise_time; the rule was chosen before the run, but written into the code after the "
                 "first run's values had been printed)."),
    Claim(id="agv.speed.larger_u_with_k", kind="ranking",
          statement="the larger the feedback coefficient, the higher the manipulated variable increases",
          source="Sec. 4, Fig. 3", paper="larger voltage with larger k", unit="V",
          scenario="agv/speed_steps.toml", measure=_PEAK_U[0], holds=_PEAK_U[1],
          rule="peak |u_V| strictly increasing over k = 40, 80, 160, 320",
          method="Same runs; peak |u_V| (the P loop's first sample is k times the step, so the order "
                 "follows from u = k e as long as no loop saturates).",
          implied_by="u_V = k (V_d - V) at the step is k x 0.05 m/s: the order is that of k until the "
                     "12 V limit (k = 320 reaches it); the simulation adds nothing."),
    Claim(id="agv.eso.converge_s.vppeso", kind="numeric",
          statement="the state estimation error of the state observer converges to zero within 0.1s "
                    "even in the presence of disturbances",
          source="Sec. 4, Fig. 6", paper=0.1, unit="s", scenario="agv/eso_test.toml",
          measure=metric(ESO, "converge_vppeso"), holds=_CONV[0], rule=_CONV[1],
          method="Time from the unit disturbance step (t = 0, the paper's model b = b0 = 100, no noise) "
                 "until every estimation error |x_hat_i - x_i| stays within 5 % of its own peak, on "
                 "the 0.01 s sample grid.",
          rule_changed="was '<= 0.1 s'; now the bound plus the paper's one tolerance (issue 23).",
          why_not="with poles near 0.5 (the paper's Figs. 4-5 and 7) the error falls to 5 % of its peak "
                  "in 0.16 s, and the fixed-pole ESO, whose poles the VPPESO leaves by at most 0.0018 "
                  "here, at the same sample. The row turns on the threshold of 'converged', which the "
                  "paper does not give: at 10 % both take 0.14 s, at 20 % 0.12 s, inside the bound "
                  "(MEASURED). Refutation runs (benchmarks/cause_study/refutations.md): delta = 0 and "
                  "delta = 1000 leave the 5 % time at 0.16 s."),
    Claim(id="agv.eso.faster_than_fixed", kind="ranking",
          statement="the estimation error convergence process of the state observer with variable "
                    "poles is much faster",
          source="Sec. 4, Figs. 6-7", paper="much faster than the fixed poles [0.52, 0.53, 0.51] "
                                            "(no number)",
          unit="s", scenario="agv/eso_test.toml",
          measure=_difference(ESO, "converge_fixed", "converge_vppeso"),
          holds=lambda v, _: v is not None and v > 1e-9,
          rule="> 0: convergence time (5 %) of the fixed-pole ESO minus the VPPESO's",
          method="Convergence times as in agv.eso.converge_s.vppeso, same test, fixed poles "
                 "[0.52, 0.53, 0.51] against the VPPESO (eq. 43 with p0 = those poles).",
          why_not="eq. 43 as the paper's Figs. 4-5 show it moves the poles by about 0.002 (here "
                  "0.0018) around the fixed set, so both observers converge at the same sample at "
                  "5, 10 and 20 % of the peak (0.16, 0.14, 0.12 s each). Refutation run: a 10x schedule "
                  "(delta = 1000, poles move 0.017) still converges at 0.16 s, so it is not only the "
                  "size of the change: the paper's figures are inconsistent with its 'much faster'."),
    Claim(id="agv.eso.less_saturation", kind="ranking",
          statement="the use of a VPPESO can reduce the saturation of the feedback control by "
                    "suppressing the overshoot in the state estimation process",
          source="Sec. 4, Figs. 6-7", paper="smaller control peak than the fixed poles", unit="V",
          scenario="agv/eso_test.toml", measure=metric(ESO, "peak_u_vppeso"),
          holds=lambda v, ctx: v is not None and ctx.metrics[ESO].get("peak_u_fixed") is not None
          and v < ctx.metrics[ESO]["peak_u_fixed"],
          rule="peak |u| of the VPPESO loop < that of the fixed-pole loop (chosen before the run, "
               "written into the code after the first run's values had been printed)",
          method="max |u| over 0-2 s of the ESO test (unit disturbance step, no noise), VPPESO against "
                 "fixed poles [0.52, 0.53, 0.51]; the fixed loop's peak is in MEASURED.",
          why_not="the VPPESO's peak is 0.013728 V against the fixed poles' 0.013716 V: with poles "
                  "that move by 0.0018 (agv.pole_variation) the two observers are nearly the same "
                  "and so are their controls. Refutation run: a 10x schedule (delta = 1000) raises the "
                  "VPPESO's peak to 0.01385 V: eq. 43 moves the poles towards p_min, a faster observer, "
                  "which does not suppress the overshoot here."),
    Claim(id="agv.pole_variation", kind="numeric",
          statement="the change of the pole is about 0.002", source="Sec. 4, Fig. 4",
          paper=0.002, unit="1", scenario="agv/eso_test.toml", measure=metric(ESO, "pole_variation"),
          holds=_POLE[0], rule=_POLE[1],
          method="Largest max - min of the three VPPESO poles over the noise-free ESO test. "
                 "Calibrated: the eq. 43 constants are lost in the extraction; delta = 100 1/rad was "
                 "set from this 0.002 (before any comparison), with p0 = [0.52, 0.53, 0.51], p_min = 0.40. "
                 "No noise, so no seed spread.",
          rule_changed="was 'within 50 % of 0.002'; now the paper's one tolerance (issue 23).",
          calibrated=True),
    Claim(id="agv.gain_variation", kind="numeric",
          statement="the change of the gain is about 0.6", source="Sec. 4, Fig. 5",
          paper=0.6, unit="1/s", scenario="agv/eso_test.toml", measure=metric(ESO, "gain_variation_l2"),
          holds=_GAIN[0], rule=_GAIN[1],
          method="max - min of the VPPESO gain l2 over the noise-free ESO test.",
          implied_by="agv.pole_variation (calibrated to 0.002) and the pole-to-gain map of the paper's "
                     "fixed poles and T: l2 moves by d l2/dp x 0.0018, 0.488 predicted against 0.489 "
                     "measured, so the row repeats the calibrated one.",
          why_not="the measured gain change is outside the tolerance of the paper's 0.6."),
    Claim(id="agv.eso.transient_vs_vgeso", kind="ranking",
          statement="As shown in Figure 8, it can be seen that the transient performance of the proposed "
                    "VPPESO is much better than that of VGESO.",
          source="Sec. 4, Fig. 8", paper="VPPESO's transient much better than the VGESO's", unit="s",
          scenario="agv/eso_test.toml", measure=_difference(ESO, "converge_vgeso", "converge_vppeso"),
          holds=lambda v, _: v is not None and v > 1e-9,
          rule="> 0: convergence time (5 %) of the VGESO minus the VPPESO's (not applied)",
          method="Noise-free ESO test; the VGESO's convergence times at 5, 10, 20 % are in MEASURED, its "
                 "spread over our constants in agv.eso.rms.vgeso.",
          not_comparable=_VG_SPREAD + "; its transient is set by the gain ramp we chose (rate 2-20 1/s "
                         "moves its x1 RMS by a factor of 27)."),
    Claim(id="agv.eso.rms.vppeso", kind="numeric",
          statement="Table 2. RMS of the state estimation error in different ESOs: VPPESO 0.0007 "
                    "0.0386 0.8885",
          source="Sec. 4, Table 2", paper=list(TABLE2_VPPESO), unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vppeso"),
          holds=_T2[0], rule=_T2[1],
          method="RMS of x_hat - [theta, theta_dot, f_total] over 0-2 s: unit step disturbance at t = 0 "
                 "plus white heading noise 3.8e-4 rad and a white disturbance 0.5 rad/s2 (per sample). "
                 "Calibrated: both noise levels were fitted to this row (tests/agv_table2_fit.py); "
                 "noise alone (4e-4 rad) matches x1 and x2 together (both 6 % high) but leaves x3 16 % "
                 "low; an initial heading error instead fits worse (x1 14 % low, x2 17 % high). "
                 "Seed spread (noise_seed 0-4): agv.eso.rms.vppeso.seed_spread in MEASURED.",
          rule_changed="was 'each element within 10 %'; now the paper's one tolerance (issue 23).",
          calibrated=True),
    Claim(id="agv.eso.rms.vgeso", kind="numeric",
          statement="Table 2. RMS of the state estimation error in different ESOs: VGESO [16] 0.0016 "
                    "0.0655 1.0617",
          source="Sec. 4, Table 2", paper=list(TABLE2_VGESO), unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml",
          measure=lambda ms: spread_of(ms, T2, [f"rms_vgeso{v}" for v in VGESO_VARIANTS]),
          holds=lambda v, _: False, rule=_T2VG[1] + " (not applied)",
          method="[min, max] of each element over the four VGESO variants of the run: the time-varying-"
                 "gain ESO of Guo & Zhao (our reading of ref. [16]), gain scale r(t) = min(r_start "
                 "e^(rate t), 48) rad/s with (r_start, rate) = (1, 5) as shipped, (1, 2), (1, 20), "
                 "(48, -).",
          not_comparable=_VG_SPREAD + "; x1 spans a factor of about 27."),
    Claim(id="agv.eso.rms.ranking", kind="ranking",
          statement="Table 2 presents that the proposed VPPESO has much smaller state estimation "
                    "error than VGESO",
          source="Sec. 4, Table 2", paper="VPPESO below VGESO in x1, x2 and x3", unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vppeso"), holds=_below(T2, "rms_vppeso", "rms_vgeso"),
          rule="VPPESO RMS below the VGESO's in each of x1, x2, x3",
          method="The VPPESO's RMS errors of agv.eso.rms.vppeso against the VGESO's of the same run "
                 "(shipped constants); the VGESO's spread is in agv.eso.rms.vgeso.",
          not_comparable=_VG_SPREAD + ": with the ramp removed the VGESO gives [0.00068, 0.0363, "
                         "0.827], below the VPPESO in every element; with the slow ramp (rate 2) "
                         "it is 27 times above in x1."),
    Claim(id="agv.eso.rms.vs_fixed", kind="ranking",
          statement="[the VPPESO against the ESO with fixed poles [0.52, 0.53, 0.51], Figs. 6-7: "
                    "'much faster'; Table 2 gives no fixed-pole row]",
          source="Sec. 4, Figs. 6-7, Table 2", paper="VPPESO better than fixed poles", unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vppeso"), holds=_below(T2, "rms_vppeso", "rms_fixed"),
          rule="VPPESO RMS below the fixed-pole ESO's in each of x1, x2, x3, under Table 2's conditions "
               "(written when both values were already known: the fixed-pole RMS was a MEASURED row)",
          method="Same run: the VPPESO's RMS errors against the fixed-pole loop's (MEASURED "
                 "agv.eso.rms.fixed), same noise (seed 0).",
          why_not="the fixed poles give [0.00068, 0.0363, 0.827], below the VPPESO's [0.00072, 0.0398, "
                  "0.892] in every element: the noise moves the VPPESO's poles by 0.030 towards p_min "
                  "(MEASURED agv.eso.pole_variation_noise), a faster observer that passes more noise; "
                  "refutation run: with the schedule off (delta = 0) the VPPESO is the fixed-pole ESO "
                  "and gives its values exactly."),
    Claim(id="agv.step.settling_gain_s", kind="numeric",
          statement="the response of the control system proposed in this paper is about 0.8 s short "
                    "in settling time",
          source="Sec. 4, Fig. 11", paper=0.8, unit="s", scenario="agv/step.toml",
          measure=_settling_gains, holds=lambda v, _: False, rule=_SETTLE[1] + " (not applied)",
          method="[min, max] over the four VGESO variants of the 2 % settling time of the unit step "
                 "response (theta_ref 0 -> 1 rad at t = 0) with the VGESO minus with the VPPESO, on the "
                 "paper's model under Table 2's conditions (unit disturbance step at t = 0, heading "
                 "noise, white disturbance; b0 exact).",
          not_comparable=_VG_SPREAD + ". Shipped constants: the VGESO settles 0.08 s earlier (its "
                         "low initial gain leaves the +1 disturbance uncompensated during the ramp, "
                         "which speeds the rise); earlier re-runs: disturbance -1 gives +0.09 s, no "
                         "disturbance 0.00 s, plant b = 50 +0.20 s; none comes near 0.8 s."),
    Claim(id="agv.fig10.pi_rejects_step", kind="qualitative",
          statement="Figure 10 shows the step response curves with the parameters of the PI controller. "
                    "Then, step disturbance of amplitude 1 is applied at 5s.",
          source="Sec. 4, Fig. 10", paper="the PI loop rejects a unit disturbance step at 5 s",
          unit="rad", scenario="agv/step_pi_disturbance.toml",
          measure=metric("agv/step_pi_disturbance", "peak_after_disturbance_pi"),
          holds=lambda v, ctx: v is not None and v <= 1.05
          and ctx.metrics["agv/step_pi_disturbance"].get("recovery_pi") is not None,
          rule="peak theta after the disturbance <= 1.05 rad (5 % of the step) and back within 0.1 % "
               "of the reference before 10 s",
          method="Paper's steering model, ADRC with our PI (the paper gives no PI parameters), unit "
                 "step at 0 s, unit disturbance step at 5 s; peak over 5-10 s and the 0.1 % recovery "
                 "time (MEASURED). The rule was written after the value was known from the scenario's "
                 "check (1.005)."),
    Claim(id="agv.tracking.converges", kind="qualitative",
          statement="AGV tracks the target trajectory accurately from the initial starting point",
          source="Sec. 4, Fig. 12", paper="tracks accurately from the initial offset (no number)",
          unit="m", scenario="agv/tracking.toml", measure=metric(TRK, "rms_pos_second_half"),
          holds=_tracking_rms_holds,
          rule="RMS position error over the second lap < 0.01 m (the rule first declared, "
               "shared/CLAIMS.md)",
          method="RMS of sqrt(e_X^2 + e_Y^2) over 60-120 s (second of two laps of a 4 m x 2 m figure "
                 "eight, 60 s per lap, start 0.71 m off) on the paper's model (b0 = 100, b_V = 1/M, "
                 "unit step disturbance), VPPESO steering ADRC, speed P k = 160; the max is in MEASURED.",
          rule_changed="after the value (0.0268 m) was seen the rule had been loosened to 'max over "
                       "the second lap <= 10 % of the 0.71 m start offset'; that change is withdrawn "
                       "and the first declared rule applies (issue 23).",
          why_not="the RMS error over the second lap is 0.027 m, set by the paper's outer-loop gains "
                  "k1 = k2 = 0.5 (the guidance's pull towards the target point). Refutation runs: the "
                  "speed gain k = 640 leaves it at 0.026 m (not the speed loop); k1 = k2 = 2 gives "
                  "0.0071 m, and the row would hold."),
]

MEASURED = [
    Measured(id="agv.tracking.max_m", what="max position error over the second lap, paper's model",
             unit="m", scenario="agv/tracking.toml", measure=metric(TRK, "max_pos_second_half"),
             method="max of sqrt(e_X^2 + e_Y^2) over 60-120 s (the paper gives no number)."),
    Measured(id="agv.eso.rms.vppeso.seed_spread", what="VPPESO RMS errors under Table 2's conditions: "
             "[min, max] of each element over noise_seed 0-4 (the calibrated row's seed spread)",
             unit="rad, rad/s, rad/s2", scenario="agv/eso_table2.toml",
             measure=lambda ms: spread_of(ms, T2, [f"rms_vppeso{k}" for k in SEEDS]),
             method="Five VPPESO loops of the same run, plants with noise_seed 0, 1, 2, 3, 4."),
    *[Measured(id=f"agv.eso.rms.vgeso{v}", what=f"VGESO{v.replace('_', ', ')} RMS errors under Table 2's conditions",
               unit="rad, rad/s, rad/s2", scenario="agv/eso_table2.toml", measure=metric(T2, f"rms_vgeso{v}"),
               method="rate2/rate20: gain ramp rate 2 or 20 1/s instead of 5; noramp: r_start = 48 rad/s.")
      for v in VGESO_VARIANTS[1:]],
    Measured(id="agv.eso.peak_u_fixed", what="fixed poles: peak |u| in the ESO test", unit="V",
             scenario="agv/eso_test.toml", measure=metric(ESO, "peak_u_fixed"),
             method="max |u| over 0-2 s (agv.eso.less_saturation)."),
    Measured(id="agv.fig10.recovery_s", what="PI loop: time after the 5 s disturbance step until theta "
             "stays within 0.1 % of the reference", unit="s", scenario="agv/step_pi_disturbance.toml",
             measure=metric("agv/step_pi_disturbance", "recovery_pi"), method="settling_time, 0.1 %."),
    *[Measured(id=f"agv.speed.rise_s.k{k}", what=f"speed loop k = {k}: time to 90 % of its final speed",
               unit="s", scenario="agv/speed_steps.toml", measure=metric("agv/speed_steps", f"rise_k{k}"),
               method="rise_time after the 0.05 m/s step at 0.5 s (vehicle).") for k in (40, 80, 160, 320)],
    Measured(id="agv.tracking.max_speed_voltage", what="largest speed-loop command, paper's model",
             unit="V", scenario="agv/tracking.toml", measure=metric(TRK, "max_speed_voltage_all"),
             method="max |u_V| over the run: at the 12 V limit during the first second (0.71 m to close)."),
    Measured(id="agv.tracking.max_steering_voltage", what="largest steering command, paper's model",
             unit="V", scenario="agv/tracking.toml", measure=metric(TRK, "max_steering_voltage_all"),
             method="max |u_theta| over the run (limit 12 V)."),
    Measured(id="agv.tracking_vehicle.rms_m", what="beyond the paper: RMS position error on the vehicle, "
                                                   "b0 matched (0.352)",
             unit="m", scenario="agv/tracking_vehicle.toml", measure=metric(VEH, "rms_pos_second_half"),
             method="As agv.tracking.rms_m on AgvPlant (uneven floor, passive load torque, payload)."),
    *[Measured(id=f"agv.eso.converge_s.{obs}.{pct}", what=f"{obs}: convergence to {pct} % of the peak error",
               unit="s", scenario="agv/eso_test.toml",
               measure=metric(ESO, f"converge{'' if pct == 5 else pct}_{obs}"),
               method="Noise-free ESO test; time until every estimation error stays within "
                      f"{pct} % of its own peak.")
      for obs in ("vppeso", "fixed", "vgeso") for pct in (5, 10, 20)],
    *[Measured(id=f"agv.eso.rms_noise_free.{obs}", what=f"{obs}: RMS estimation errors, noise-free unit step",
               unit="rad, rad/s, rad/s2", scenario="agv/eso_test.toml", measure=metric(ESO, f"rms_{obs}"),
               method="The ESO test without noise (10-40x below Table 2: a noise-free step leaves "
                      "almost no x1 error).")
      for obs in ("vppeso", "fixed", "vgeso")],
    Measured(id="agv.eso.rms.fixed", what="fixed poles: RMS estimation errors under Table 2's conditions",
             unit="rad, rad/s, rad/s2", scenario="agv/eso_table2.toml", measure=metric(T2, "rms_fixed"),
             method="Same run as agv.eso.rms.vppeso, fixed poles [0.52, 0.53, 0.51]."),
    Measured(id="agv.eso.pole_variation_noise", what="VPPESO pole change under Table 2's noise",
             unit="1", scenario="agv/eso_table2.toml", measure=metric(T2, "pole_variation"),
             method="max - min of the three VPPESO poles over 0-2 s."),
    *[Measured(id=f"agv.step.settling_s.{obs}", what=f"{obs}: 2 % settling time of the unit step",
               unit="s", scenario="agv/step.toml", measure=metric(STEP, f"settling_{obs}"),
               method="Step response under Table 2's conditions (agv.step.settling_gain_s).")
      for obs in ("vppeso", "fixed", "vgeso", "vgeso_rate2", "vgeso_rate20", "vgeso_noramp")],
]


#: units of the metrics whose names do not end in one (report tables)
METRIC_UNITS = {"rms_*": "rad, rad/s, rad/s2", "converge*": "s", "settling*": "s", "rise*": "s",
                "recovery*": "s", "pole_variation": "1", "gain_variation_l2": "1/s",
                "lq_gain": "V/rad, V s/rad", "peak_u*": "V", "peak_*": "rad", "theta_peak*": "rad",
                "final_speed*": "m/s", "b_theta": "rad/s2/V", "max_speed_voltage*": "V",
                "max_steering_voltage*": "V", "rms_pos*": "m", "max_pos*": "m"}

_TITLES = {
    "agv/eso_test": "AGV ESO test (paper A, Figs. 4-7): unit step disturbance, no noise, three observers",
    "agv/eso_table2": "AGV ESO test under Table 2's implied conditions: step + heading noise + white disturbance",
    "agv/step": "AGV steering step response (paper A, Figs. 9, 11) under Table 2's conditions",
    "agv/tracking": "AGV trajectory tracking (paper A, Fig. 12) on the paper's own model",
    "agv/speed_steps": "AGV speed loop step responses on the vehicle (paper A, Fig. 3)",
    "agv/step_pi_disturbance": "AGV steering ADRC with PI and a disturbance step at 5 s (paper A, Fig. 10)",
    "agv/tracking_vehicle": "Beyond the paper: AGV tracking on a physical vehicle, b0 matched to it",
}

#: scenarios the report section shows besides its rows' ones (run and reused by ``cosim reproduce``)
REPORT_SCENARIOS = ("agv/step_pi_disturbance", "agv/tracking_vehicle")


def _parameter_table_lines(res, title):
    """One plant's parameter table, read from its FMU's modelDescription."""
    from ...engine.modeldesc import read_model_description

    md = read_model_description(str(res.scenario.component("plant").fmu_path), validate=False)
    lines = [f"## {title}", "", "| parameter | default | unit | reason (source) |", "|---|---|---|---|"]
    for v in md.modelVariables:
        if v.causality == "parameter":
            desc = v.description or ""
            if v.unit and desc.endswith(f"[{v.unit}]"):
                desc = desc[: -len(v.unit) - 2].rstrip()
            lines.append(f"| {v.name} | {v.start} | {v.unit or '-'} | {desc} |")
    return lines + [""]


def _parameter_lines(results):
    """The parameter tables of the paper's model and of the vehicle (beyond the paper)."""
    lines = []
    if TRK in results:
        lines += _parameter_table_lines(results[TRK], "AGV: the paper's own model (AgvPaperPlant), Fig. 12")
    if VEH in results:
        lines += _parameter_table_lines(results[VEH], "Beyond the paper: AGV vehicle parameters "
                                                      "(fixed before any controller was run)")
        b = results[VEH].metrics.get("b_theta")
        if b:
            lines[-1:-1] = [f"The vehicle's steering gain b_theta = {b:.4g} rad/s2/V is what its run's "
                            f"b0 is matched to; the paper's b0 = 100 belongs to its own model.", ""]
    return lines


#: the three observers of the ESO test and the step runs: tag in the signal names, label
_OBSERVERS = (("vpp", "VPPESO"), ("fix", "fixed poles"), ("vg", "VGESO"))
#: how each observer is drawn: VPPESO and the fixed-pole ESO can coincide, so one is a
#: thick solid line and the other dashed with markers on top of it
_OBSERVER_STYLES = {"vpp": {"linewidth": 2.4, "alpha": 0.6},
                    "fix": {"linestyle": "--", "marker": "o", "markersize": 4, "markevery": 0.08},
                    "vg": {"linestyle": "-."}}


def _observer_series(t, values):
    """``overlay`` series of the three observers' ``values`` (a dict by tag), told apart by
    line style and markers; the fixed-pole label gives its largest distance from VPPESO."""
    import numpy as np

    gap = float(np.max(np.abs(values["fix"] - values["vpp"])))
    labels = {"vpp": "VPPESO", "fix": f"fixed poles (max |fixed - VPPESO| = {gap:.2g})", "vg": "VGESO"}
    return [(labels[tag], t, values[tag], _OBSERVER_STYLES[tag]) for tag, _ in _OBSERVERS]


def _figures(out_dir, results):
    from ...outputs.plots import overlay

    out_dir = Path(out_dir)
    lines = []
    if "agv/eso_test" in results:
        s = results["agv/eso_test"].signals
        t = s["time"]
        overlay([(f"P{i}", t[1:], s[f"ctrl_vpp.poles[{i}]"][1:]) for i in (1, 2, 3)],
                out_dir / "agv_vppeso_poles.png", title="VPPESO poles during the ESO test (Fig. 4)",
                ylabel="pole [1]", options={"legend": "outside"})
        overlay([("l2", t[1:], s["ctrl_vpp.L[2]"][1:])], out_dir / "agv_vppeso_gain.png",
                title="VPPESO gain l2 during the ESO test (Fig. 5)", ylabel="l2 [1/s]")
        lines += ["## AGV: VPPESO pole and gain variation (ESO test)", "",
                  "![poles](agv_vppeso_poles.png)", "", "![gain](agv_vppeso_gain.png)", ""]
        names = (("theta", "x1 [rad]"), ("omega", "x2 [rad/s]"), ("f_total", "x3 [rad/s2]"))
        for i, (ref, label) in enumerate(names, 1):
            errors = {tag: s[f"ctrl_{tag}.x_hat[{i}]"] - s[f"plant_{tag}.{ref}"] for tag, _ in _OBSERVERS}
            overlay(_observer_series(t, errors), out_dir / f"agv_eso_error_x{i}.png",
                    title=f"ESO test: estimation error of x{i} (Figs. 6-8)", ylabel=f"error of {label}",
                    options={"legend": "outside"})
        lines += ["## AGV: estimation errors in the ESO test", ""] + \
                 [f"![x{i}](agv_eso_error_x{i}.png)" for i in (1, 2, 3)] + [""]
    if "agv/step" in results:
        s = results["agv/step"].signals
        overlay(_observer_series(s["time"], {tag: s[f"plant_{tag}.theta"] for tag, _ in _OBSERVERS}),
                out_dir / "agv_step_compare.png",
                title="Steering ADRC unit step response (Figs. 9, 11)", ylabel="theta [rad]",
                options={"legend": "outside"})
        lines += ["## AGV: step responses", "", "![step](agv_step_compare.png)", ""]
    if TRK in results:
        s = results[TRK].signals
        series = [("paper's model (b0 = 100)", s["plant.X"], s["plant.Y"], {"color": "C1"})]
        if VEH in results:
            s2 = results[VEH].signals
            series.append(("vehicle, b0 = its 0.352 (beyond the paper)", s2["plant.X"], s2["plant.Y"],
                           {"color": "C2", "linestyle": "-."}))
        series.append(("target (drawn on top, dashed)", s["guidance.X_d"], s["guidance.Y_d"],
                       {"color": "k", "linestyle": "--", "linewidth": 1.2, "zorder": 3}))
        overlay(series, out_dir / "agv_xy.png", title="Trajectory tracking in the plane (Fig. 12), equal axes",
                ylabel="Y [m]", xlabel="X [m]", options={"equal": True, "legend": "outside"})
        lines += ["## AGV: trajectory in the plane", "", "![xy](agv_xy.png)", ""]
    return lines


def report_section(out_dir, results, metrics):
    """Markdown lines of the AGV part of the report: parameter tables, figures and one part
    per run (in the order of ``_TITLES``), from the runs of the rows and ``REPORT_SCENARIOS``."""
    agv = {k: results[k] for k in _TITLES if k in results}
    if not agv:
        return []
    lines = refutation_lines("agv.") + _parameter_lines(agv) + _figures(out_dir, agv)
    for key, res in agv.items():
        lines += run_lines(_TITLES[key], key, res, metrics, units=METRIC_UNITS)
    return lines
