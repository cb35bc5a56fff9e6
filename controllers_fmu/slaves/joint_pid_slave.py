"""JointPID: decentralized discrete PID for one manipulator joint (paper B, Table 2).

One instance per joint, chosen by parameters only (Table 2: kp = 150, ki = 1, kd = 2 for
both joints). Per sample k (Ts = 1.1 ms on the controller's own sample clock t0 + k Ts:
one sample per communication step of Ts, every sample inside a longer step with the inputs
held), on the error e_k = q_d,k - q_k (measured encoder angle):

    P_k = kp e_k
    D_k = tau/(tau + Ts) D_{k-1} + kd/(tau + Ts) (e_k - e_{k-1})     (tau = derivative_filter_tau)
    I_k = I_{k-1} + ki Ts e_k                                          (anti-windup below)
    u_k = sat(P_k + I_k + D_k, +-u_max)

i.e. the backward-Euler discretisation of kp + ki/s + kd s/(tau s + 1) (the paper: backward
Euler for the controllers). Derivative filter: tau = 0 by default, i.e. the plain backward
difference kd (e_k - e_{k-1})/Ts of a "classic PID" (the paper mentions no filter); one
encoder count of joint 2 (1.55e-4 rad) then moves u by kd*1.55e-4/Ts = 0.28 V. No
derivative kick on the first sample (e_{-1} := e_0). Anti-windup (anti_windup): 0
clamping (default: the integrator holds while the output is saturated and the error
drives it further into saturation), 1 back-calculation (gain ki/kp), 2 none. With ki = 1
the integral is slow either way (1 V after 1 rad*s of error).

Inputs: q_d (reference from the IK), q (measured joint angle). Outputs: u (V), the error,
the integral term and the unlimited control. Algorithm: controllers_fmu/adrc/feedback.py (PID).

The whole internal state (integrator, derivative memory) is saved with the FMI
get/set/serialize FMU state functions.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.adrc.feedback import PID

#: Integer parameter anti_windup -> mode of controllers_fmu.adrc.feedback.PID
AW_MODES = ("clamping", "back_calculation", "none")


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class JointPID(Fmi2Slave):
    """Discrete PID of one joint on e = q_d - q (paper B, Table 2)."""

    author = "adrc-cosim"
    description = "Paper B: decentralized joint PID (backward Euler, optional derivative filter), 1.1 ms"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp = 150.0
        self.ki = 1.0
        self.kd = 2.0
        self.Ts = 0.0011
        self.derivative_filter_tau = 0.0
        self.u_max = 12.0
        self.anti_windup = 0
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("kp", description="proportional gain kp (Table 2: 150) [V/rad]", **par))
        self.register_variable(Real("ki", description="integral gain ki (Table 2: 1) [V/(rad.s)]", **par))
        self.register_variable(Real("kd", description="derivative gain kd (Table 2: 2) [V.s/rad]", **par))
        self.register_variable(Real("Ts", description="sample period Ts (normally the communication step) [s]",
                                    **par))
        self.register_variable(Real("derivative_filter_tau",
                                    description="time constant of the derivative filter, 0 = none [s]", **par))
        self.register_variable(Real("u_max", description="voltage limit |u| <= u_max [V]", **par))
        self.register_variable(Integer("anti_windup", description="anti-windup: 0 clamping, 1 back-calculation, "
                                                                  "2 none", **par))
        self.q_d = 0.0
        self.q = 0.0
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("q_d", description="reference joint angle q_d [rad]", **inp))
        self.register_variable(Real("q", description="measured joint angle q (encoder) [rad]", **inp))
        self.u = 0.0
        self.u_unsat = 0.0
        self.e = 0.0
        self.integral = 0.0
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("u", description="motor voltage u, limited to +-u_max [V]", **out))
        self.register_variable(Real("u_unsat", description="control before the limit P + I + D [V]", **out))
        self.register_variable(Real("e", description="tracking error q_d - q [rad]", **out))
        self.register_variable(Real("integral", description="integral term I [V]", **out))
        self._pid = None

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback; a bad parameter is logged and
        # refused at the first step.
        try:
            if not 0 <= self.anti_windup < len(AW_MODES):
                raise ValueError(f"anti_windup: expected 0, 1 or 2, got {self.anti_windup}")
            self._pid = PID(kp=self.kp, ki=self.ki, kd=self.kd, Ts=self.Ts,
                            derivative_filter_tau=self.derivative_filter_tau,
                            u_min=-self.u_max, u_max=self.u_max, anti_windup=AW_MODES[self.anti_windup])
        except (ValueError, TypeError) as exc:
            self._pid = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def do_step(self, current_time, step_size):
        if self._pid is None:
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
        pid = self._pid
        e = self.q_d - self.q
        self.u = pid.step(e)
        self.e = e
        self.u_unsat = pid.u_unsat
        self.integral = pid.integral

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state: JSON-able copies, so
        # serialisation is exact
        model = self._pid
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._pid is not None:
            self._pid.set_state(state["model"])
