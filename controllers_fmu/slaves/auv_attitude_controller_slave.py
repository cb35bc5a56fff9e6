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
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.attitude import RodriguesBacksteppingController, SinusoidalAttitudeReference

METHODS = ("zoh_current", "forward_euler", "backward_euler")
AXES = ("x", "y", "z")

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

class AuvAttitudeController(Fmi2Slave):
    """LESO + backstepping attitude controller (paper C, eq. 27)."""

    author = "adrc-cosim"
    description = "Paper C: per-axis linear ESO (omega_o) + Rodrigues-parameter backstepping, 100 Hz"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=70.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.J = [0.006, 0.006, 0.012]
        self.I_A = [0.0, 0.0, 0.0]
        self.D_lin = [0.0, 0.0, 0.0]
        self.D_quad = [0.0, 0.0, 0.0]
        self.tau_max = [2.7, 3.3, 0.3]
        self.k1 = 3.2
        self.k2 = 0.6
        self.omega_o = 1.5
        self.Ts = 0.01
        self.method = 0
        self.ref_amplitude = [0.0, 0.0, 0.0]
        self.ref_frequency = 0.0
        self.ref_phase = 0.0
        self.xi = [0.0, 0.0, 0.0]
        self.omega = [0.0, 0.0, 0.0]
        self.leso_on = True
        self.tau = [0.0, 0.0, 0.0]
        self.d_e = [0.0, 0.0, 0.0]
        self.xi_err = [0.0, 0.0, 0.0]
        self.omega_err = [0.0, 0.0, 0.0]
        self.xi_d = [0.0, 0.0, 0.0]
        self._ctrl = None
        self._ref = None

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self._vector("J", "rigid-body inertia J_{a} of the model [kg.m2]", par)
        self._vector("I_A", "added inertia I_A,{a} of the model [kg.m2]", par)
        self._vector("D_lin", "linear damping D(omega) coefficient, {a} axis [N.m.s/rad]", par)
        self._vector("D_quad", "quadratic damping D(omega) coefficient, {a} axis [N.m.s2/rad2]", par)
        self._vector("tau_max", "torque limit about {a} [N.m]", par)
        self.register_variable(Real("k1", description="backstepping attitude gain k1 [N.m]", **par))
        self.register_variable(Real("k2", description="backstepping rate gain k2 [N.m.s/rad]", **par))
        self.register_variable(Real("omega_o", description="LESO bandwidth omega_o (l1 = 2 omega_o, "
                                                           "l2 = omega_o^2) [rad/s]", **par))
        self.register_variable(Real("Ts", description="sample period Ts, equal to the communication step [s]",
                                    **par))
        self.register_variable(Integer("method", description="LESO discretisation: 0 ZOH current form, "
                                                             "1 forward Euler, 2 backward Euler", **par))
        self._vector("ref_amplitude", "reference amplitude of xi_d,{a} [1]", par)
        self.register_variable(Real("ref_frequency", description="reference angular frequency [rad/s]", **par))
        self.register_variable(Real("ref_phase", description="reference phase [rad]", **par))

        inp = dict(causality=Fmi2Causality.input)
        self._vector("xi", "measured Rodrigues parameter xi_{a} [1]", inp)
        self._vector("omega", "measured body rate omega_{a} [rad/s]", inp)
        self.register_variable(Boolean("leso_on", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete,
                                       description="LESO on (true) or off: states reset to 0 and held"))

        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self._vector("tau", "control torque tau_{a}, saturated [N.m]", out)
        self._vector("d_e", "disturbance estimate d_e,{a} = J z2 [N.m]", out)
        self._vector("xi_err", "attitude tracking error xi~_{a} [1]", out)
        self._vector("omega_err", "rate tracking error omega~_{a} [rad/s]", out)
        self._vector("xi_d", "reference xi_d,{a} at the sample time [1]", out)

    def _vector(self, name, description, kind):
        values = getattr(self, name)
        for i, axis in enumerate(AXES):
            var = Real(f"{name}[{i + 1}]", description=description.format(a=axis),
                       getter=lambda i=i: values[i], setter=lambda v, i=i: values.__setitem__(i, v), **kind)
            var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
            self.register_variable(var)

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback (its C++ error path corrupts the
        # interpreter state); a bad parameter is logged and refused at the first step.
        try:
            if not 0 <= self.method < len(METHODS):
                raise ValueError(f"method: expected 0, 1 or 2, got {self.method}")
            self._ctrl = RodriguesBacksteppingController(
                J=self.J, I_A=self.I_A, D_lin=self.D_lin, D_quad=self.D_quad, k1=self.k1,
                k2=self.k2, omega_o=self.omega_o, Ts=self.Ts, tau_max=self.tau_max,
                method=METHODS[self.method])
            self._ref = SinusoidalAttitudeReference(amplitude=self.ref_amplitude,
                                                    frequency=self.ref_frequency, phase=self.ref_phase)
        except (ValueError, TypeError) as exc:
            self._ctrl = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if self._ctrl is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if abs(step_size - self.Ts) > 1e-9 * self.Ts:
            self.log(f"communication step {step_size} s differs from Ts = {self.Ts} s",
                     status=Fmi2Status.error)
            return False
        try:
            return self._step(current_time)
        except (ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False

    def _step(self, current_time):
        xi_d, omega_d, omega_dot_d = self._ref.evaluate(current_time)
        ctrl = self._ctrl
        self.tau[:] = ctrl.step(self.xi, self.omega, xi_d, omega_d, omega_dot_d, self.leso_on)
        self.d_e[:] = ctrl.d_e
        self.xi_err[:] = ctrl.xi_err
        self.omega_err[:] = ctrl.omega_err
        self.xi_d[:] = xi_d
        return True

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state (observer, integrator,
        # filters, random generator): JSON-able copies, so serialisation is exact
        model = self._ctrl
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._ctrl is not None:
            self._ctrl.set_state(state["model"])
