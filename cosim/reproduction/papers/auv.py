r"""Paper C (quad tilt-rotor AUV): the ``auv.*`` claims, the measured rows, the ``rate_rms``
metric kind and the AUV part of the report.

Rules (issue 23), one per kind: a **numeric** statement holds when the measured value is
within :data:`TOLERANCE` (25 %, reason at its definition) of the paper's number or bound; a
**qualitative** statement gets a numeric rule declared before its value was computed; a
**ranking** is a row of its own. The four hover rows follow from the paper's own gains
(**implied**); the torque-violence finding is one row, **not comparable** (no actuator
dynamics in the model). Section numbers are the paper's: 4.2 hover, 4.3 tracking, 4.4
transition, 5 conclusions.

``rate_rms``
    ``signals = [s_1, ...]``, ``window``: :math:`\sqrt{\operatorname{mean}_{i,k}
    ((s_i(t_{k+1}) - s_i(t_k))/(t_{k+1} - t_k))^2}` over the samples in the window and all
    signals: how fast a signal moves (the paper's "more violent" control torque).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..claims import Claim, Measured, bound_rule, metric, numeric_rule, within
from ...outputs.metrics import register_kind
from ...outputs.plots import overlay
from ._sections import refutation_lines, run_lines

_TAU = "controller.tau"


def _rate_rms(spec, data):
    t = data["time"]
    w0, w1 = spec["window"]
    sel = (t >= w0 - 1e-9) & (t <= w1 + 1e-9)
    if np.count_nonzero(sel) < 2:
        return None
    dt = np.diff(t[sel])
    rates = np.concatenate([np.diff(data[s][sel]) / dt for s in spec["signals"]])
    return float(np.sqrt(np.mean(rates * rates)))


register_kind("rate_rms", required={"signals", "window"}, compute=_rate_rms)


#: Paper C's one relative tolerance for every numeric row (issue 23). The plant uses the
#: paper's inertias, geometry and gains; what the paper does not give (its disturbance
#: torques, its sensor noise, the hull's damping) was chosen, so 25 % leaves room for those
#: without admitting the statement's opposite.
TOLERANCE = 0.25

_VIOLENT = "RMS of d tau/dt (all three axes, 0.01 s samples of the controller's torque)"
_H, _T, _OFF, _ON = "auv/hover", "auv/tracking", "auv/transition_leso_off", "auv/transition_leso_on"
_SEEDS = ("", "_s2", "_s3", "_s4", "_s5")
_ERR_ON = numeric_rule(0.005, TOLERANCE)
_ERR_OFF = numeric_rule(0.02, TOLERANCE)
_EST_S = bound_rule(3.0, TOLERANCE, above=False)
_NO_HARMONIC = ("our plant has no hydrodynamic disturbance that follows the vehicle's harmonic motion "
                "(its disturbance in the tracking run is the constant 0.08 N m plus sensor noise); the "
                "paper's comes from 'the water' during its harmonic tracking, which the model does not "
                "have, so the run cannot show it")


def _torque_ratios(ms):
    """Torque-rate RMS with the LESO on over that with it off: hover, tracking, transition."""
    pairs = (((_H, "torque_rate_rms_leso_on"), (_H, "torque_rate_rms_leso_off")),
             ((_T, "torque_rate_rms_leso_on"), (_T, "torque_rate_rms_leso_off")),
             ((_ON, "torque_rate_rms"), (_OFF, "torque_rate_rms")))
    out = []
    for (k1, n1), (k2, n2) in pairs:
        a, b = ms[k1].get(n1), ms[k2].get(n2)
        out.append(None if a is None or not b else a / b)
    return out


def _seed_spread(ms):
    vals = [ms[_OFF].get(f"error{k}") for k in _SEEDS]
    vals = [v for v in vals if v is not None]
    return [min(vals), max(vals)] if vals else None


_HOVER_IMPLIED = "the paper's own gains (k1 = 3.2, k2 = 0.6, omega_o = 1.5 rad/s) and its 0.08 N m torque: "

CLAIMS = [
    Claim(id="auv.hover.error_leso_off", kind="numeric",
          statement="the disturbances lead to an attitude-stabilization error of 0.02 of the x and y axes",
          source="Sec. 4.2, Fig. 5", paper=0.02, unit="1", scenario="auv/hover.toml",
          measure=metric(_H, "error_leso_off"), holds=_ERR_OFF[0], rule=_ERR_OFF[1],
          method="max |xi_x|, |xi_y| of the plant's true attitude over 20-30 s (the paper plots its sensor).",
          implied_by=_HOVER_IMPLIED + "the steady error of the PD loop against a constant torque is "
                     "d/k1 = 0.08/3.2 = 0.025 (plus noise).",
          rule_changed="was 'in [0.01, 0.04]'; now the paper's one tolerance (issue 23)."),
    Claim(id="auv.hover.error_leso_on", kind="qualitative",
          statement="with this compensation, the attitude-stabilization error is eliminated",
          source="Sec. 4.2, Fig. 5", paper=0.0, unit="1", scenario="auv/hover.toml",
          measure=metric(_H, "error_leso_on"),
          holds=lambda v, _: v is not None and v < 0.002, rule="< 0.002 (a tenth of the LESO-off error)",
          method="max |xi_x|, |xi_y| of the true attitude over 60-70 s.",
          implied_by=_HOVER_IMPLIED + "the LESO's estimate of a constant torque has DC gain 1, an "
                     "integral action, so the steady error against it is zero by design."),
    Claim(id="auv.hover.estimate_s", kind="numeric",
          statement="When the LESO is on, the disturbance is estimated within 3 s",
          source="Sec. 4.2, Fig. 7", paper=3.0, unit="s", scenario="auv/hover.toml",
          measure=metric(_H, "estimate_s"), holds=_EST_S[0], rule=_EST_S[1],
          method="time after the switch-on at 30 s until d_e,x and d_e,y stay within 10 % of the "
                 "disturbance torque the plant applies.",
          implied_by=_HOVER_IMPLIED + "the step response of the observer's (s + omega_o)^2 dynamics "
                     "enters the 10 % band at 2.59 s.",
          rule_changed="was '<= 3 s'; now the bound plus the paper's one tolerance (issue 23)."),
    Claim(id="auv.hover.estimate_nm", kind="qualitative",
          statement="the estimation of the disturbance is stable and near the true value of the added torque",
          source="Sec. 4.2, Fig. 7", paper=0.08, unit="N.m", scenario="auv/hover.toml",
          measure=metric(_H, "estimate_nm"),
          holds=lambda v, ctx: v is not None and all(
              within(e, a, 0.10) for e, a in zip(v, ctx.metrics[_H]["applied_nm"])),
          rule="within 10 % of the applied torque",
          method="mean of d_e,x and d_e,y over 60-70 s, compared with the mean applied torque.",
          implied_by=_HOVER_IMPLIED + "the LESO's DC gain from a constant torque to its estimate is 1."),
    Claim(id="auv.torque_violence", kind="ranking",
          statement="control inputs become more violent when the LESO is on (Sec. 4.2); the input "
                    "torque vibrated much more violently than when LESO is off (Sec. 4.4)",
          source="Sec. 4.2, Fig. 6; Sec. 4.4, Fig. 12", paper="more violent with the LESO on", unit="1",
          scenario="auv/hover.toml", measure=_torque_ratios, holds=lambda v, _: False,
          rule=">= 1.25 in each run (visibly more violent; not applied)",
          method=f"{_VIOLENT}, LESO on over LESO off: hover (60-70 s over 20-30 s), tracking (75-115 s "
                 "over 15-55 s), transition (the two runs' 10-25 s). One finding, one row.",
          not_comparable="every measure gives 0.99-1.01: the torque's rate is set by the sensor noise "
                         "fed through the controller, alike with the LESO on and off (below 1e-15 N m/s "
                         "in a hover re-run without the noise), and the LESO's estimate (omega_o = "
                         "1.5 rad/s) moves at 6e-5 to 4e-3 N m/s RMS; our model has no actuator "
                         "dynamics and no structural resonance, which the paper blames (Sec. 5: 'the "
                         "parameters of the observer should be optimized to avoid the resonant "
                         "frequency of the mechanical structure')."),
    Claim(id="auv.tracking.phase_lag_s.leso_on", kind="ranking",
          statement="the attitude tracking had a small phase delay, and when the LESO was on, the "
                    "delay was significantly reduced",
          source="Sec. 4.3, Fig. 8", paper="reduced", unit="s", scenario="auv/tracking.toml",
          measure=metric(_T, "phase_lag_leso_on"),
          holds=lambda v, ctx: v is not None and ctx.metrics[_T]["phase_lag_leso_off"] is not None
          and v < ctx.metrics[_T]["phase_lag_leso_off"], rule="< the LESO-off lag",
          method="cross-correlation lag of the true pitch parameter behind xi_d,y over 75-115 s "
                 "(the LESO switched on at 55 s), against the same over 15-55 s."),
    Claim(id="auv.tracking.precise_amplitude", kind="qualitative",
          statement="When the LESO is on, the attitude tracks the desired ζ_d precisely in the amplitude.",
          source="Sec. 4.3, Fig. 8", paper="precise in amplitude", unit="1", scenario="auv/tracking.toml",
          measure=metric(_T, "error_leso_on"),
          holds=lambda v, _: v is not None and v < 0.1 * 0.0875,
          rule="max tracking error (x, y) over 77-117 s < 10 % of the 0.0875 reference amplitude "
               "(declared before its value was computed)",
          method="max |xi_err,x|, |xi_err,y| of the controller's error over 77-117 s, LESO on."),
    Claim(id="auv.tracking.error_leso_off", kind="ranking",
          statement="when the LESO is off, the disturbance resulted in an attitude-tracking error",
          source="Sec. 4.3, Fig. 8", paper="a tracking error with the LESO off", unit="1",
          scenario="auv/tracking.toml", measure=metric(_T, "error_leso_off"),
          holds=lambda v, ctx: v is not None and ctx.metrics[_T].get("error_leso_on") is not None
          and v > 2.0 * ctx.metrics[_T]["error_leso_on"],
          rule="> 2 x the LESO-on max tracking error (declared before its value was computed)",
          method="max |xi_err,x|, |xi_err,y| over 15-55 s (LESO off) against 77-117 s (LESO on)."),
    Claim(id="auv.tracking.harmonic_disturbance", kind="qualitative",
          statement="This is a source of harmonic disturbance [...] We can see the harmonic "
                    "disturbance indirectly from Figure 10.",
          source="Sec. 4.3, Fig. 10", paper="a harmonic disturbance in the estimate", unit="N.m",
          scenario="auv/tracking.toml", measure=lambda ms: None, holds=lambda v, _: False,
          rule="(none: not comparable)", method="-", not_comparable=_NO_HARMONIC + "."),
    Claim(id="auv.tracking.harmonic_lag", kind="qualitative",
          statement="harmonic disturbance cannot be estimated without phase delay, even if it is insignificant",
          source="Sec. 4.4 (discussion); Sec. 5", paper="the estimate lags a harmonic disturbance",
          unit="s", scenario="auv/tracking.toml", measure=lambda ms: None, holds=lambda v, _: False,
          rule="(none: not comparable)", method="-",
          not_comparable=_NO_HARMONIC + "; the lag of a linear observer behind a sinusoid follows from "
                         "its bandwidth (omega_o = 1.5 rad/s) without a simulation."),
    Claim(id="auv.transition.error_leso_off", kind="numeric",
          statement="the attitude-stabilization error with the LESO on is ± 0.005, which is much "
                    "smaller than with the LESO off, which is ± 0.02",
          source="Sec. 4.4, Fig. 11", paper=0.02, unit="1", scenario="auv/transition_leso_off.toml",
          measure=metric(_OFF, "error"), holds=_ERR_OFF[0], rule=_ERR_OFF[1],
          method="max abs attitude error (all three axes, true attitude) during 10-25 s, LESO off "
                 "(noise_seed 1); seed spread over noise_seed 1-5 in MEASURED "
                 "(auv.transition.error_leso_off.seed_spread).",
          why_not="the transition disturbance torque of the plant (plants_fmu/models/auv.py) was "
                  "sized from this LESO-off error (0.02 x k1 = 0.064 N m), so agreement here "
                  "checks nothing.",
          rule_changed="was 'in [0.01, 0.04]'; now the paper's one tolerance (issue 23).",
          calibrated=True),
    Claim(id="auv.transition.error_leso_on", kind="numeric",
          statement="the attitude-stabilization error with the LESO on is ± 0.005",
          source="Sec. 4.4, Fig. 11", paper=0.005, unit="1", scenario="auv/transition_leso_on.toml",
          measure=metric(_ON, "error"), holds=_ERR_ON[0], rule=_ERR_ON[1],
          method="same, LESO on (the disturbance was sized from the LESO-off error, not from this one).",
          rule_changed="was '< 0.5 x auv.transition.error_leso_off' (a ranking, now its own row "
                       "auv.transition.leso_on_smaller); now the paper's one tolerance (issue 23).",
          why_not="the measured LESO-on error lies outside 25 % of the paper's 0.005."),
    Claim(id="auv.transition.leso_on_smaller", kind="ranking",
          statement="[the error with the LESO on] is much smaller than with the LESO off",
          source="Sec. 4.4, Fig. 11", paper="much smaller (0.005 against 0.02)", unit="1",
          scenario="auv/transition_leso_on.toml", measure=metric(_ON, "error"),
          holds=lambda v, ctx: v is not None and ctx.metrics[_OFF].get("error") is not None
          and v < 0.5 * ctx.metrics[_OFF]["error"], rule="< 0.5 x the LESO-off error",
          method="max abs attitude error during 10-25 s, LESO on against LESO off."),
    Claim(id="auv.transition.more_energy", kind="ranking",
          statement="the input torque vibrated much more violently than when LESO is off, which "
                    "costs more energy",
          source="Sec. 4.4, Fig. 12", paper="more energy with the LESO on", unit="N^2 m^2 s",
          scenario="auv/transition_leso_on.toml", measure=metric(_ON, "torque_energy"),
          holds=lambda v, ctx: v is not None and ctx.metrics[_OFF].get("torque_energy") is not None
          and v > ctx.metrics[_OFF]["torque_energy"],
          rule="int |tau|^2 dt over 10-25 s, LESO on > LESO off (declared before its value was computed)",
          method="control_energy of the three torques over 10-25 s of each run (LESO-off value in MEASURED)."),
    Claim(id="auv.transition.non_constant_disturbance", kind="qualitative",
          statement="It is not a constant or harmonic disturbance, and cannot be measured.",
          source="Sec. 4.4, Fig. 13", paper="a non-constant disturbance estimate", unit="N.m",
          scenario="auv/transition_leso_on.toml", measure=metric(_ON, "d_e_peak_to_peak"),
          holds=lambda v, _: v is not None and v > 0.01,
          rule="peak-to-peak of the estimate d_e over 10-25 s > 0.01 N m (declared before its value "
               "was computed)",
          method="peak_to_peak of controller.d_e over 10-25 s, LESO on; the true torque's in MEASURED.",
          implied_by="our plant's transition torque (plants_fmu/models/auv.py) is a function of the "
                     "rotor tilt and forward speed, which ramp over 10-20 s by construction: the "
                     "disturbance is non-constant because the model was written so."),
]

MEASURED = [
    Measured(id="auv.transition.error_leso_off.seed_spread", what="LESO-off transition error: [min, max] "
             "over noise_seed 1-5 (the calibrated row's seed spread)", unit="1", scenario=f"{_OFF}.toml",
             measure=_seed_spread, method="max abs attitude error during 10-25 s of five loops of the run."),
    Measured(id="auv.transition.torque_energy.leso_off", what="torque energy, transition, LESO off",
             unit="N^2 m^2 s", scenario=f"{_OFF}.toml", measure=metric(_OFF, "torque_energy"),
             method="int |tau|^2 dt over 10-25 s."),
    Measured(id="auv.transition.d_peak_to_peak", what="true disturbance torque peak-to-peak, transition",
             unit="N.m", scenario=f"{_ON}.toml", measure=metric(_ON, "d_peak_to_peak"),
             method="peak_to_peak of plant.d over 10-25 s."),
    Measured(id="auv.tracking.phase_lag_s.leso_off", what="phase lag of pitch behind its reference, LESO off",
             unit="s", scenario="auv/tracking.toml", measure=metric("auv/tracking", "phase_lag_leso_off"),
             method="cross-correlation lag of the true pitch parameter behind xi_d,y over 15-55 s (two periods)."),
    *[Measured(id=f"auv.{key}.torque_rate_rms.{which}", what=f"torque rate RMS, {key}, LESO {which}",
               unit="N.m/s", scenario=f"auv/{scn}.toml", measure=metric(f"auv/{scn}", name), method=_VIOLENT)
      for key, scn, name, which in (("hover", "hover", "torque_rate_rms_leso_off", "off"),
                                    ("hover", "hover", "torque_rate_rms_leso_on", "on"),
                                    ("tracking", "tracking", "torque_rate_rms_leso_off", "off"),
                                    ("tracking", "tracking", "torque_rate_rms_leso_on", "on"),
                                    ("transition", "transition_leso_off", "torque_rate_rms", "off"),
                                    ("transition", "transition_leso_on", "torque_rate_rms", "on"))],
]


#: units of the metrics whose names do not end in one (report tables)
METRIC_UNITS = {"error*": "1", "torque_rate_rms*": "N m/s", "phase_lag*": "s", "torque_energy": "N^2 m^2 s",
                "d_e_peak_to_peak": "N m", "d_peak_to_peak": "N m", "applied_nm": "N m"}

_TITLES = {
    "auv/hover": "AUV hover stabilisation (paper C, Figs. 5-7): LESO off 0-30 s, on 30-70 s",
    "auv/tracking": "AUV attitude tracking (paper C, Figs. 8-10): LESO off 0-55 s, on 55-117 s",
    "auv/transition_leso_off": "AUV transition mode, LESO off (paper C, Figs. 11-13)",
    "auv/transition_leso_on": "AUV transition mode, LESO on (paper C, Figs. 11-13)",
}


def report_section(out_dir, results, metrics):
    """Markdown lines of the AUV part of the report: figures and metrics of each run."""
    out_dir = Path(out_dir)
    lines = refutation_lines("auv.") if any(k.startswith("auv/") for k in results) else []
    if "auv/transition_leso_off" in results and "auv/transition_leso_on" in results:
        series = []
        for stem, label in (("auv/transition_leso_off", "LESO off"), ("auv/transition_leso_on", "LESO on")):
            s = results[stem].signals
            for ax, name in ((1, "x"), (2, "y")):
                style = {"linestyle": "-" if label == "LESO on" else "--", "color": f"C{ax - 1}",
                         "marker": "o" if name == "x" else None, "markevery": 0.08, "markersize": 3}
                series.append((f"xi_{name}, {label}", s["time"], s[f"plant.xi_true[{ax}]"], style))
        overlay(series, out_dir / "auv_transition_compare.png",
                title="Transition mode (rotor tilt 0-60 deg during 10-20 s): attitude with and without the LESO",
                ylabel="Rodrigues parameter [1]", marks=(10.0, 20.0),
                options={"mark_labels": ["rotor tilt starts (10 s)", "rotor tilt ends (20 s)"],
                         "legend": "outside"})
        lines += ["## AUV transition mode: LESO on against off", "",
                  "![transition compare](auv_transition_compare.png)", ""]
    # in a fixed order (the runs of a reproduction finish in any order)
    for stem in [*_TITLES, *sorted(k for k in results if k not in _TITLES)]:
        if stem.startswith("auv/") and stem in results:
            lines += run_lines(_TITLES.get(stem, stem), stem, results[stem], metrics, units=METRIC_UNITS)
    return lines

