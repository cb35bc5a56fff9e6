"""AgvSpeedController: proportional speed loop of the AGV (paper A, eq. 25, Fig. 3).

u_V = sat(k (V_d - V), +-u_max) with the paper's k = 160 V/(m/s). The paper chose k "so
that the control voltage of the motor not to be saturated" without giving the limit; ours
is u_max = 12 V, half of the AGV's 24 V supply, the other half being left to the steering
voltage (the motors get u_V +- u_theta). Reasons: controllers_fmu/adrc/agv_control.py.
"""
from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.agv_control import SPEED_DEFAULTS, ProportionalSpeedController
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, scalar

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class AgvSpeedController(ModelSlave):
    """Proportional speed controller (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: AGV speed loop, u_V = sat(k (V_d - V)), k = 160"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    VARIABLES = (
        scalar("k", SPEED_DEFAULTS["k"], "proportional gain k [V.s/m]", PARAMETER),
        scalar("u_max", SPEED_DEFAULTS["u_max"], "speed voltage limit [V]", PARAMETER),
        scalar("V_d", 0.0, "speed set point V_d [m/s]", INPUT),
        scalar("V", 0.0, "measured speed V [m/s]", INPUT),
        scalar("u_V", 0.0, "speed voltage u_V, saturated [V]", OUTPUT),
    )

    def make_model(self):
        return ProportionalSpeedController(k=self.k, u_max=self.u_max)

    def advance(self, current_time, step_size):
        self.u_V = self.model.step(self.V_d, self.V)
