"""The ``adrc`` 1.0.3 package (PyPI, MRGilak, MIT) for the comparison tests, and our parts rearranged in its form.

The package cannot be imported: ``adrc/__init__.py`` does ``from .ADRC import ADRC`` and
``adrc/ADRC.py`` does ``from TD import TD``, an absolute import of its own sibling module
(``ModuleNotFoundError: No module named 'TD'``). :func:`load_adrc_package` therefore loads
the two installed files by path, without editing them: ``TD.py`` first, then ``ADRC.py`` with
``TD`` put into :data:`sys.modules` only while it is executed (whatever ``TD`` was there before
is restored). The test extra installs the package; without it the tests fail, they do not skip.

What the package is (read from its source): ``ADRC(n)``, ``n = 1..4``, is a *discrete linear*
ADRC after Herbst (2013), not Han's nonlinear one. Tuning by the settling time
:math:`T_{settle}` and :math:`k_{ob}`: closed loop :math:`(s + \\omega_c)^n` with
:math:`\\omega_c = 2(n+1)/T_{settle}`, gains :math:`K_{n-i} = \\binom{n}{i}\\omega_c^i`; observer
error poles all at :math:`z = e^{-k_{ob}\\omega_c T_s}` (current form, closed-form :math:`L_d`).
Its observer update is

.. math::

    \\hat x_k = (I - L_d C) A_d\\, \\hat x_{k-1} + b_0 T_s e_n\\, u_{k-1} + L_d\\, y_k ,

where the current-form observer (ours, Herbst's paper) has :math:`(I - L_d C) B_d` with the
exact ZOH :math:`B_d` in place of :math:`b_0 T_s e_n` (the package computes that :math:`B_d`
and does not use it). The control law is
:math:`u_k = \\operatorname{sat}\\big((K (\\rho_k - \\hat x_{1..n}) + r^{(n)}_k - \\hat x_{n+1})/b_0\\big)`,
:math:`\\rho = [r, \\dot r, \\dots, r^{(n-1)}]`, and the saturated :math:`u_k` is what the
observer is fed.

:class:`RearrangedADRC` is that update and control law assembled from our building blocks
(:class:`~controllers_fmu.adrc.eso.LinearESO`'s :math:`(I - L_c C) A_d`, :math:`L_c, C, B_d`,
:class:`~controllers_fmu.adrc.linear_adrc.LinearADRCDesign`'s gains,
:class:`~controllers_fmu.adrc.limits.MagnitudeRateLimiter`) with the input vector :math:`g`
of the observer as its one choice: :func:`our_input_vector` gives our LinearADRC,
:func:`package_input_vector` the package.
"""
from __future__ import annotations

import functools
import math
import importlib.metadata
import importlib.util
import sys
import types

import numpy as np

from controllers_fmu.adrc.eso import LinearESO
from controllers_fmu.adrc.limits import MagnitudeRateLimiter

__all__ = ["ADRC_PACKAGE_VERSION", "load_adrc_package", "omega_c_from_settling_time", "RearrangedADRC",
           "our_input_vector", "package_input_vector"]

#: the version the test extra pins (pyproject.toml)
ADRC_PACKAGE_VERSION = "1.0.3"


def _load_file(dist, relative, name):
    path = dist.locate_file(relative)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@functools.lru_cache(maxsize=1)
