"""The sample clock of a discrete controller inside a co-simulation step."""
from __future__ import annotations

import math


def samples_in(t, h, t0, Ts):
    """Number of controller samples ``t0 + k Ts`` (k integer) in ``[t, t + h)``.

    The controller keeps its own sample clock: with a communication step equal to Ts and
    aligned communication points this is exactly one sample per step; a longer step runs
    several samples with the inputs held, a shorter one may run none (the outputs hold).
    """
    k0 = math.ceil((t - t0) / Ts - 1e-9)
    k1 = math.ceil((t + h - t0) / Ts - 1e-9)
    return max(0, k1 - k0)


def run_samples(sample, t, h, t0, Ts):
    """Call ``sample()`` once for each controller sample in ``[t, t + h)`` (:func:`samples_in`).

    A communication step equal to Ts holds exactly one sample, whatever its alignment, so
    that common case skips the count.
    """
    if h == Ts:
        sample()
        return
    for _ in range(samples_in(t, h, t0, Ts)):
        sample()
