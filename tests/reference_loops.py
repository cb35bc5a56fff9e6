"""Monolithic reference loops: the same pure algorithms as the FMUs, with no FMI at all.

Used by the equivalence tests (an orchestrated run must equal these to 1e-9) and by the
benchmark (the FMI-boundary overhead is orchestrated / monolithic). Each loop reads its
parameters from the scenario (the values the FMUs receive, else the FMUs' declared
defaults), so it does not repeat any default.
"""
from __future__ import annotations

import re

import numpy as np

from controllers_fmu.adrc.attitude import RodriguesBacksteppingController, SinusoidalAttitudeReference
from plants_fmu.models.auv import AuvAttitudePlant, AuvParameters

_VEC = re.compile(r"^(.*)\[(\d+)\]$")
METHODS = ("zoh_current", "forward_euler", "backward_euler")


def _typed(var, value):
    if var.type == "Real":
        return float(value)
    if var.type == "Integer":
        return int(value)
    if var.type == "Boolean":
        return value if isinstance(value, bool) else str(value).lower() == "true"
    return value


def component_values(comp):
    """``{name: value}`` of every parameter and input start; vectors as lists."""
    out = {}
    for name, var in comp.variables.items():
        if var.causality not in ("parameter", "input"):
            continue
        value = comp.parameters.get(name, comp.inputs.get(name, var.start))
        value = _typed(var, value)
        m = _VEC.match(name)
        if m:
            out.setdefault(m.group(1), {})[int(m.group(2))] = value
        else:
            out[name] = value
    return {k: [v[i] for i in sorted(v)] if isinstance(v, dict) else v for k, v in out.items()}


def auv_loop(scenario, coupling="gauss-seidel"):
    """The AUV controller + plant of ``scenario`` stepped in a plain loop.

    Returns a dict with ``time``, ``xi_true``, ``xi``, ``omega_true``, ``d``, ``tau``, ``d_e``
    (the signals the AUV scenarios record; rows at every base step,
    as the master records them).
    """
    c = component_values(scenario.component("controller"))
    p = component_values(scenario.component("plant"))
    ctrl = RodriguesBacksteppingController(
        J=c["J"], I_A=c["I_A"], D_lin=c["D_lin"], D_quad=c["D_quad"], k1=c["k1"], k2=c["k2"],
        omega_o=c["omega_o"], Ts=c["Ts"], tau_max=c["tau_max"], method=METHODS[c["method"]])
    ref = SinusoidalAttitudeReference(amplitude=c["ref_amplitude"], frequency=c["ref_frequency"],
                                      phase=c["ref_phase"])
    fields = {f: p[f] for f in AuvParameters.__dataclass_fields__}
    params = AuvParameters(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
    plant = AuvAttitudePlant(params=params, xi0=p["xi0"], omega0=p["omega0"],
                             dt_internal=p["dt_internal"], t0=scenario.start)
    leso = c["leso_on"]
    d_ext = p["d_ext"]
    events = {ev.step: ev.value for ev in scenario.events if ev.variable == "leso_on"}
    n = scenario.n_steps
    base = scenario.base_step
    rc = scenario.component("controller").ratio
    rp = scenario.component("plant").ratio
    # the signals the AUV scenarios record: time, xi_true, xi, omega_true, d, tau, d_e
    rows = np.empty((n + 1, 19))
    # multi-rate semantics (cosim.engine.run.run): "latest" outputs are those of a component's
    # last step; "published" ones are its outputs at its last communication point <= t_j.
    # Rows record published outputs; Gauss-Seidel inputs read the latest, Jacobi inputs the
    # published ones.
    plant_latest = plant_pub = plant.outputs()[:5]  # xi_m, om_m, xi_true, om_true, d
    tau = [0.0, 0.0, 0.0]
    d_e = [0.0, 0.0, 0.0]
    tau_pub, d_e_pub = tau, d_e
    gauss_seidel = coupling == "gauss-seidel"
    for j in range(n + 1):
        t = scenario.start + j * base
        leso = events.get(j, leso)
        if j % rc == 0:  # the controller's step that ends at t_j has ended
            tau_pub, d_e_pub = list(tau), list(d_e)
        if j % rp == 0:
            plant_pub = plant_latest
        xi_m, om_m, xi_true, om_true, d = plant_pub
        rows[j] = (t, *xi_true, *xi_m, *om_true, *d, *tau_pub, *d_e_pub)
        if j == n:
            break
        if j % rc == 0:
            xi_in, om_in = (plant_latest if gauss_seidel else plant_pub)[:2]
            xi_d, omega_d, omega_dot_d = ref.evaluate(t)
            tau = list(ctrl.step(xi_in, om_in, xi_d, omega_d, omega_dot_d, leso))
            d_e = list(ctrl.d_e)
        if j % rp == 0:
            plant.step(t, rp * base, tau if gauss_seidel else tau_pub, d_ext)
            plant_latest = plant.outputs()[:5]
    return {"time": rows[:, 0], "xi_true": rows[:, 1:4], "xi": rows[:, 4:7], "omega_true": rows[:, 7:10],
            "d": rows[:, 10:13], "tau": rows[:, 13:16], "d_e": rows[:, 16:19]}
