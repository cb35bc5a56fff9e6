"""Closed loops for the ADRC block tests: an exact ZOH model of y^(n) = b u + d in a loop."""
from __future__ import annotations

import numpy as np


def zoh_chain(order, b, Ts):
    """Exact ZOH discretisation of y^(n) = b u + d (d a constant load), as a step function."""
    from scipy.linalg import expm

    A = np.eye(order, k=1)
    B = np.zeros((order, 1))
    B[-1, 0] = 1.0
    M = np.zeros((order + 1, order + 1))
    M[:order, :order], M[:order, order:] = A, B
    E = expm(M * Ts)
    Ad, Bd = E[:order, :order], E[:order, order]
    x = np.zeros(order)

    def step(u, d):
        nonlocal x
        x = Ad @ x + Bd * (b * u + d)
        return float(x[0])

    return step


def closed_loop(ctrl_step, order, b, Ts, n, r_of_k):
    plant = zoh_chain(order, b, Ts)
    y, us = 0.0, []
    for k in range(n):
        u = ctrl_step(r_of_k(k), y)
        us.append(u)
        y = plant(u, 0.5 if k > n // 2 else 0.0)
    return np.array(us)
