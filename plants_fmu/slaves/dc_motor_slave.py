"""DCMotor: a permanent-magnet DC motor, a plant for the general ADRC blocks (no paper).

L_a di/dt = V - R_a i - K_e omega, J domega/dt = K_t i - c omega - tau_L, dtheta/dt = omega,
advanced exactly over each communication step with V and tau_L held (ZOH). For speed control
by a first-order ADRC, b0 = K_t/(J R_a) = 1250 rad/(s2.V) with the default parameters.
Parameters and why they were chosen: plants_fmu/models/linear_plants.py (DCMotorParameters).
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar
from plants_fmu.models.linear_plants import DCMotorParameters, ZohLinearPlant, dc_motor, parameter_table
from plants_fmu.models.parameters import fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class DCMotor(ModelSlave):
    """Permanent-magnet DC motor with a load-torque input."""

    author = "adrc-cosim"
    description = "DC motor (armature circuit + rotor), exact ZOH steps: a plant for the ADRC blocks"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.001)

    VARIABLES = (
        *parameter_rows(parameter_table(DCMotorParameters()), unit=fmi_unit),
        scalar("V", 0.0, "armature voltage V [V]", INPUT),
        scalar("tau_L", 0.0, "load torque tau_L [N.m]", INPUT),
        scalar("theta", 0.0, "shaft angle theta [rad]", OUTPUT),
        scalar("omega", 0.0, "shaft speed omega [rad/s]", OUTPUT),
        scalar("i", 0.0, "armature current i [A]", OUTPUT),
    )

    def make_model(self):
        A, B = dc_motor(DCMotorParameters(**self.par))
        return ZohLinearPlant(A, B, (0.0, 0.0, 0.0))

    def advance(self, current_time, step_size):
        self.theta, self.omega, self.i = self.model.step(step_size, (self.V, self.tau_L)).tolist()
