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

Eq. 43 is internally inconsistent with the paper's own figures: Figs. 4-5 show the poles
moving by about 0.002 around 0.5, on top of the fixed set [0.52, 0.53, 0.51] of Fig. 7. A
VPPESO whose poles stay within 0.002 of the fixed ones converges as the fixed ESO does, so
the paper cannot show it "much faster" (agv.eso.faster_than_fixed; convergence at 5, 10 and
20 % of the peak error in ``MEASURED``).
"""
from __future__ import annotations

from pathlib import Path

from ..claims import Claim, Measured, metric
from ._sections import run_lines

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


def _lq_holds(v, _):
    return v is not None and len(v) == 2 and all(abs(a - b) <= 5e-4 for a, b in zip(v, PAPER_K))


def _each_within(target, rel):
    """Rule: a list of len(target), each element within ``rel`` of the paper's."""
    def holds(v, _):
        return (isinstance(v, list) and len(v) == len(target)
                and all(abs(a - b) <= rel * abs(b) for a, b in zip(v, target)))
    return holds


def _each_within_factor(target, factor):
    def holds(v, _):
        return (isinstance(v, list) and len(v) == len(target)
                and all(b / factor <= a <= b * factor for a, b in zip(v, target)))
    return holds


def _below_vgeso(v, ctx):
    vg = ctx.metrics[T2].get("rms_vgeso")
    return isinstance(v, list) and vg is not None and len(v) == 3 and all(a < b for a, b in zip(v, vg))


def _difference(key, minuend, subtrahend):
    def measure(ms):
        m = ms[key]
        a, b = m.get(minuend), m.get(subtrahend)
        return None if a is None or b is None else a - b
    return measure


