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
step. Equations and reasons: controllers_fmu/adrc/agv_control.py, controllers_fmu/adrc/variable_eso.py.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.agv_control import STEERING_DEFAULTS, SteeringADRC
from controllers_fmu.adrc.variable_eso import FIXED_POLES, VGESO_DEFAULTS, VPPESO_DEFAULTS
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, scalar, vector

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
DEFAULTS = {**STEERING_DEFAULTS, "p_min": VPPESO_DEFAULTS["p_min"], **VGESO_DEFAULTS}
#: the observer's parameters, passed on as SteeringADRC's observer_options
OBSERVER_OPTIONS = ("fixed_poles", "p0", "p_min", "delta", "p_final", "r_start", "rate")

#: scalar outputs copied from the controller after each step
STEP_SCALARS = ("u0", "theta_ref_eff", "innovation")
#: x_hat[i] and poles[i], element by element
_PER_ELEMENT = tuple(zip(
    vector("x_hat", [0.0] * 3, "ESO estimate x_hat{i}(k+1) [{a}]", OUTPUT, labels=("rad", "rad/s", "rad/s2")),
    vector("poles", [0.0] * 3, "ESO pole {i} used in the last step [1]", OUTPUT)))


class AgvSteeringADRC(ModelSlave):
    """Steering ADRC: LQ + VPPESO / fixed ESO / VGESO, optional PI (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: AGV steering ADRC, discrete LQ + VPPESO (or fixed-pole ESO, VGESO), 100 Hz"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
    STEP_IS_TS = True

    VARIABLES = (
        scalar("observer", 0, "0 VPPESO, 1 fixed-pole ESO, 2 VGESO", PARAMETER),
        scalar("pi_on", False, "PI on the steering reference (paper Fig. 10)", PARAMETER),
        *(scalar(name, DEFAULTS[name], desc, PARAMETER) for name, desc in SCALARS),
        *vector("fixed_poles", FIXED_POLES, "fixed-pole ESO pole {i} [1]", PARAMETER),
        *vector("p0", VPPESO_DEFAULTS["p0"], "VPPESO pole {i} at zero error [1]", PARAMETER),
        *vector("delta", VPPESO_DEFAULTS["delta"], "VPPESO decay rate delta_{i} of pole {i} [1/rad]", PARAMETER),
        scalar("theta_ref", 0.0, "heading reference theta_d [rad]", INPUT),
        scalar("theta", 0.0, "measured heading theta [rad]", INPUT),
        scalar("u", 0.0, "steering voltage u, saturated [V]", OUTPUT),
        scalar("u0", 0.0, "LQ acceleration command u0 [rad/s2]", OUTPUT),
        scalar("theta_ref_eff", 0.0, "reference after the PI [rad]", OUTPUT),
        scalar("innovation", 0.0, "output estimation error e = theta - x_hat1 [rad]", OUTPUT),
        *(var for pair in _PER_ELEMENT for var in pair),
        *vector("L", [0.0] * 3, "discrete ESO gain l{i} used in the last step [{a}]", OUTPUT,
                labels=("1", "1/s", "1/s2")),
        *vector("K", [0.0] * 2, "LQ gain k{i} [{a}]", OUTPUT, labels=("V/rad", "V.s/rad")),
    )

    def make_model(self):
        opts = {name: getattr(self, name) for name in OBSERVER_OPTIONS}
        opts.update({name: list(opts[name]) for name in ("fixed_poles", "p0", "delta")})
        c = SteeringADRC(observer=int(self.observer), b0=self.b0, Ts=self.Ts, q1=self.q1, q2=self.q2, r=self.r,
                         lq_b0T=self.lq_b0T, u_max=self.u_max, pi_on=bool(self.pi_on), pi_kp=self.pi_kp,
                         pi_ki=self.pi_ki, observer_options=opts)
        self.K[:] = c.K.tolist()
        self._gains(c)
        return c

    def _gains(self, c):
        self.poles[:] = list(c.poles)
        self.L[:] = c.gain.tolist()

    def advance(self, current_time, step_size):
        c = self.model
        self.u = c.step(self.theta_ref, self.theta)
        for name in STEP_SCALARS:
            setattr(self, name, getattr(c, name))
        self.x_hat[:] = c.x_hat.tolist()
        self._gains(c)