def load_adrc_package():
    """The package's two modules, loaded from its installed files: a namespace with ``ADRC``, ``TD``.

    Raises
    ------
    ModuleNotFoundError
        If ``adrc`` is not installed, or not version 1.0.3 (the message says how to install it).
    """
    try:
        dist = importlib.metadata.distribution("adrc")
    except importlib.metadata.PackageNotFoundError:
        raise ModuleNotFoundError(f"adrc=={ADRC_PACKAGE_VERSION} is not installed: the test extra installs it "
                                  f"(pip install -e '.[test]')") from None
    if dist.version != ADRC_PACKAGE_VERSION:
        raise ModuleNotFoundError(f"adrc: expected version {ADRC_PACKAGE_VERSION} (the test extra's pin), "
                                  f"found {dist.version}")
    td = _load_file(dist, "adrc/TD.py", "_adrc_package_TD")
    missing = object()
    before = sys.modules.get("TD", missing)
    sys.modules["TD"] = td  # ADRC.py does `from TD import TD`
    try:
        adrc = _load_file(dist, "adrc/ADRC.py", "_adrc_package_ADRC")
    finally:
        if before is missing:
            del sys.modules["TD"]
        else:
            sys.modules["TD"] = before
    return types.SimpleNamespace(ADRC=adrc.ADRC, TD=td.TD)


def omega_c_from_settling_time(order, Tsettle):
    """The package's (Herbst's) closed-loop bandwidth :math:`\\omega_c = 2(n+1)/T_{settle}` in rad/s."""
    return 2.0 * (order + 1) / Tsettle


def our_input_vector(eso):
    """Our current-form observer's input vector :math:`(I - L_c C) B_d` (exact ZOH :math:`B_d`)."""
    return eso.Bd[0] - eso.Lc * (eso.C @ eso.Bd[0])


def package_input_vector(eso):
    """The package's input vector :math:`b_0 T_s e_n`."""
    g = np.zeros(eso.n_states)
    g[eso.order - 1] = eso.b0[0] * eso.Ts
    return g


class RearrangedADRC:
    """The linear ADRC as one current-form update, from our parts, with a chosen observer input vector.

    .. math::

        \\hat x_k = (I - L_c C) A_d\\, \\hat x_{k-1} + g\\, u_{k-1} + L_c\\, y_k,\\qquad
        u_k = \\operatorname{lim}\\Big(\\big(\\textstyle\\sum_i k_i (\\rho_{i,k} - \\hat x_{i,k})
        + \\phi\\, r^{(n)}_k - \\hat x_{n+1,k}\\big)/b_0\\Big),

    :math:`\\rho = [r, \\dot r, \\dots]` with feed-forward (:math:`\\phi = 1`), :math:`[r, 0, \\dots]`
    without (:math:`\\phi = 0`); the observer starts at 0 and :math:`u_{-1} = 0`.

    Parameters
    ----------
    design : LinearADRCDesign
        ZOH-current design (the gains, :math:`b_0`, :math:`\\omega_o`, :math:`T_s`, limits).
    input_vector : callable
        :func:`our_input_vector` or :func:`package_input_vector`, given the design's observer.
    """

    def __init__(self, design, input_vector):
        eso = LinearESO(order=design.order, b0=design.b0, Ts=design.Ts, bandwidth=design.omega_o)
        self._n = design.order
        self._F = eso.error_matrix()  # (I - Lc C) Ad
        self._Lc = eso.Lc
        self._g = input_vector(eso)
        self._k = np.array(design.gains)
        self._b0 = design.b0
        self._feedforward = design.feedforward
        self._limit = MagnitudeRateLimiter(u_min=design.u_min, u_max=design.u_max, rate=design.rate, Ts=design.Ts)
        self.x_hat = np.zeros(self._n + 1)
        self._u = 0.0  # u_{-1}, also where 0 is outside the limits (the limiter's memory is not)

    def step(self, r, y, r_derivatives=()):
        """One sample: :math:`u_k` for :math:`r_k`, :math:`y_k` (and :math:`\\dot r_k, \\dots, r^{(n)}_k`)."""
        n = self._n
        self.x_hat = self._F @ self.x_hat + self._g * self._u + self._Lc * y
        rho = np.zeros(n + 1)
        rho[0] = r
        if self._feedforward:
            d = (tuple(r_derivatives) + (0.0,) * n)[:n]
            rho[1:] = d
        terms = np.append(self._k * (rho[:n] - self.x_hat[:n]), rho[n] - self.x_hat[n]) / self._b0
        v = math.fsum(terms)
        self._u = float(self._limit.apply(v))
        return self._u