CLAIMS = [
    Claim(id="agv.lq_gain",
          statement="when Q and R are given by diag (10, 2) and 1, respectively, the state feedback "
                    "coefficient is obtained as follows: K=[1.6188, 0.7541]",
          source="Sec. 4, after Table 2 (eqs. 39-41)",
          paper=list(PAPER_K), unit="V/rad, V.s/rad", scenario="agv/eso_test.toml",
          measure=metric(ESO, "lq_gain"), holds=_lq_holds, rule="each element within 5e-4",
          method="K of discrete_lqr on the forward-Euler model A0 = [[1, T], [0, 1]], B0 = [0, b0 T] "
                 "with T = 0.01 s, b0 T = 1, Q = diag(10, 2), R = 1, read from the steering FMU's K "
                 "outputs. Calibrated: T = 0.01 s and the forward-Euler discretisation were chosen "
                 "because they reproduce this K (the paper gives neither; ZOH gives [1.6189, 0.7460]).",
          calibrated=True),
    Claim(id="agv.speed.k160_unsaturated",
          statement="it is chosen to be k=160 so that the control voltage of the motor not to be "
                    "saturated",
          source="Sec. 4, Fig. 3", paper="k = 160 keeps the motor voltage below saturation",
          unit="V", scenario="agv/speed_steps.toml", measure=metric("agv/speed_steps", "peak_u_k160"),
          holds=lambda v, _: v is not None and v < 12.0, rule="peak |u_V| at k = 160 below the 12 V limit",
          method="Peak speed-loop voltage for a 0.05 m/s speed step (our choice) with k = 160.",
          not_comparable="Fig. 3's step amplitude and the voltage limit are not given, and the peak is "
                         "k times the step: any k saturates for a large enough step. (In the Fig. 12 "
                         "run u_V sits at 12 V for the first 0.97 s, closing the 0.71 m start offset.)"),
    Claim(id="agv.eso.converge_s.vppeso",
          statement="the state estimation error of the state observer converges to zero within 0.1s "
                    "even in the presence of disturbances",
          source="Sec. 4, Fig. 6", paper=0.1, unit="s", scenario="agv/eso_test.toml",
          measure=metric(ESO, "converge_vppeso"), holds=lambda v, _: v is not None and v <= 0.1 + 1e-9,
          rule="<= 0.1 s",
          method="Time from the unit disturbance step (t = 0, the paper's model b = b0 = 100, no noise) "
                 "until every estimation error |x_hat_i - x_i| stays within 5 % of its own peak, on "
                 "the 0.01 s sample grid.",
          why_not="the fixed-pole ESO, whose poles the VPPESO leaves by at most 0.0018 here, converges "
                  "at the same sample (0.16 s); at 10 % and 20 % of the peak both take 0.14 and 0.12 "
                  "s: with poles near 0.5 (the paper's Figs. 4-5 and 7) no threshold up to 20 % gives "
                  "0.1 s."),
    Claim(id="agv.eso.faster_than_fixed",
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
                  "5, 10 and 20 % of the peak (0.16, 0.14, 0.12 s each): the paper's figures are "
                  "inconsistent with its 'much faster'."),
    Claim(id="agv.pole_variation",
          statement="the change of the pole is about 0.002", source="Sec. 4, Fig. 4",
          paper=0.002, unit="1", scenario="agv/eso_test.toml", measure=metric(ESO, "pole_variation"),
          holds=lambda v, _: v is not None and abs(v - 0.002) <= 0.5 * 0.002, rule="within 50 % of 0.002",
          method="Largest max - min of the three VPPESO poles over the noise-free ESO test. "
                 "Calibrated: the eq. 43 constants are lost in the extraction; delta = 100 1/rad was "
                 "set from this 0.002 (before any comparison), with p0 = [0.52, 0.53, 0.51], p_min = 0.40.",
          calibrated=True),
    Claim(id="agv.gain_variation",
          statement="the change of the gain is about 0.6", source="Sec. 4, Fig. 5",
          paper=0.6, unit="1/s", scenario="agv/eso_test.toml", measure=metric(ESO, "gain_variation_l2"),
          holds=lambda v, _: v is not None and abs(v - 0.6) <= 0.25 * 0.6, rule="within 25 % of 0.6",
          method="max - min of the VPPESO gain l2 over the noise-free ESO test. Not fitted: with the "
                 "poles' 0.002 calibrated, the gain change follows from the paper's fixed poles and T.",
          why_not="the measured gain change is outside 25 % of the paper's 0.6."),
    Claim(id="agv.eso.rms.vppeso",
          statement="Table 2. RMS of the state estimation error in different ESOs: VPPESO 0.0007 "
                    "0.0386 0.8885",
          source="Sec. 4, Table 2", paper=list(TABLE2_VPPESO), unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vppeso"),
          holds=_each_within(TABLE2_VPPESO, 0.10), rule="each element within 10 %",
          method="RMS of x_hat - [theta, theta_dot, f_total] over 0-2 s: unit step disturbance at t = 0 "
                 "plus white heading noise 3.8e-4 rad and a white disturbance 0.5 rad/s2 (per sample). "
                 "Calibrated: both noise levels were fitted to this row (tests/agv_table2_fit.py); "
                 "noise alone (4e-4 rad) matches x1 and x2 together (both 6 % high) but leaves x3 16 % "
                 "low; an initial heading error instead fits worse (x1 14 % low, x2 17 % high).",
          calibrated=True),
    Claim(id="agv.eso.rms.vgeso",
          statement="Table 2. RMS of the state estimation error in different ESOs: VGESO [16] 0.0016 "
                    "0.0655 1.0617",
          source="Sec. 4, Table 2", paper=list(TABLE2_VGESO), unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vgeso"),
          holds=_each_within_factor(TABLE2_VGESO, 2.0), rule="each element within a factor 2",
          method="Same run, for the VGESO: the time-varying-gain ESO of Guo & Zhao (our reading of "
                 "ref. [16], which the paper does not define), gain scale r(t) = min(e^(5t), 48) rad/s.",
          why_not="x1 is 3.3 times the paper's: the VGESO's gain ramp (0.77 s to full gain) is still "
                  "low when the disturbance steps at t = 0; re-run with the ramp removed (r_start = 48) "
                  "it gives [0.00068, 0.0363, 0.827], the fixed-pole ESO's values."),
    Claim(id="agv.eso.rms.ranking",
          statement="Table 2 presents that the proposed VPPESO has much smaller state estimation "
                    "error than VGESO",
          source="Sec. 4, Table 2", paper="VPPESO below VGESO in x1, x2 and x3", unit="rad, rad/s, rad/s2",
          scenario="agv/eso_table2.toml", measure=metric(T2, "rms_vppeso"), holds=_below_vgeso,
          rule="VPPESO RMS below the VGESO's in each of x1, x2, x3",
          method="The VPPESO's RMS errors of agv.eso.rms.vppeso against the VGESO's of the same run.",
          why_not="x1 and x2 hold, x3 does not (0.892 against the VGESO's 0.849): the noise moves "
                  "the VPPESO's poles by 0.030 towards p_min, a faster observer that passes more "
                  "noise. Re-run with the schedule off (delta = 0) the VPPESO gives the fixed-pole "
                  "ESO's [0.00068, 0.0363, 0.827], below the VGESO's x3; the VGESO with its ramp "
                  "removed gives the same 0.827."),
    Claim(id="agv.step.settling_gain_s",
          statement="the response of the control system proposed in this paper is about 0.8 s short "
                    "in settling time",
          source="Sec. 4, Fig. 11", paper=0.8, unit="s", scenario="agv/step.toml",
          measure=_difference(STEP, "settling_vgeso", "settling_vppeso"),
          holds=lambda v, _: v is not None and 0.4 <= v <= 1.2, rule="in [0.4, 1.2] s (about 0.8 s)",
          method="2 % settling time of the unit step response (theta_ref 0 -> 1 rad at t = 0) with the "
                 "VGESO minus with the VPPESO, on the paper's model under Table 2's conditions (unit "
                 "disturbance step at t = 0, heading noise, white disturbance; b0 exact, no initial "
                 "estimation error).",
          why_not="the VGESO settles 0.08 s earlier: its low initial gain leaves the +1 disturbance "
                  "uncompensated during the 0.77 s ramp, which speeds the rise. Re-runs: disturbance "
                  "-1 gives +0.09 s, ramp removed 0.00 s, no disturbance 0.00 s, plant b = 50 "
                  "(model error) +0.20 s without the disturbance and +0.06 s with it; none comes "
                  "near 0.8 s."),
    Claim(id="agv.tracking.converges",
          statement="AGV tracks the target trajectory accurately from the initial starting point",
          source="Sec. 4, Fig. 12", paper="tracks accurately from the initial offset (no number)",
          unit="m", scenario="agv/tracking.toml", measure=metric(TRK, "max_pos_second_half"),
          holds=lambda v, _: v is not None and v <= 0.1 * START_OFFSET_M,
          rule="converges and stays bounded: max position error over the second lap <= 10 % of the "
               "0.71 m start offset",
          method="Max of sqrt(e_X^2 + e_Y^2) over 60-120 s (second of two laps of a 4 m x 2 m figure "
                 "eight, 60 s per lap, start 0.71 m off) on the paper's model (b0 = 100, b_V = 1/M, "
                 "unit step disturbance), VPPESO steering ADRC, speed P k = 160; the RMS is in MEASURED.",
          why_not="the position error over the second lap exceeds 10 % of the start offset."),
]

MEASURED = [
    Measured(id="agv.tracking.rms_m", what="RMS position error over the second lap, paper's model",
             unit="m", scenario="agv/tracking.toml", measure=metric(TRK, "rms_pos_second_half"),
             method="RMS of sqrt(e_X^2 + e_Y^2) over 60-120 s (the paper gives no number)."),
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
      for obs in ("vppeso", "fixed", "vgeso")],
]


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
    from ..engine.modeldesc import read_model_description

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
    from ..plots import overlay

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
    lines = _parameter_lines(agv) + _figures(out_dir, agv)
    for key, res in agv.items():
        lines += run_lines(_TITLES[key], key, res, metrics)
    return lines
