"""AuvAttitudeController: LESO + backstepping attitude control of the quad tilt-rotor AUV.

Paper C (Wang et al., J. Mar. Sci. Eng. 2018). Rodrigues parameters xi, body rates omega.
Per sample k (period Ts = 0.01 s, 100 Hz):

* reference xi_d_i = ref_amplitude_i * sin(ref_frequency * t + ref_phase), with omega_d and
  omega_dot_d from xi_dot_d = H(xi_d) omega_d (hover: amplitude 0);
* tracking errors (eqs. 6-8): xi~ = (xi - xi_d + S(xi) xi_d)/(1 + xi^T xi_d),
  omega~ = omega - R~ omega_d;
* LESO per axis (eqs. 18-19), l1 = 2 omega_o, l2 = omega_o^2, discretised (method 0: ZOH
  current form, 1: forward Euler, 2: backward Euler); d_e = J z2;
* control (eq. 27): tau = -k1 xi~ - k2 omega~ - d_e + [S(omega) J omega + I_A omega_dot
  + C(omega) omega + D(omega)] + J(-S(omega~) R~ omega_d + R~ omega_dot_d), with omega_dot the
  backward difference of the measured omega, saturated to +-tau_max;
* leso_on = false resets the observer states to 0 and holds them (the paper's "LESO off");
  switching on starts the observer from z1 = omega~, z2 = 0 (no jump in tau).

Model terms: J defaults to the paper's Table 1. The paper gives no added inertia I_A and no
damping D(omega), so their defaults are 0: the controller then carries only the rigid-body
terms of eq. 27 and the hydrodynamics fall into the total disturbance that the LESO
estimates (the ADRC view; the paper: "we treat those and other outside disturbances as one
combined disturbance"). Set I_A, D_lin, D_quad to a model (e.g. the AuvPlant's values) to
use the full feedback linearisation. The communication step must equal Ts.
"""

from pythonfmu import Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.attitude import RodriguesBacksteppingController, SinusoidalAttitudeReference
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, choose, scalar, vector

METHODS = ("zoh_current", "forward_euler", "backward_euler")
AXES = ("x", "y", "z")
_ZERO = (0.0, 0.0, 0.0)

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class AuvAttitudeController(ModelSlave):
    """LESO + backstepping attitude controller (paper C, eq. 27)."""

    author = "adrc-cosim"
    description = "Paper C: per-axis linear ESO (omega_o) + Rodrigues-parameter backstepping, 100 Hz"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=70.0, step_size=0.01)
    STEP_IS_TS = True

    VARIABLES = (
        *vector("J", (0.006, 0.006, 0.012), "rigid-body inertia J_{a} of the model [kg.m2]", PARAMETER, labels=AXES),
        *vector("I_A", _ZERO, "added inertia I_A,{a} of the model [kg.m2]", PARAMETER, labels=AXES),
        *vector("D_lin", _ZERO, "linear damping D(omega) coefficient, {a} axis [N.m.s/rad]", PARAMETER,
                labels=AXES),
        *vector("D_quad", _ZERO, "quadratic damping D(omega) coefficient, {a} axis [N.m.s2/rad2]", PARAMETER,
                labels=AXES),
        *vector("tau_max", (2.7, 3.3, 0.3), "torque limit about {a} [N.m]", PARAMETER, labels=AXES),
        scalar("k1", 3.2, "backstepping attitude gain k1 [N.m]", PARAMETER),
        scalar("k2", 0.6, "backstepping rate gain k2 [N.m.s/rad]", PARAMETER),
        scalar("omega_o", 1.5, "LESO bandwidth omega_o (l1 = 2 omega_o, l2 = omega_o^2) [rad/s]", PARAMETER),
        scalar("Ts", 0.01, "sample period Ts, equal to the communication step [s]", PARAMETER),
        scalar("method", 0, "LESO discretisation: 0 ZOH current form, 1 forward Euler, 2 backward Euler", PARAMETER),
        *vector("ref_amplitude", _ZERO, "reference amplitude of xi_d,{a} [1]", PARAMETER, labels=AXES),
        scalar("ref_frequency", 0.0, "reference angular frequency [rad/s]", PARAMETER),
        scalar("ref_phase", 0.0, "reference phase [rad]", PARAMETER),
        *vector("xi", _ZERO, "measured Rodrigues parameter xi_{a} [1]", INPUT, labels=AXES),
        *vector("omega", _ZERO, "measured body rate omega_{a} [rad/s]", INPUT, labels=AXES),
        scalar("leso_on", True, "LESO on (true) or off: states reset to 0 and held", INPUT,
               variability=Fmi2Variability.discrete),
        *vector("tau", _ZERO, "control torque tau_{a}, saturated [N.m]", OUTPUT, labels=AXES),
        *vector("d_e", _ZERO, "disturbance estimate d_e,{a} = J z2 [N.m]", OUTPUT, labels=AXES),
        *vector("xi_err", _ZERO, "attitude tracking error xi~_{a} [1]", OUTPUT, labels=AXES),
        *vector("omega_err", _ZERO, "rate tracking error omega~_{a} [rad/s]", OUTPUT, labels=AXES),
        *vector("xi_d", _ZERO, "reference xi_d,{a} at the sample time [1]", OUTPUT, labels=AXES),
    )

    def make_model(self):
        ctrl = RodriguesBacksteppingController(
            J=self.J, I_A=self.I_A, D_lin=self.D_lin, D_quad=self.D_quad, k1=self.k1, k2=self.k2,
            omega_o=self.omega_o, Ts=self.Ts, tau_max=self.tau_max, method=choose("method", self.method, METHODS))
        self._ref = SinusoidalAttitudeReference(amplitude=self.ref_amplitude, frequency=self.ref_frequency,
                                                phase=self.ref_phase)
        return ctrl

    def advance(self, current_time, step_size):
        xi_d, omega_d, omega_dot_d = self._ref.evaluate(current_time)
        ctrl = self.model
        self.tau[:] = ctrl.step(self.xi, self.omega, xi_d, omega_d, omega_dot_d, self.leso_on)
        self.d_e[:] = ctrl.d_e
        self.xi_err[:] = ctrl.xi_err
        self.omega_err[:] = ctrl.omega_err
        self.xi_d[:] = xi_d
