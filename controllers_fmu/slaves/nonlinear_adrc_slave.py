"""NonlinearADRC: Han's nonlinear ADRC block (tracking differentiator, fal ESO, NLSEF), order 1 or 2.

J. Han, "From PID to Active Disturbance Rejection Control" (IEEE TIE 2009), for a plant
y^(n) = f + b0 u, per sample h (the controller's own clock t0 + k h):
TD v1, v2 <- fhan(v1 - r, v2, r0, h) (r0 = 0: no TD, v1 = r, v2 = 0); ESO with e = z1 - y,
z_i += h (z_{i+1} - beta_i fal(e, a_i, delta) [+ b0 u at i = n]), exponents (1, 0.5, 0.25)
(order 2) or (1, 0.5) (order 1); NLSEF u0 = k1 fal(v1 - z1, alpha1, delta)
[+ k2 fal(v2 - z2, alpha2, delta)], u = sat((u0 - z_{n+1})/b0), fed back to the observer.
Algorithm: controllers_fmu/adrc/nonlinear_adrc.py. Units are the plant's (see LinearADRC),
so r, y, u and the states declare none.

Sample order (parameter sample_order): 0 (the default) computes u_k from the observer state of
sample k-1 and then feeds y_k and u_k to the observer, so u_k does not see y_k (one sample of
measurement delay against Han's listing); 1 is Han's order: the observer takes y_k with
u_(k-1) first, then u_k is computed from the updated state.

Tunable in a run (FMI variability tunable; a scenario event sets them): b0, beta1..beta3,
k1, k2, u_min and u_max, applied from the next sample with z, u and the TD state kept
(NonlinearADRC.retune). The rest is fixed. Scheduling from a signal is not offered.

The whole internal state is saved with the FMI get/set/serialize FMU state functions.
"""

import math

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.nonlinear_adrc import SAMPLE_ORDERS, NonlinearADRC as Han, NonlinearADRCDesign
from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.slavekit import (INPUT, OUTPUT, PARAMETER, TUNABLE_PARAMETER, ModelSlave, choose,
                                     in_plant_units, scalar)

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def _z(slave, i):
    z = slave.model.z if slave.model is not None else ()
    return z[i] if i < len(z) else 0.0


class NonlinearADRC(ModelSlave):
    """Han's nonlinear ADRC (TD + fal ESO + NLSEF), order 1 or 2."""

    author = "adrc-cosim"
    description = "Han's nonlinear ADRC block: tracking differentiator, fal-based ESO, NLSEF"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.001)

    #: Real variables in the plant's units, declared without a unit (see LinearADRC)
    PLANT_UNITS = frozenset({"b0", "beta1", "beta2", "beta3", "k1", "k2", "delta", "r0", "u_min", "u_max", "r", "y",
                             "u", "f_hat", "z[1]", "z[2]", "z[3]"})

    VARIABLES = in_plant_units((
        scalar("order", 2, "plant order n: 1 or 2", PARAMETER),
        scalar("b0", 1.0, "input gain estimate b0 (unit: plant output per s^n per control unit)", TUNABLE_PARAMETER),
        scalar("Ts", 0.001, "sample period h [s]", PARAMETER),
        *(scalar(f"beta{i}", d, f"observer gain beta{i} (unit 1/s^{i})", TUNABLE_PARAMETER)
          for i, d in ((1, 100.0), (2, 300.0), (3, 1000.0))),
        scalar("k1", 20.0, "NLSEF gain k1 (unit 1/s^n)", TUNABLE_PARAMETER),
        scalar("k2", 6.0, "NLSEF gain k2 (order 2; unit 1/s)", TUNABLE_PARAMETER),
        scalar("alpha1", 0.75, "NLSEF exponent alpha1 (0 < alpha1 < 1) [1]", PARAMETER),
        scalar("alpha2", 1.5, "NLSEF exponent alpha2 (order 2; alpha2 > 1) [1]", PARAMETER),
        scalar("delta", 0.01, "linear zone of fal (unit: the plant output's)", PARAMETER),
        scalar("r0", 0.0, "TD acceleration limit (0: no TD; unit: output per s^2)", PARAMETER),
        scalar("u_min", -1e300, "lower control limit (-1e300: none)", TUNABLE_PARAMETER),
        scalar("u_max", 1e300, "upper control limit (1e300: none)", TUNABLE_PARAMETER),
        scalar("r", 0.0, "reference r", INPUT),
        scalar("y", 0.0, "measured plant output y", INPUT),
        scalar("u", 0.0, "control u, limited", OUTPUT),
        scalar("f_hat", 0.0, "total-disturbance estimate z_(n+1)", OUTPUT,
               getter=lambda s: s.model.disturbance if s.model else 0.0),
        *(scalar(f"z[{i + 1}]", 0.0, f"observer state z{i + 1} (z3 is 0 for order 1)", OUTPUT,
                 getter=lambda s, i=i: _z(s, i)) for i in range(3)),
        scalar("sample_order", 0, "0: u_k from the observer of sample k-1, then the observer sees y_k (one "
               "sample of measurement delay); 1: Han's order, the observer sees y_k first", PARAMETER),
    ), PLANT_UNITS)

    def _tuning(self):
        """The tunable parameters' values now."""
        return self.b0, self.beta1, self.beta2, self.beta3, self.k1, self.k2, self.u_min, self.u_max

    def _design(self):
        n = self.order
        self._tuned = self._tuning()
        return NonlinearADRCDesign(
            order=n, b0=self.b0, h=self.Ts, beta=(self.beta1, self.beta2, self.beta3)[:n + 1],
            k=(self.k1, self.k2)[:n], alpha=(self.alpha1, self.alpha2)[:n], delta=self.delta,
            r0=self.r0 if self.r0 > 0.0 else math.inf, u_min=self.u_min, u_max=self.u_max,
            sample_order=choose("sample_order", self.sample_order, SAMPLE_ORDERS))

    def make_model(self):
        return Han(self._design())

    def advance(self, current_time, step_size):
        run_samples(self._sample, current_time, step_size, self._t0, self.Ts)

    def _sample(self):
        if self._tuning() != self._tuned:  # an event set a tunable parameter: the new design from here on
            self.model.retune(self._design())
        self.u = self.model.step(self.r, self.y)
