"""Monolithic reference loops of the AGV scenarios: the same pure algorithms as the FMUs, no FMI.

An orchestrated run must equal these to 1e-9 (tests/integration/test_agv.py). Each loop
reads its parameters from the scenario (the values the FMUs receive, else the FMUs'
declared defaults), exactly as :mod:`reference_loops` does for the AUV.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from controllers_fmu.adrc.agv_control import ProportionalSpeedController, SteeringADRC
from controllers_fmu.adrc.agv_guidance import CircleTrajectory, FigureEightTrajectory, KinematicGuidance
from plants_fmu.models.agv import AgvParameters, AgvPlant, SteeringTestParameters, SteeringTestPlant
from plants_fmu.models.agv_paper import PaperAgvModel, PaperAgvParameters
from reference_loops import component_values


def make_guidance(v):
    if v["trajectory"] == 0:
        traj = FigureEightTrajectory(amplitude=v["amplitude"], period=v["period"], center=(v["X_c"], v["Y_c"]))
    else:
        traj = CircleTrajectory(radius=v["amplitude"], period=v["period"], center=(v["X_c"], v["Y_c"]),
                                phase=v["phase"])
    return KinematicGuidance(trajectory=traj, k1=v["k1"], k2=v["k2"])


def make_steering(v):
    opts = {k: v[k] for k in ("fixed_poles", "p0", "p_min", "delta", "p_final", "r_start", "rate")}
    return SteeringADRC(observer=v["observer"], b0=v["b0"], Ts=v["Ts"], q1=v["q1"], q2=v["q2"], r=v["r"],
                        lq_b0T=v["lq_b0T"], u_max=v["u_max"], pi_on=v["pi_on"], pi_kp=v["pi_kp"],
                        pi_ki=v["pi_ki"], observer_options=opts)


def make_agv(v, t0):
    fields = {f.name: v[f.name] for f in dataclasses.fields(AgvParameters)}
    return AgvPlant(params=AgvParameters(**fields), X0=v["X0"], Y0=v["Y0"], theta0=v["theta0"], V0=v["V0"],
                    omega0=v["omega0"], dt_internal=v["dt_internal"], t0=t0)


def make_test_plant(v, t0):
    fields = {f.name: v[f.name] for f in dataclasses.fields(SteeringTestParameters)}
    return SteeringTestPlant(params=SteeringTestParameters(**fields), theta0=v["theta0"],
                             omega0=v["omega0"], dt_internal=v["dt_internal"], t0=t0)


def make_paper_plant(v, t0):
    fields = {f.name: v[f.name] for f in dataclasses.fields(PaperAgvParameters)}
    return PaperAgvModel(params=PaperAgvParameters(**fields), X0=v["X0"], Y0=v["Y0"], theta0=v["theta0"],
                         omega0=v["omega0"], V0=v["V0"], dt_internal=v["dt_internal"], t0=t0)


class _PaperCascadePlant:
    """PaperAgvModel behind the AgvPlant calls of :func:`cascade_loop` (steer reads theta_meas)."""

    def __init__(self, v, t0):
        self.model = make_paper_plant(v, t0)

    @property
    def state(self):
        s = self.model.state
        return np.array([s[0], s[1], s[2], s[4]])

    @property
    def theta_meas(self):
        return self.model.theta_meas

    def step(self, t, h, u_V, u, _F_ext, f_ext):
        self.model.step(t, h, u_V, u, f_ext)


class _PaperSteeringPlant:
    """PaperAgvModel behind the SteeringTestPlant calls of :func:`steering_loops`."""

    def __init__(self, v, t0):
        self.model = make_paper_plant(v, t0)

    theta = property(lambda self: float(self.model.state[2]))
    theta_meas = property(lambda self: self.model.theta_meas)
    f_total = property(lambda self: self.model.f_total)

    def step(self, t, h, u, f_ext):
        self.model.step(t, h, 0.0, u, f_ext)


def _is_paper_plant(comp):
    return comp.model_identifier == "AgvPaperPlant"


def cascade_loop(scenario, coupling="gauss-seidel"):
    """guidance -> speed -> steer -> plant of an AGV tracking scenario, in a plain loop.

    Returns ``{"time", "X", "Y", "theta", "u_V", "u", "e_pos"}``, one row per base step as
    the master records them (plant values at t_j, controller outputs of the step at t_(j-1)).
    """
    names = ("guidance", "speed", "steer", "plant")
    vals = {n: component_values(scenario.component(n)) for n in names}
    ratios = {n: scenario.component(n).ratio for n in names}
    assert set(ratios.values()) == {1}, "the reference loop assumes one base step per component step"
    g = make_guidance(vals["guidance"])
    sp = ProportionalSpeedController(k=vals["speed"]["k"], u_max=vals["speed"]["u_max"])
    st = make_steering(vals["steer"])
    if _is_paper_plant(scenario.component("plant")):
        plant = _PaperCascadePlant(vals["plant"], scenario.start)
        F_ext, f_ext = 0.0, vals["plant"]["f_ext"]
    else:
        plant = make_agv(vals["plant"], scenario.start)
        F_ext, f_ext = vals["plant"]["F_ext"], vals["plant"]["f_ext"]
    n, h = scenario.n_steps, scenario.base_step
    rows = np.empty((n + 1, 7))
    theta_d = V_d = u_V = u = e_pos = 0.0
    for j in range(n + 1):
        t = scenario.start + j * h
        X, Y, th, V = (float(x) for x in plant.state[:4])
        th_m = getattr(plant, "theta_meas", th)
        rows[j] = (t, X, Y, th, u_V, u, e_pos)
        if j == n:
            break
        old_theta_d, old_V_d, old_u_V, old_u = theta_d, V_d, u_V, u
        theta_d, V_d = g.step(t, X, Y, th)
        e_pos = g.e_pos
        if coupling == "gauss-seidel":
            u_V = sp.step(V_d, V)
            u = st.step(theta_d, th_m)
            plant.step(t, h, u_V, u, F_ext, f_ext)
        else:
            u_V = sp.step(old_V_d, V)
            u = st.step(old_theta_d, th_m)
            plant.step(t, h, old_u_V, old_u, F_ext, f_ext)
    return {"time": rows[:, 0], "X": rows[:, 1], "Y": rows[:, 2], "theta": rows[:, 3],
            "u_V": rows[:, 4], "u": rows[:, 5], "e_pos": rows[:, 6]}


def steering_loops(scenario, coupling="gauss-seidel"):
    """Every ``ctrl_<tag>`` + ``plant_<tag>`` pair of an ESO-test/step scenario, in plain loops.

    Returns ``{tag: {"time", "theta", "u", "x_hat" (n+1, 3), "f_total"}}``.
    """
    tags = [c.name[len("ctrl_"):] for c in scenario.components if c.name.startswith("ctrl_")]
    out = {}
    n, h = scenario.n_steps, scenario.base_step
    for tag in tags:
        cv = component_values(scenario.component(f"ctrl_{tag}"))
        pv = component_values(scenario.component(f"plant_{tag}"))
        ctrl = make_steering(cv)
        comp = scenario.component(f"plant_{tag}")
        plant = (_PaperSteeringPlant(pv, scenario.start) if _is_paper_plant(comp)
                 else make_test_plant(pv, scenario.start))
        ref = cv["theta_ref"]
        f_ext = pv["f_ext"]
        rows = np.empty((n + 1, 7))
        u = 0.0
        x_hat = [0.0, 0.0, 0.0]
        for j in range(n + 1):
            t = scenario.start + j * h
            rows[j] = (t, plant.theta, u, *x_hat, plant.f_total)
            if j == n:
                break
            old_u = u
            u = ctrl.step(ref, getattr(plant, "theta_meas", plant.theta))
            x_hat = ctrl.x_hat.tolist()
            plant.step(t, h, u if coupling == "gauss-seidel" else old_u, f_ext)
        out[tag] = {"time": rows[:, 0], "theta": rows[:, 1], "u": rows[:, 2], "x_hat": rows[:, 3:6],
                    "f_total": rows[:, 6]}
    return out
