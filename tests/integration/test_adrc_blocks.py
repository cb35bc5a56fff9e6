"""The general ADRC blocks as FMUs: on the two new plants, and in place of paper B's JointADRC."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import cosim

ROOT = Path(__file__).resolve().parents[2] / "scenarios"


def _short(scn, stop):
    n = round((stop - scn.start) / scn.base_step)
    return dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)


def test_linear_adrc_in_place_of_joint_adrc_gives_the_same_run(fmu_dir):
    """Paper B's E1 with LinearADRC (explicit gains, error on y, backward Euler, qd_dot fed
    forward) equals the run with JointADRC: the structure is the same, so u must be too."""
    runs = {}
    for key, path in (("joint", ROOT / "manipulator" / "e1_adrc.toml"),
                      ("block", ROOT / "blocks" / "manipulator_e1_linear_adrc.toml")):
        runs[key] = cosim.run(_short(cosim.load_scenario(path, fmu_dir=fmu_dir), 3.3)).signals
    for name in ("joint1.u", "joint2.u", "joint1.f_hat", "joint2.f_hat", "plant.x", "plant.y"):
        a, b = runs["joint"][name], runs["block"][name]
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(a))), name
    assert np.ptp(runs["block"]["joint1.u"]) > 1.0  # the arm moved


#: what the README ("A worked example") and the scenarios' comments say, at their precision:
#: (metric, value as printed, digits after the point it is printed with)
DOCUMENTED = {
    "dc_motor_speed": [("settling_s", 0.17, 2), ("settling_s", 0.173, 3),  # "settles ... in 0.17 s"
                       ("load_error_peak", 2.7, 1),                         # "costs 2.7 rad/s for a moment"
                       ("load_error_final", 5e-4, 4)],                      # "nothing 0.4 s later (5e-4 rad/s)"
    "mass_spring_damper_position": [("settling_s", 1.035, 3),                          # "settles ... in 1.035 s"
                                    ("disturbance_error_peak_m", 0.012, 3),             # "costs 12 mm"
                                    ("disturbance_error_final_m", 1e-5, 5)],            # "removed to 1e-5 m"
}


@pytest.mark.parametrize("scenario", sorted(DOCUMENTED))
def test_blocks_on_plants_no_paper_covers_give_the_documented_numbers(scenario, fmu_dir):
    res = cosim.run(cosim.load_scenario(ROOT / "blocks" / f"{scenario}.toml", fmu_dir=fmu_dir))
    assert res.completed
    for name, value, digits in DOCUMENTED[scenario]:
        assert round(res.metrics[name], digits) == pytest.approx(value), (name, res.metrics[name])
    final = res.metrics.get("load_error_final", res.metrics.get("disturbance_error_final_m"))
    peak = res.metrics.get("load_error_peak", res.metrics.get("disturbance_error_peak_m"))
    assert final < 1e-3 * peak  # the disturbance was felt, then removed


def test_the_nominal_settling_times_of_the_docs_are_4_and_6_over_omega_c():
    """README: "2 % settling takes about 4/omega_c (order 1) or 6/omega_c (order 2)" of the
    ideal loop (s + omega_c)^n; measured on its step response (3.91 and 5.83 exactly)."""
    from scipy.signal import lti, step

    for n, nominal in ((1, 4.0), (2, 6.0)):
        t = np.linspace(0.0, 20.0, 200001)
        _, y = step(lti([1.0], np.poly([-1.0] * n)), T=t)
        outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
        assert round(t[outside[-1] + 1]) == nominal


def test_manual_mode_and_bumpless_return_through_the_fmu(fmu_dir, write_scenario):
    """enable = false for 0.3-0.6 s: u equals u_track; at the switch back u does not jump."""
    text = (ROOT / "blocks" / "dc_motor_speed.toml").read_text()
    text = text.replace('set = { "plant.tau_L" = 0.01 }',
                        'set = { "plant.tau_L" = 0.01 }\n[[events]]\nat = 0.3\n'
                        'set = { "controller.enable" = false, "controller.u_track" = 5.0 }\n'
                        '[[events]]\nat = 0.6\nset = { "controller.enable" = true }')
    res = cosim.run(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir))
    t, u = res.signals["time"], res.signals["controller.u"]
    manual = (t > 0.301) & (t < 0.6)
    assert np.all(u[manual] == 5.0)
    k = np.searchsorted(t, 0.6)
    jumps = np.abs(np.diff(u[k - 2:k + 3]))
    assert jumps.max() < 0.05, jumps  # bumpless: the first automatic sample continues from 5 V


def _replayed(rows, design, retune_at, retuned):
    """The pure LinearADRC fed the run's own measurements: u after each sample, retuned to
    ``retuned`` at sample ``retune_at`` (what the FMU documents)."""
    from controllers_fmu.adrc.linear_adrc import LinearADRC, LinearADRCDesign

    block = LinearADRC(LinearADRCDesign(**design))
    out = []
    for k, (t, y) in enumerate(zip(rows["time"][:-1], rows["plant.omega"][:-1])):
        if k == retune_at:
            block.retune(LinearADRCDesign(**(design | retuned)))
        out.append(block.step(200.0 if t >= 0.05 - 1e-9 else 0.0, y))
    return np.array(out)


@pytest.mark.parametrize("event, retuned", [
    ('"controller.omega_c" = 80.0, "controller.k_eso" = 3.0', dict(omega_c=80.0, omega_o=240.0)),
    ('"controller.omega_o" = 100.0', dict(omega_o=100.0)),
    ('"controller.b0" = 900.0, "controller.u_max" = 6.0', dict(b0=900.0, u_max=6.0)),
])
def test_a_retune_by_event_takes_effect_at_the_next_sample_with_the_state_kept(fmu_dir, write_scenario,
                                                                               event, retuned):
    """An event at 0.3 s sets tunable parameters of the DC motor's LinearADRC: the FMU's u
    equals the pure block fed the same measurements and retuned at that sample (observer
    state, limiter memory and modes kept; LinearADRC.retune), and differs from no retune."""
    text = (ROOT / "blocks" / "dc_motor_speed.toml").read_text()
    text = text.replace('set = { "plant.tau_L" = 0.01 }',
                        f'set = {{ "plant.tau_L" = 0.01 }}\n[[events]]\nat = 0.3\nset = {{ {event} }}')
    rows = cosim.run(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)).signals
    design = dict(order=1, b0=1250.0, omega_c=40.0, omega_o=200.0, Ts=0.001, u_min=-24.0, u_max=24.0)
    k_event = int(np.searchsorted(rows["time"], 0.3 - 1e-9))
    replay = _replayed(rows, design, k_event, retuned)
    np.testing.assert_allclose(rows["controller.u"][1:], replay, rtol=0, atol=1e-9)
    unretuned = _replayed(rows, design, -1, {})
    assert np.max(np.abs(replay[k_event:] - unretuned[k_event:])) > 1e-3
    assert np.array_equal(replay[:k_event], unretuned[:k_event])


def test_a_retune_the_design_refuses_fails_the_step_naming_it(fmu_dir, write_scenario):
    text = (ROOT / "blocks" / "dc_motor_speed.toml").read_text()
    text = text.replace('set = { "plant.tau_L" = 0.01 }',
                        'set = { "plant.tau_L" = 0.01 }\n[[events]]\nat = 0.3\nset = { "controller.b0" = 0.0 }')
    from cosim.errors import RunFault

    with pytest.raises(RunFault, match=r"t = 0\.3 s .*controller: .*b0 must be nonzero"):
        cosim.run(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir))


@pytest.mark.parametrize("sample_order, retune", [(0, False), (1, False), (1, True)])
def test_nonlinear_adrc_fmu_runs_the_sample_order_and_retune_it_documents(fmu_dir, write_scenario,
                                                                          sample_order, retune):
    """NonlinearADRC (order 1) on the DC motor: the FMU's u equals the pure block fed the run's
    own measurements, in the sample order its parameter names (1: Han's), retuned (b0, beta,
    k1) by an event at 0.3 s at that sample."""
    from controllers_fmu.adrc.nonlinear_adrc import NonlinearADRC, NonlinearADRCDesign

    settings = dict(order=1, b0=1250.0, h=0.001, beta=(400.0, 40000.0), k=(40.0,), alpha=(0.75,),
                    delta=0.5, u_min=-24.0, u_max=24.0)
    text = (ROOT / "blocks" / "dc_motor_speed.toml").read_text().replace(
        'fmu = "LinearADRC"', 'fmu = "NonlinearADRC"').replace(
        "parameters = { order = 1, b0 = 1250.0, omega_c = 40.0, k_eso = 5.0, Ts = 0.001, u_min = -24.0, u_max = 24.0 }",
        "parameters = { order = 1, b0 = 1250.0, Ts = 0.001, beta1 = 400.0, beta2 = 40000.0, k1 = 40.0, alpha1 = 0.75, "
        f"delta = 0.5, u_min = -24.0, u_max = 24.0, sample_order = {sample_order} }}")
    text = text.replace('signals = ["plant.omega", "plant.i", "controller.u", "controller.e", "controller.f_hat"]',
                        'signals = ["plant.omega", "controller.u"]').split("[[metrics]]")[0]
    if retune:
        text = text.replace('set = { "plant.tau_L" = 0.01 }', 'set = { "plant.tau_L" = 0.01 }\n[[events]]\nat = 0.3\n'
                            'set = { "controller.b0" = 900.0, "controller.beta1" = 300.0, "controller.k1" = 60.0 }')
    rows = cosim.run(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)).signals
    order = ("control_first", "han")[sample_order]
    block = NonlinearADRC(NonlinearADRCDesign(sample_order=order, **settings))
    k_event = int(np.searchsorted(rows["time"], 0.3 - 1e-9))
    replay = []
    for k, (t, y) in enumerate(zip(rows["time"][:-1], rows["plant.omega"][:-1])):
        if retune and k == k_event:
            block.retune(NonlinearADRCDesign(sample_order=order, **(settings | dict(b0=900.0, beta=(300.0, 40000.0),
                                                                                   k=(60.0,)))))
        replay.append(block.step(200.0 if t >= 0.05 - 1e-9 else 0.0, y))
    np.testing.assert_allclose(rows["controller.u"][1:], replay, rtol=0, atol=1e-9)
    assert np.ptp(rows["plant.omega"]) > 100.0  # the motor ran
