"""The regression test of docs/testing.md: the paper C hover loop with a faster observer."""
import numpy as np
from cosim.locations import scenario_root

HOVER = scenario_root() / "auv" / "hover.toml"   # or the path of your own scenario

def test_a_faster_observer_estimates_the_weight_sooner(cosim_run):
    nominal = cosim_run(HOVER)
    fast = cosim_run(HOVER, set={"controller.omega_o": 3.0})     # 1.5 rad/s in the paper
    assert fast.metrics["estimate_s"] < 0.6 * nominal.metrics["estimate_s"]
    assert fast.metrics["error_leso_on"] < 0.002

def test_the_torque_stays_small(cosim_run):
    run = cosim_run(HOVER, set={"controller.k1": 4.0})
    assert np.max(np.abs(run["controller.tau[1]"])) < 0.2        # N.m
