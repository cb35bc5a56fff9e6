"""LinearADRC: a general linear ADRC block for any plant of order 1, 2 or 3.

What the Simulink ADRC block gives, as one FMU: set the plant order n, the input gain
estimate b0, the controller bandwidth omega_c, the observer bandwidth omega_o (or
k_eso * omega_c) and the sample period Ts. Every option is a parameter; one FMU serves every
plant. Per sample k (the controller keeps its own clock t0 + k Ts; a communication step of
Ts runs one sample, a longer one every sample in it with the inputs held):

* linear ESO of y^(n) = f + b0 u, error poles of (s + omega_o)^(n+1) in the chosen form
  (method 0 ZOH current form as pyadrc and the MathWorks block, 1 forward Euler, 2 backward Euler);
* u_bar = sum_i k_i (r^(i-1) - xi_i) [+ r^(n) with feed-forward], k_i of (s + omega_c)^n,
  xi_1 = x_hat1 (error_source 0) or y (error_source 1), xi_i = x_hat_i for i >= 2;
* u = limits((u_bar - f_hat)/b0): |u| within [u_min, u_max], |du/dt| <= rate; the observer is
  fed the limited u.
* enable = false: manual mode, u = u_track (limited), the observer keeps tracking; switching
  back is bumpless (the disturbance estimate is re-anchored so the output does not jump).
  A rising edge of reset_eso restarts the observer from [y, 0, ...].

Outputs: u, the control before the limits, the total-disturbance estimate f_hat and the
observer states x_hat[1..4] (x_hat[n+2..4] are 0). Algorithm:
controllers_fmu/adrc/linear_adrc.py (LinearADRC). Units: r, y and the x_hat in the plant's
output unit (and its derivatives), u, u_track and the limits in the actuator's, b0 in output
unit / (s^n . actuator unit). These are the plant's, so the FMU declares no unit on them and
they connect to any plant; omega_c, omega_o and Ts carry theirs.

Tunable in a run (FMI variability ``tunable``; a scenario event sets them): b0, omega_c,
omega_o, k_eso and the limits u_min, u_max, rate. The block checks them at each sample and,
when one changed, recomputes the discrete design before that sample's observer update
(controllers_fmu/adrc/linear_adrc.py, LinearADRC.retune): the observer state, the limiter's
last output and the modes are kept. A retune to values the design refuses (b0 = 0,
u_min >= u_max, ...) fails that step with the reason. The structure (order, Ts, method,
error_source, feedforward, k1..k3) is fixed. Scheduling from a signal is not offered: the
gains are parameters, set by events, not inputs a connection could drive.

The whole internal state is saved with the FMI get/set/serialize FMU state functions.
"""

from pythonfmu import Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.linear_adrc import ERROR_SOURCES, LinearADRC as Block, LinearADRCDesign
from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.slavekit import (INPUT, OUTPUT, PARAMETER, TUNABLE_PARAMETER, ModelSlave, choose,
                                     in_plant_units, scalar)

METHODS = ("zoh_current", "forward_euler", "backward_euler")

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

_X_HAT = ("y estimate x_hat1", "first derivative estimate x_hat2 (order >= 2; f_hat for order 1)",
          "second derivative estimate x_hat3 (order 3; f_hat for order 2)", "f_hat for order 3")


def _x_hat(slave, i):
    x = slave.model.x_hat if slave.model is not None else ()
    return x[i] if i < len(x) else 0.0


