"""Paper C (quad tilt-rotor AUV): the ``auv.*`` claims and the AUV part of the report."""
from __future__ import annotations

from pathlib import Path

from ..claims import Claim, metric, within
from ..plots import overlay

CLAIMS = [
    Claim("auv.hover.error_leso_off", 0.02, "1", "auv/hover.toml", metric("auv/hover", "error_leso_off"),
          lambda v, _: v is not None and 0.01 <= v <= 0.04, "in [0.01, 0.04]",
          "max |xi_x|, |xi_y| of the plant's true attitude over 20-30 s (the paper plots its "
          "sensor); the steady value is d/k1 = 0.08/3.2 = 0.025."),
    Claim("auv.hover.error_leso_on", 0.0, "1", "auv/hover.toml", metric("auv/hover", "error_leso_on"),
          lambda v, _: v is not None and v < 0.002, "< 0.002",
          "max |xi_x|, |xi_y| of the true attitude over 60-70 s."),
    Claim("auv.hover.estimate_s", 3.0, "s", "auv/hover.toml", metric("auv/hover", "estimate_s"),
          lambda v, _: v is not None and v <= 3.0, "<= 3 s",
          "time after the switch-on at 30 s until d_e,x and d_e,y stay within 10 % of the "
          "disturbance torque the plant applies."),
    Claim("auv.hover.estimate_nm", 0.08, "N.m", "auv/hover.toml",
          metric("auv/hover", "estimate_nm"),
          lambda v, ctx: v is not None and all(
              within(e, a, 0.10) for e, a in zip(v, ctx.metrics["auv/hover"]["applied_nm"])),
          "within 10 % of the applied torque",
          "mean of d_e,x and d_e,y over 60-70 s, compared with the mean applied torque."),
    Claim("auv.tracking.phase_lag_s.leso_off", None, "s", "auv/tracking.toml",
          metric("auv/tracking", "phase_lag_leso_off"), lambda v, _: v is not None, "measured",
          "cross-correlation lag of the true pitch parameter behind xi_d,y over 15-55 s (two periods)."),
    Claim("auv.tracking.phase_lag_s.leso_on", None, "s", "auv/tracking.toml",
          metric("auv/tracking", "phase_lag_leso_on"),
          lambda v, ctx: v is not None and ctx.claims["auv.tracking.phase_lag_s.leso_off"] is not None
          and v < ctx.claims["auv.tracking.phase_lag_s.leso_off"], "< the LESO-off lag",
          "same, over 75-115 s (the LESO switched on at 55 s)."),
    Claim("auv.transition.error_leso_off", 0.02, "1", "auv/transition_leso_off.toml",
          metric("auv/transition_leso_off", "error"), lambda v, _: v is not None, "measured",
          "max abs attitude error (all three axes, true attitude) during 10-25 s, LESO off."),
    Claim("auv.transition.error_leso_on", 0.005, "1", "auv/transition_leso_on.toml",
          metric("auv/transition_leso_on", "error"),
          lambda v, ctx: v is not None and ctx.claims["auv.transition.error_leso_off"] is not None
          and v < 0.5 * ctx.claims["auv.transition.error_leso_off"], "< 0.5 x auv.transition.error_leso_off",
          "same, LESO on."),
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
                series.append((f"xi_{name}, {label}", s["time"], s[f"plant.xi_true[{ax}]"]))
        overlay(series, out_dir / "auv_transition_compare.png",
                title="Transition mode (rotor tilt 0-60 deg during 10-20 s): attitude with and without the LESO",
                ylabel="Rodrigues parameter [1]", marks=(10.0, 20.0))
        lines += ["## AUV transition mode: LESO on against off", "",
                  "![transition compare](auv_transition_compare.png)", ""]
    for stem, res in results.items():
        if not stem.startswith("auv/"):
            continue
        lines += [f"## {_TITLES.get(stem, stem)}", "",
                  f"Scenario `{res.scenario.path.name}`, {res.steps_done} steps, "
                  f"coupling {res.coupling}, {res.wall_time:.2f} s wall.", ""]
        if metrics.get(stem):
            lines += ["| metric | value |", "|---|---|"]
            for k, v in metrics[stem].items():
                lines.append(f"| {k} | {_fmt(v)} |")
            lines.append("")
        for spec in res.scenario.figures:
            lines += [f"![{spec['name']}]({stem}/{spec['name']}.png)", ""]
    return lines


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:.5g}" if isinstance(v, float) else str(v)
