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
Algorithms: controllers_fmu/adrc/eso.py (LinearESO), controllers_fmu/adrc/controller.py (ADRCController).

The whole internal state (observer, output memory) is saved with the FMI
get/set/serialize FMU state functions.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.controller import ADRCController
from controllers_fmu.adrc.eso import LinearESO
from controllers_fmu.adrc.feedback import PD, MeasuredErrorPD
from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, choose, scalar

METHODS = ("zoh_current", "forward_euler", "backward_euler")

X_HAT = ("observer state x_hat1 (joint angle) [rad]", "observer state x_hat2 (joint velocity) [rad/s]",
         "observer state x_hat3 (total disturbance) [rad/s2]")

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def _diag(slave, what):
    """u_unsat, f_hat (the estimate used at the last sample) or observer state x_hat[what + 1]."""
    ctrl = slave.model
    if ctrl is None:
        return 0.0
    if what == "u_unsat":
        return ctrl.u_unsat
    if what == "f_hat":
        return ctrl.disturbance
    return float(ctrl.eso.x_hat[0, what])


class JointADRC(ModelSlave):
    """Linear ADRC of one joint: 3rd-order LESO + PD, u = (u_bar - x_hat3)/b0 (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: decentralized joint ADRC, 3rd-order linear ESO (omega_o) + PD, 1.1 ms"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    # the diagnostic outputs (with a getter) are read from the controller when asked for
    VARIABLES = (
        scalar("kp", 150.0, "PD proportional gain kp (Table 3: 150) [1/s2]", PARAMETER),
        scalar("kd", 4.0, "PD derivative gain kd (Table 3: 4) [1/s]", PARAMETER),
        scalar("omega_o", 12.5, "ESO bandwidth omega (Table 3: 12.5 joint 1, 9 joint 2) [rad/s]", PARAMETER),
        scalar("b0", 2.0, "input gain estimate b_hat (Table 3: 2) [rad/(s2.V)]", PARAMETER),
        scalar("Ts", 0.0011, "sample period Ts (normally the communication step) [s]", PARAMETER),
        scalar("u_max", 12.0, "voltage limit |u| <= u_max [V]", PARAMETER),
        scalar("method", 2, "ESO discretisation: 0 ZOH current form, 1 forward Euler, 2 backward Euler (paper)",
               PARAMETER),
        scalar("error_source", 0, "proportional error on 0: the measured q (paper eq. 21), 1: the estimate x_hat1",
               PARAMETER),
        scalar("q_d", 0.0, "reference joint angle q_d [rad]", INPUT),
        scalar("qd_dot", 0.0, "reference joint velocity qd_dot [rad/s]", INPUT),
        scalar("q", 0.0, "measured joint angle q (encoder) [rad]", INPUT),
        scalar("u", 0.0, "motor voltage u, limited to +-u_max [V]", OUTPUT),
        scalar("u_unsat", 0.0, "control before the limit (u_bar - x_hat3)/b0 [V]", OUTPUT,
               getter=lambda s: _diag(s, "u_unsat")),
        scalar("f_hat", 0.0, "total-disturbance estimate f_hat = x_hat3 [rad/s2]", OUTPUT,
               getter=lambda s: _diag(s, "f_hat")),
        scalar("e", 0.0, "tracking error q_d - q [rad]", OUTPUT),
        *(scalar(f"x_hat[{i + 1}]", 0.0, desc, OUTPUT, getter=lambda s, i=i: _diag(s, i))
          for i, desc in enumerate(X_HAT)),
    )

    def make_model(self):
        method = choose("method", self.method, METHODS)
        choose("error_source", self.error_source, (0, 1))
        eso = LinearESO(order=2, n_ext=1, b0=self.b0, Ts=self.Ts, bandwidth=self.omega_o, method=method)
        law = MeasuredErrorPD if self.error_source == 0 else PD
        self._fb = law(kp=self.kp, kd=self.kd)
        return ADRCController(eso=eso, feedback=self._fb, u_min=-self.u_max, u_max=self.u_max)

    def advance(self, current_time, step_size):
        run_samples(self._sample, current_time, step_size, self._t0, self.Ts)

    def _sample(self):
        q = self.q
        if self.error_source == 0:
            self._fb.y = q
        self.u = self.model.step(self.q_d, q, r_dot=self.qd_dot)
        self.e = self.q_d - q