class LinearADRC(ModelSlave):
    """General linear ADRC (order 1-3, bandwidth tuning) for any plant."""

    author = "adrc-cosim"
    description = "General linear ADRC block: order 1-3, b0, omega_c, omega_o, limits, manual mode"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.001)

    #: Real variables in the plant's units (its output, its derivatives, its actuator): declared
    #: without a unit, so the block connects to any plant; their descriptions say so
    PLANT_UNITS = frozenset({"b0", "k1", "k2", "k3", "u_min", "u_max", "rate", "r", "y", "r_dot", "r_ddot",
                             "r_dddot", "u_track", "u", "e", "u_unsat", "f_hat", "x_hat[1]", "x_hat[2]",
                             "x_hat[3]", "x_hat[4]"})

    VARIABLES = in_plant_units((
        scalar("order", 2, "plant order n: 1, 2 or 3", PARAMETER),
        scalar("b0", 1.0, "input gain estimate b0 of y^(n) = f + b0 u (unit: plant output per s^n per control unit)",
               TUNABLE_PARAMETER),
        scalar("omega_c", 10.0, "controller bandwidth omega_c: closed loop (s + omega_c)^n [rad/s]", TUNABLE_PARAMETER),
        scalar("omega_o", 0.0, "observer bandwidth omega_o; 0: k_eso * omega_c [rad/s]", TUNABLE_PARAMETER),
        scalar("k_eso", 5.0, "observer-to-controller bandwidth ratio, used when omega_o = 0 [1]", TUNABLE_PARAMETER),
        *(scalar(f"k{i}", 0.0, f"explicit feedback gain k{i} (all 0: from omega_c; unit 1/s^(n-i+1))", PARAMETER)
          for i in (1, 2, 3)),
        scalar("Ts", 0.001, "sample period Ts [s]", PARAMETER),
        scalar("method", 0, "ESO form: 0 ZOH current (pyadrc, MathWorks), 1 forward Euler, 2 backward Euler",
               PARAMETER),
        scalar("error_source", 0, "proportional error on 0: the estimate x_hat1, 1: the measurement y", PARAMETER),
        scalar("feedforward", False, "use the reference derivatives r_dot.. as feed-forward", PARAMETER),
        scalar("u_min", -1e300, "lower control limit (-1e300: none)", TUNABLE_PARAMETER),
        scalar("u_max", 1e300, "upper control limit (1e300: none)", TUNABLE_PARAMETER),
        scalar("rate", 1e300, "control rate limit |du/dt| (1e300: none)", TUNABLE_PARAMETER),
        scalar("r", 0.0, "reference r", INPUT),
        scalar("y", 0.0, "measured plant output y", INPUT),
        scalar("r_dot", 0.0, "reference derivative r' (feed-forward)", INPUT),
        scalar("r_ddot", 0.0, "reference 2nd derivative r'' (feed-forward)", INPUT),
        scalar("r_dddot", 0.0, "reference 3rd derivative r''' (feed-forward)", INPUT),
        scalar("enable", True, "automatic mode; false: manual, u = u_track", INPUT,
               variability=Fmi2Variability.discrete),
        scalar("u_track", 0.0, "control applied in manual mode", INPUT),
        scalar("reset_eso", False, "a rising edge restarts the observer at y, with zero derivatives and disturbance",
               INPUT, variability=Fmi2Variability.discrete),
        scalar("u", 0.0, "control u, limited", OUTPUT),
        scalar("e", 0.0, "control error r - y at the last sample", OUTPUT),
        scalar("u_unsat", 0.0, "control before the limits (u_bar - f_hat)/b0", OUTPUT,
               getter=lambda s: s.model.u_unsat if s.model else 0.0),
        scalar("f_hat", 0.0, "total-disturbance estimate f_hat (the observer state after the n plant states)", OUTPUT,
               getter=lambda s: s.model.disturbance if s.model else 0.0),
        *(scalar(f"x_hat[{i + 1}]", 0.0, f"observer state: {d}", OUTPUT, getter=lambda s, i=i: _x_hat(s, i))
          for i, d in enumerate(_X_HAT)),
    ), PLANT_UNITS)

    def _tuning(self):
        """The tunable parameters' values now."""
        return self.b0, self.omega_c, self.omega_o, self.k_eso, self.u_min, self.u_max, self.rate

    def _design(self):
        self._tuned = self._tuning()
        return LinearADRCDesign(
            order=self.order, b0=self.b0, omega_c=self.omega_c,
            omega_o=self.omega_o if self.omega_o > 0.0 else self.k_eso * self.omega_c, Ts=self.Ts,
            method=choose("method", self.method, METHODS),
            error_source=choose("error_source", self.error_source, ERROR_SOURCES),
            feedforward=self.feedforward, u_min=self.u_min, u_max=self.u_max, rate=self.rate,
            feedback_gains=self._explicit_gains())

    def make_model(self):
        ctrl = Block(self._design())
        ctrl.reset_on_rising_edge(self.reset_eso)  # a reset held from the start is no edge
        return ctrl

    def _explicit_gains(self):
        gains = (self.k1, self.k2, self.k3)
        if not any(gains):
            return None
        if any(gains[self.order:]):
            raise ValueError(f"k{self.order + 1}..k3 must be 0 for order {self.order}")
        return gains[:self.order]

    def advance(self, current_time, step_size):
        run_samples(self._sample, current_time, step_size, self._t0, self.Ts)

    def _sample(self):
        ctrl = self.model
        if self._tuning() != self._tuned:  # an event set a tunable parameter: the new design from here on
            ctrl.retune(self._design())
        ctrl.reset_on_rising_edge(self.reset_eso)
        ctrl.set_enabled(self.enable)
        self.u = ctrl.step(self.r, self.y, (self.r_dot, self.r_ddot, self.r_dddot), self.u_track)
        self.e = self.r - self.y
