"""JointADRC: decentralized linear ADRC for one manipulator joint (paper B, eqs. 14-21).

One instance per joint; the joint is chosen by the parameters only (paper Table 3:
joint 1 kp = 150, kd = 4, omega_o = 12.5, b0 = 2; joint 2 the same with omega_o = 9).
Per sample k (period Ts = 1.1 ms; the controller keeps its own sample clock t0 + k Ts, so a
communication step equal to Ts runs one sample and a longer one runs every sample inside it
with the inputs held):

* 3rd-order linear ESO of the canonical model q_dd = f + b0 u (n = 2, m = 1), observer
  polynomial (s + omega_o)^3 (gains 3 omega_o, 3 omega_o^2, omega_o^3), discretised by
  method (0: ZOH current form, 1: forward Euler, 2: backward Euler = the paper's choice,
  default), started bumplessly from the first measurement (x_hat = [q, 0, 0]);
* PD law (eq. 21, feed-forward q_dd_d unavailable as in the paper's footnote 6):
  error_source = 0 (paper): u_bar = kp (q_d - q) + kd (qd_dot - x_hat2) with the measured
  encoder angle q; error_source = 1 (common LADRC form): u_bar = kp (q_d - x_hat1) +
  kd (qd_dot - x_hat2);
* control (eq. 17): u = sat((u_bar - x_hat3)/b0, +-u_max); the observer is fed the
  limited u.

Inputs: q_d, qd_dot (reference from the IK), q (measured joint angle). Outputs: u (V),
the total-disturbance estimate f_hat = x_hat3, the observer states and the tracking error.
Algorithms: controllers_fmu/adrc/eso.py (LinearESO), controller.py (ADRCController).

The whole internal state (observer, output memory) is saved with the FMI
get/set/serialize FMU state functions.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.controller import ADRCController
from controllers_fmu.adrc.eso import LinearESO
from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.adrc.feedback import PD

METHODS = ("zoh_current", "forward_euler", "backward_euler")


class _MeasuredErrorPD:
    """u_bar = kp (r - y) + kd (r_dot - x_hat2): the paper's eq. 21 with the measured y."""

    __slots__ = ("kp", "kd", "y")

    def __init__(self, kp, kd):
        self.kp, self.kd, self.y = kp, kd, 0.0

    def __call__(self, r, r_dot, x):
        return self.kp * (r - self.y) + self.kd * (r_dot - x[1])


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class JointADRC(Fmi2Slave):
    """Linear ADRC of one joint: 3rd-order LESO + PD, u = (u_bar - x_hat3)/b0 (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: decentralized joint ADRC, 3rd-order linear ESO (omega_o) + PD, 1.1 ms"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp = 150.0
        self.kd = 4.0
        self.omega_o = 12.5
        self.b0 = 2.0
        self.Ts = 0.0011
        self.u_max = 12.0
        self.method = 2
        self.error_source = 0
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("kp", description="PD proportional gain kp (Table 3: 150) [1/s2]", **par))
        self.register_variable(Real("kd", description="PD derivative gain kd (Table 3: 4) [1/s]", **par))
        self.register_variable(Real("omega_o", description="ESO bandwidth omega (Table 3: 12.5 joint 1, "
                                                           "9 joint 2) [rad/s]", **par))
        self.register_variable(Real("b0", description="input gain estimate b_hat (Table 3: 2) [rad/(s2.V)]",
                                    **par))
        self.register_variable(Real("Ts", description="sample period Ts (normally the communication step) [s]",
                                    **par))
        self.register_variable(Real("u_max", description="voltage limit |u| <= u_max [V]", **par))
        self.register_variable(Integer("method", description="ESO discretisation: 0 ZOH current form, "
                                                             "1 forward Euler, 2 backward Euler (paper)", **par))
        self.register_variable(Integer("error_source", description="proportional error on 0: the measured q "
                                                                   "(paper eq. 21), 1: the estimate x_hat1",
                                       **par))
        self.q_d = 0.0
        self.qd_dot = 0.0
        self.q = 0.0
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("q_d", description="reference joint angle q_d [rad]", **inp))
        self.register_variable(Real("qd_dot", description="reference joint velocity qd_dot [rad/s]", **inp))
        self.register_variable(Real("q", description="measured joint angle q (encoder) [rad]", **inp))
        self.u = 0.0
        self.e = 0.0
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("u", description="motor voltage u, limited to +-u_max [V]", **out))
        # diagnostic outputs are read from the controller when asked for (not every step)
        self.register_variable(Real("u_unsat", description="control before the limit (u_bar - x_hat3)/b0 [V]",
                                    getter=lambda: self._diag("u_unsat"), **out))
        self.register_variable(Real("f_hat", description="total-disturbance estimate f_hat = x_hat3 [rad/s2]",
                                    getter=lambda: self._diag("f_hat"), **out))
        self.register_variable(Real("e", description="tracking error q_d - q [rad]", **out))
        for i, desc in enumerate(("observer state x_hat1 (joint angle) [rad]",
                                  "observer state x_hat2 (joint velocity) [rad/s]",
                                  "observer state x_hat3 (total disturbance) [rad/s2]")):
            self.register_variable(Real(f"x_hat[{i + 1}]", description=desc,
                                        getter=lambda i=i: self._diag(i), **out))
        self._ctrl = None

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback (its C++ error path corrupts the
        # interpreter state); a bad parameter is logged and refused at the first step.
        try:
            if not 0 <= self.method < len(METHODS):
                raise ValueError(f"method: expected 0, 1 or 2, got {self.method}")
            if self.error_source not in (0, 1):
                raise ValueError(f"error_source: expected 0 or 1, got {self.error_source}")
            eso = LinearESO(order=2, n_ext=1, b0=self.b0, Ts=self.Ts, bandwidth=self.omega_o,
                            method=METHODS[self.method])
            pd = PD(kp=self.kp, kd=self.kd)
            self._fb = _MeasuredErrorPD(pd.kp, pd.kd) if self.error_source == 0 else pd
            self._ctrl = ADRCController(eso=eso, feedback=self._fb, u_min=-self.u_max, u_max=self.u_max)
        except (ValueError, TypeError) as exc:
            self._ctrl = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def do_step(self, current_time, step_size):
        if self._ctrl is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            run_samples(self._sample, current_time, step_size, getattr(self, "_t0", 0.0), self.Ts)
        except (ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False
        return True

    def _sample(self):
        ctrl = self._ctrl
        q = self.q
        if self.error_source == 0:
            self._fb.y = q
        self.u = ctrl.step(self.q_d, q, r_dot=self.qd_dot)
        self.e = self.q_d - q

    def _diag(self, what):
        """u_unsat, f_hat (the estimate used at the last sample) or observer state x_hat[i]."""
        ctrl = self._ctrl
        if ctrl is None:
            return 0.0
        if what == "u_unsat":
            return ctrl.u_unsat
        if what == "f_hat":
            return ctrl.disturbance
        return float(ctrl.eso.x_hat[0, what])

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state: JSON-able copies, so
        # serialisation is exact
        model = self._ctrl
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._ctrl is not None:
            self._ctrl.set_state(state["model"])
