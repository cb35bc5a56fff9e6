"""The wall-clock pacer on a simulated clock: deadlines kept, overruns counted, strict stops."""
from __future__ import annotations

import pytest

from cosim.errors import CosimError
from cosim.engine.realtime import SPIN_S, RealTimeOverrun, RealTimeSettings, WallClockPacer


class FakeClock:
    """A wall clock that advances by `tick` at every read and by the slept time (plus an overshoot)."""

    def __init__(self, tick=1e-6, overshoot=1e-4):
        self.now, self.tick, self.overshoot, self.slept = 100.0, tick, overshoot, []

    def clock(self):
        self.now += self.tick
        return self.now

    def sleep(self, s):
        assert s > 0
        self.slept.append(s)
        self.now += s + self.overshoot


def _pacer(speed=1.0, strict=False, **kw):
    c = FakeClock(**kw)
    return WallClockPacer(RealTimeSettings(speed=speed, strict=strict), 0.0, clock=c.clock, sleep=c.sleep), c


def test_each_step_is_released_at_its_deadline_never_before_and_the_sleep_never_overshoots_it():
    p, c = _pacer(overshoot=4e-4)  # a scheduler 0.4 ms late on every sleep: still inside SPIN_S
    w = []
    for j in range(100):
        p.release(j * 0.01)
        w.append(c.now)
    for j in range(1, 100):
        assert 0.0 <= w[j] - (w[0] + j * 0.01) < 1e-5
    s = p.summary()
    assert s["overruns"] == 0 and s["kept_up"] and s["jitter_max_s"] < 1e-5 and s["steps"] == 100
    assert all(x <= 0.01 - SPIN_S + 1e-9 for x in c.slept)


def test_speed_scales_the_deadlines():
    p, c = _pacer(speed=4.0)
    p.release(0.0)
    start = c.now
    p.release(1.0)
    assert 0.25 <= c.now - start < 0.25 + 1e-5


def test_a_step_that_takes_too_long_is_an_overrun_with_its_lateness():
    p, c = _pacer()
    p.release(0.0)
    c.now += 0.013  # the step computed for 13 ms of a 10 ms period
    p.release(0.01)
    p.release(0.02)  # back on time
    s = p.summary()
    assert s["overruns"] == 1 and not s["kept_up"]
    assert s["worst_lateness_s"] == pytest.approx(0.003, abs=1e-5)
    assert s["jitter_max_s"] == pytest.approx(0.003, abs=1e-5)


def test_strict_stops_at_the_first_overrun():
    p, c = _pacer(strict=True)
    p.release(0.0)
    c.now += 0.02
    with pytest.raises(RealTimeOverrun, match="behind the wall clock"):
        p.release(0.01)


@pytest.mark.parametrize("speed", [0, -1.0, float("inf"), True, "2"])
def test_a_bad_speed_is_refused(speed):
    with pytest.raises(CosimError, match="--speed"):
        RealTimeSettings(speed=speed)
