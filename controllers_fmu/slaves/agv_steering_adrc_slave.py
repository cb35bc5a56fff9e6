"""AgvSteeringADRC: discrete steering ADRC of the AGV with a selectable ESO (paper A).

Observer (Integer parameter ``observer``): 0 the VPPESO, poles P_i(e) = p_min +
(p0_i - p_min) exp(-delta_i |e|) of the output estimation error e, gain recomputed every
sample by pole placement (paper eqs. 33-36, 43); 1 the fixed-pole ESO (fixed_poles, the
paper's [0.52, 0.53, 0.51]); 2 the VGESO baseline, the time-varying-gain ESO of Guo & Zhao
(gain scale r(t) = min(r_start e^(rate t), r0), triple pole 1 - r T, r0 = (1 - p_final)/T).
All three are the forward-Euler ESO x_hat(k+1) = A x_hat(k) + B u(k) + L(k) e(k) of
x = [theta, theta_dot, f], A = I + T*shift, B = [0, b0 T, 0].
Control: LQ gain K from Q = diag(q1, q2), R = r on A0 = [[1, T], [0, 1]], B0 = [0, lq_b0T]
(the paper's K = [1.6188, 0.7541] for T = 0.01, lq_b0T = 1); u0 = (lq_b0T/T) (-K)(x_hat -
[theta_ref, 0]) (acceleration), u = sat((u0 - x_hat3)/b0, +-u_max) (eq. 42). With pi_on, a
PI acts on the reference: theta_ref_eff = theta_ref + pi_kp e + pi_ki sum(T e), e = theta_ref
- theta (paper Fig. 10). The communication step must equal Ts. Outputs x_hat are the
prediction x_hat(k+1) (they describe the next sample), poles and L those used in the last
step. Equations and reasons: controllers_fmu/adrc/agv_control.py, variable_eso.py.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.agv_control import STEERING_DEFAULTS, SteeringADRC
from controllers_fmu.adrc.variable_eso import FIXED_POLES, VGESO_DEFAULTS, VPPESO_DEFAULTS

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

SCALARS = (
    ("b0", "observer and compensation input gain b0 [rad/s2/V]"),
    ("Ts", "sample period T, equal to the communication step [s]"),
    ("q1", "LQ state weight Q11 (angle) [1]"),
    ("q2", "LQ state weight Q22 (rate) [1]"),
    ("r", "LQ input weight R [1]"),
    ("lq_b0T", "model input gain b0*T of the LQ design [rad/s/V]"),
    ("u_max", "steering voltage limit [V]"),
    ("pi_kp", "PI proportional gain on the reference [1]"),
    ("pi_ki", "PI integral gain on the reference [1/s]"),
    ("p_min", "VPPESO limit pole p_min for large errors [1]"),
    ("p_final", "VGESO pole at full gain [1]"),
    ("r_start", "VGESO initial gain scale r(0) [rad/s]"),
    ("rate", "VGESO gain growth rate a [1/s]"),
)


class AgvSteeringADRC(Fmi2Slave):
    """Steering ADRC: LQ + VPPESO / fixed ESO / VGESO, optional PI (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: AGV steering ADRC, discrete LQ + VPPESO (or fixed-pole ESO, VGESO), 100 Hz"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = STEERING_DEFAULTS
        self.observer = 0
        self.pi_on = False
        self.b0, self.Ts, self.q1, self.q2, self.r = d["b0"], d["Ts"], d["q1"], d["q2"], d["r"]
        self.lq_b0T, self.u_max, self.pi_kp, self.pi_ki = d["lq_b0T"], d["u_max"], d["pi_kp"], d["pi_ki"]
        self.p_min = VPPESO_DEFAULTS["p_min"]
        self.p_final, self.r_start, self.rate = (VGESO_DEFAULTS[k] for k in ("p_final", "r_start", "rate"))
        self.fixed_poles = list(FIXED_POLES)
        self.p0 = list(VPPESO_DEFAULTS["p0"])
        self.delta = list(VPPESO_DEFAULTS["delta"])
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Integer("observer", description="0 VPPESO, 1 fixed-pole ESO, 2 VGESO", **par))
        self.register_variable(Boolean("pi_on", description="PI on the steering reference (paper Fig. 10)", **par))
        for name, desc in SCALARS:
            self.register_variable(Real(name, description=desc, **par))
        self._vector("fixed_poles", "fixed-pole ESO pole {i} [1]", par)
        self._vector("p0", "VPPESO pole {i} at zero error [1]", par)
        self._vector("delta", "VPPESO decay rate delta_{i} of pole {i} [1/rad]", par)

        self.theta_ref = self.theta = 0.0
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("theta_ref", description="heading reference theta_d [rad]", **inp))
        self.register_variable(Real("theta", description="measured heading theta [rad]", **inp))

        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.u = self.u0 = self.theta_ref_eff = self.innovation = 0.0
        self.x_hat = [0.0, 0.0, 0.0]
        self.poles = [0.0, 0.0, 0.0]
        self.L = [0.0, 0.0, 0.0]
        self.K = [0.0, 0.0]
        self.register_variable(Real("u", description="steering voltage u, saturated [V]", **out))
        self.register_variable(Real("u0", description="LQ acceleration command u0 [rad/s2]", **out))
        self.register_variable(Real("theta_ref_eff", description="reference after the PI [rad]", **out))
        self.register_variable(Real("innovation", description="output estimation error e = theta - x_hat1 [rad]", **out))
        units = ("rad", "rad/s", "rad/s2")
        for i in range(3):
            self._elem("x_hat", i, f"ESO estimate x_hat{i + 1}(k+1) [{units[i]}]", out)
            self._elem("poles", i, f"ESO pole {i + 1} used in the last step [1]", out)
        for i, u in enumerate(("1", "1/s", "1/s2")):
            self._elem("L", i, f"discrete ESO gain l{i + 1} used in the last step [{u}]", out)
        for i, u in enumerate(("V/rad", "V.s/rad")):
            self._elem("K", i, f"LQ gain k{i + 1} [{u}]", out)
        self._c = None

    def _elem(self, name, i, description, kind):
        values = getattr(self, name)
        var = Real(f"{name}[{i + 1}]", description=description,
                   getter=lambda: values[i], setter=lambda v: values.__setitem__(i, v), **kind)
        var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
        self.register_variable(var)

    def _vector(self, name, description, kind):
        for i in range(3):
            self._elem(name, i, description.format(i=i + 1), kind)

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback (its C++ error path corrupts the
        # interpreter state); a bad parameter is logged and refused at the first step.
        try:
            opts = {"fixed_poles": list(self.fixed_poles), "p0": list(self.p0), "p_min": self.p_min,
                    "delta": list(self.delta), "p_final": self.p_final, "r_start": self.r_start,
                    "rate": self.rate}
            self._c = SteeringADRC(observer=int(self.observer), b0=self.b0, Ts=self.Ts, q1=self.q1,
                                   q2=self.q2, r=self.r, lq_b0T=self.lq_b0T, u_max=self.u_max,
                                   pi_on=bool(self.pi_on), pi_kp=self.pi_kp, pi_ki=self.pi_ki,
                                   observer_options=opts)
            self.K[:] = self._c.K.tolist()
            self.poles[:] = list(self._c.poles)
            self.L[:] = self._c.gain.tolist()
        except (ValueError, TypeError) as exc:
            self._c = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if self._c is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if abs(step_size - self.Ts) > 1e-9 * self.Ts:
            self.log(f"communication step {step_size} s differs from Ts = {self.Ts} s", status=Fmi2Status.error)
            return False
        try:
            c = self._c
            self.u = c.step(self.theta_ref, self.theta)
            self.u0 = c.u0
            self.theta_ref_eff = c.theta_ref_eff
            self.innovation = c.innovation
            self.x_hat[:] = c.x_hat.tolist()
            self.poles[:] = list(c.poles)
            self.L[:] = c.gain.tolist()
        except (ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False
        return True

    def _get_fmu_state(self):
        c = self._c
        return {"vars": super()._get_fmu_state(), "model": None if c is None else c.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._c is not None:
            self._c.set_state(state["model"])
