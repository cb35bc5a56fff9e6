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

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.feedback import PID
from controllers_fmu.adrc.sampling import run_samples
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, choose, scalar

#: Integer parameter anti_windup -> mode of controllers_fmu.adrc.feedback.PID
AW_MODES = ("clamping", "back_calculation", "none")

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class JointPID(ModelSlave):
    """Discrete PID of one joint on e = q_d - q (paper B, Table 2)."""

    author = "adrc-cosim"
    description = "Paper B: decentralized joint PID (backward Euler, optional derivative filter), 1.1 ms"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    VARIABLES = (
        scalar("kp", 150.0, "proportional gain kp (Table 2: 150) [V/rad]", PARAMETER),
        scalar("ki", 1.0, "integral gain ki (Table 2: 1) [V/(rad.s)]", PARAMETER),
        scalar("kd", 2.0, "derivative gain kd (Table 2: 2) [V.s/rad]", PARAMETER),
        scalar("Ts", 0.0011, "sample period Ts (normally the communication step) [s]", PARAMETER),
        scalar("derivative_filter_tau", 0.0, "time constant of the derivative filter, 0 = none [s]", PARAMETER),
        scalar("u_max", 12.0, "voltage limit |u| <= u_max [V]", PARAMETER),
        scalar("anti_windup", 0, "anti-windup: 0 clamping, 1 back-calculation, 2 none", PARAMETER),
        scalar("q_d", 0.0, "reference joint angle q_d [rad]", INPUT),
        scalar("q", 0.0, "measured joint angle q (encoder) [rad]", INPUT),
        scalar("u", 0.0, "motor voltage u, limited to +-u_max [V]", OUTPUT),
        scalar("u_unsat", 0.0, "control before the limit P + I + D [V]", OUTPUT),
        scalar("e", 0.0, "tracking error q_d - q [rad]", OUTPUT),
        scalar("integral", 0.0, "integral term I [V]", OUTPUT),
    )

    def make_model(self):
        mode = choose("anti_windup", self.anti_windup, AW_MODES)
        return PID(kp=self.kp, ki=self.ki, kd=self.kd, Ts=self.Ts, derivative_filter_tau=self.derivative_filter_tau,
                   u_min=-self.u_max, u_max=self.u_max, anti_windup=mode)

    def advance(self, current_time, step_size):
        run_samples(self._sample, current_time, step_size, self._t0, self.Ts)

    def _sample(self):
        pid = self.model
        e = self.q_d - self.q
        self.u = pid.step(e)
        self.e = e
        self.u_unsat = pid.u_unsat
        self.integral = pid.integral
