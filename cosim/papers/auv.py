r"""Paper C (quad tilt-rotor AUV): the ``auv.*`` claims, the measured rows, the ``rate_rms``
metric kind and the AUV part of the report.

``rate_rms``
    ``signals = [s_1, ...]``, ``window``: :math:`\sqrt{\operatorname{mean}_{i,k}
    ((s_i(t_{k+1}) - s_i(t_k))/(t_{k+1} - t_k))^2}` over the samples in the window and all
    signals: how fast a signal moves (the paper's "more violent" control torque).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..claims import Claim, Measured, metric, within
from ..metrics import register_kind
from ..plots import overlay
from ._sections import run_lines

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


def _more_violent(on, off):
    """``measure``: torque-rate RMS with the LESO on over that with it off."""
    def measure(ms):
        a, b = ms[on[0]][on[1]], ms[off[0]][off[1]]
        return None if a is None or not b else a / b
    return measure


def _more_by_a_quarter(v, _):
    return v is not None and v >= 1.25


_VIOLENT = "RMS of d tau/dt (all three axes, 0.01 s samples of the controller's torque)"

CLAIMS = [
    Claim(id="auv.hover.error_leso_off",
          statement="the disturbances lead to an attitude-stabilization error of 0.02 of the x and y axes",
          source="Sec. 5.1, Fig. 5", paper=0.02, unit="1", scenario="auv/hover.toml",
          measure=metric("auv/hover", "error_leso_off"),
          holds=lambda v, _: v is not None and 0.01 <= v <= 0.04, rule="in [0.01, 0.04]",
          method="max |xi_x|, |xi_y| of the plant's true attitude over 20-30 s (the paper plots its "
                 "sensor); the steady value is d/k1 = 0.08/3.2 = 0.025."),
    Claim(id="auv.hover.error_leso_on",
          statement="with this compensation, the attitude-stabilization error is eliminated",
          source="Sec. 5.1, Fig. 5", paper=0.0, unit="1", scenario="auv/hover.toml",
          measure=metric("auv/hover", "error_leso_on"),
          holds=lambda v, _: v is not None and v < 0.002, rule="< 0.002 (a tenth of the LESO-off error)",
          method="max |xi_x|, |xi_y| of the true attitude over 60-70 s."),
    Claim(id="auv.hover.estimate_s", statement="When the LESO is on, the disturbance is estimated within 3 s",
          source="Sec. 5.1, Fig. 7", paper=3.0, unit="s", scenario="auv/hover.toml",
          measure=metric("auv/hover", "estimate_s"),
          holds=lambda v, _: v is not None and v <= 3.0, rule="<= 3 s",
          method="time after the switch-on at 30 s until d_e,x and d_e,y stay within 10 % of the "
                 "disturbance torque the plant applies."),
    Claim(id="auv.hover.estimate_nm",
          statement="the estimation of the disturbance is stable and near the true value of the added torque",
          source="Sec. 5.1, Fig. 7", paper=0.08, unit="N.m", scenario="auv/hover.toml",
          measure=metric("auv/hover", "estimate_nm"),
          holds=lambda v, ctx: v is not None and all(
              within(e, a, 0.10) for e, a in zip(v, ctx.metrics["auv/hover"]["applied_nm"])),
          rule="within 10 % of the applied torque",
          method="mean of d_e,x and d_e,y over 60-70 s, compared with the mean applied torque."),
    Claim(id="auv.hover.torque_violence",
          statement="control inputs become more violent when the LESO is on",
          source="Sec. 5.1, Fig. 6", paper="more violent with the LESO on", unit="1", scenario="auv/hover.toml",
          measure=_more_violent(("auv/hover", "torque_rate_rms_leso_on"), ("auv/hover", "torque_rate_rms_leso_off")),
          holds=_more_by_a_quarter, rule=">= 1.25 (visibly more violent)",
          method=f"{_VIOLENT} over 60-70 s (LESO on) divided by that over 20-30 s (LESO off).",
          why_not=("the torque's rate is set by the sensor noise (attitude and gyro measurements) fed through the controller: 0.40 N m/s with the LESO off and on alike, and below 1e-15 N m/s in both phases of a hover re-run without the noise (xi_noise_std = omega_noise_std = 0); the LESO's estimate d_e, with omega_o = 1.5 rad/s, moves at 6e-5 N m/s RMS over the same window, so it adds almost nothing (re-run: rate RMS of d_e against that of tau).")),
    Claim(id="auv.tracking.phase_lag_s.leso_on",
          statement="the attitude tracking had a small phase delay, and when the LESO was on, the "
                    "delay was significantly reduced",
          source="Sec. 5.2, Fig. 8", paper="reduced", unit="s", scenario="auv/tracking.toml",
          measure=metric("auv/tracking", "phase_lag_leso_on"),
          holds=lambda v, ctx: v is not None and ctx.metrics["auv/tracking"]["phase_lag_leso_off"] is not None
          and v < ctx.metrics["auv/tracking"]["phase_lag_leso_off"], rule="< the LESO-off lag",
          method="cross-correlation lag of the true pitch parameter behind xi_d,y over 75-115 s "
                 "(the LESO switched on at 55 s), against the same over 15-55 s."),
    Claim(id="auv.tracking.torque_violence",
          statement="Figure 9 shows the control torque (LESO off 0-55 s, on 55-117 s); the "
                    "paper's conclusion: input torque vibration costs significant amounts of energy",
          source="Sec. 5.2, Fig. 9; Sec. 6", paper="more violent with the LESO on", unit="1",
          scenario="auv/tracking.toml",
          measure=_more_violent(("auv/tracking", "torque_rate_rms_leso_on"),
                                ("auv/tracking", "torque_rate_rms_leso_off")),
          holds=_more_by_a_quarter, rule=">= 1.25 (visibly more violent)",
          method=f"{_VIOLENT} over 75-115 s (LESO on) divided by that over 15-55 s (LESO off).",
          why_not=("the torque's rate is set by the sensor noise (attitude and gyro measurements) fed through the controller: 0.40 N m/s with the LESO off and on alike, and below 1e-15 N m/s in both phases of a hover re-run without the noise (xi_noise_std = omega_noise_std = 0); the LESO's estimate d_e, with omega_o = 1.5 rad/s, moves at 5e-4 N m/s RMS over the same window, so it adds almost nothing (re-run: rate RMS of d_e against that of tau).")),
    Claim(id="auv.transition.error_leso_off",
          statement="the attitude-stabilization error with the LESO on is ± 0.005, which is much "
                    "smaller than with the LESO off, which is ± 0.02",
          source="Sec. 5.3, Fig. 11", paper=0.02, unit="1", scenario="auv/transition_leso_off.toml",
          measure=metric("auv/transition_leso_off", "error"),
          holds=lambda v, _: v is not None and 0.01 <= v <= 0.04, rule="in [0.01, 0.04]",
          method="max abs attitude error (all three axes, true attitude) during 10-25 s, LESO off.",
          why_not="the transition disturbance torque of the plant (plants_fmu/models/auv.py) was "
                  "sized from this LESO-off error (0.02 x k1 = 0.064 N m), so agreement here "
                  "checks nothing.",
          calibrated=True),
    Claim(id="auv.transition.error_leso_on", statement="the attitude-stabilization error with the LESO on is ± 0.005",
          source="Sec. 5.3, Fig. 11", paper=0.005, unit="1", scenario="auv/transition_leso_on.toml",
          measure=metric("auv/transition_leso_on", "error"),
          holds=lambda v, ctx: v is not None and ctx.claims.get("auv.transition.error_leso_off") is not None
          and v < 0.5 * ctx.claims["auv.transition.error_leso_off"], rule="< 0.5 x auv.transition.error_leso_off",
          method="same, LESO on (the disturbance was sized from the LESO-off error, not from this one)."),
    Claim(id="auv.transition.torque_violence",
          statement="the input torque vibrated much more violently than when LESO is off, which "
                    "costs more energy",
          source="Sec. 5.3, Fig. 12", paper="more violent with the LESO on", unit="1",
          scenario="auv/transition_leso_on.toml",
          measure=_more_violent(("auv/transition_leso_on", "torque_rate_rms"),
                                ("auv/transition_leso_off", "torque_rate_rms")),
          holds=_more_by_a_quarter, rule=">= 1.25 (visibly more violent)",
          method=f"{_VIOLENT} over 10-25 s of the LESO-on run divided by that of the LESO-off run.",
          why_not=("the torque's rate is set by the sensor noise (attitude and gyro measurements) fed through the controller: 0.40 N m/s with the LESO off and on alike, and below 1e-15 N m/s in both phases of a hover re-run without the noise (xi_noise_std = omega_noise_std = 0); the LESO's estimate d_e, with omega_o = 1.5 rad/s, moves at 3.7e-3 N m/s RMS over the same window, so it adds almost nothing (re-run: rate RMS of d_e against that of tau).")),
]

MEASURED = [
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


_TITLES = {
    "auv/hover": "AUV hover stabilisation (paper C, Figs. 5-7): LESO off 0-30 s, on 30-70 s",
    "auv/tracking": "AUV attitude tracking (paper C, Figs. 8-10): LESO off 0-55 s, on 55-117 s",
    "auv/transition_leso_off": "AUV transition mode, LESO off (paper C, Figs. 11-13)",
    "auv/transition_leso_on": "AUV transition mode, LESO on (paper C, Figs. 11-13)",
}


def report_section(out_dir, results, metrics):
    """Markdown lines of the AUV part of the report: figures and metrics of each run."""
    out_dir = Path(out_dir)
    lines = []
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
    for stem, res in results.items():
        if stem.startswith("auv/"):
            lines += run_lines(_TITLES.get(stem, stem), stem, res, metrics)
    return lines

