"""MeasuredErrorPD: u_bar = kp (r - y) + kd (r_dot - x_hat2) (paper B, eq. 21)."""
from __future__ import annotations

import pytest

from controllers_fmu.adrc.feedback import PD, MeasuredErrorPD


@pytest.mark.parametrize("r, r_dot, y, x", [(1.0, 0.5, 0.25, (9.0, 0.125, 3.0)), (-2.0, 0.0, 1.0, (0.0, -1.0, 0.0))])
def test_law_uses_the_measured_output_and_the_estimated_rate(r, r_dot, y, x):
    law = MeasuredErrorPD(kp=150.0, kd=4.0)
    law.y = y
    assert law(r, r_dot, x) == 150.0 * (r - y) + 4.0 * (r_dot - x[1])


def test_with_y_equal_to_the_estimate_it_is_the_pd_law():
    law, pd = MeasuredErrorPD(kp=3.0, kd=2.0), PD(kp=3.0, kd=2.0)
    law.y = 0.75
    assert law(1.0, 0.5, (0.75, 0.25)) == pd(1.0 - 0.75, 0.5 - 0.25)


@pytest.mark.parametrize("gains, name", [({"kp": -1.0}, "kp"), ({"kp": 1.0, "kd": float("nan")}, "kd")])
def test_bad_gains_are_refused_like_pd(gains, name):
    with pytest.raises(ValueError, match=name):
        MeasuredErrorPD(**gains)
    with pytest.raises(ValueError, match=name):
        PD(**gains)
