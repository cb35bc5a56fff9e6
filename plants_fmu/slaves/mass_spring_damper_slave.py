"""MassSpringDamper: m x'' + c x' + k x = F + F_d, a plant for the general ADRC blocks (no paper).

Advanced exactly over each communication step with F and F_d held (ZOH). For position control
by a second-order ADRC, b0 = 1/m. Parameters and why they were chosen:
plants_fmu/models/linear_plants.py (MassSpringDamperParameters).
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar
from plants_fmu.models.linear_plants import MassSpringDamperParameters, ZohLinearPlant, mass_spring_damper, \
    parameter_table
from plants_fmu.models.parameters import fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class MassSpringDamper(ModelSlave):
    """Mass on a spring and damper, with a force input and a disturbance force."""

    author = "adrc-cosim"
    description = "Mass-spring-damper, exact ZOH steps: a plant for the ADRC blocks"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.001)

    VARIABLES = (
        *parameter_rows(parameter_table(MassSpringDamperParameters()), unit=fmi_unit),
        scalar("x0", 0.0, "initial position [m]", PARAMETER),
        scalar("F", 0.0, "actuator force F [N]", INPUT),
        scalar("F_d", 0.0, "disturbance force F_d [N]", INPUT),
        scalar("x", 0.0, "position x [m]", OUTPUT),
        scalar("v", 0.0, "velocity v [m/s]", OUTPUT),
    )

    def make_model(self):
        A, B = mass_spring_damper(MassSpringDamperParameters(**self.par))
        self.x, self.v = self.x0, 0.0
        return ZohLinearPlant(A, B, (self.x0, 0.0))

    def advance(self, current_time, step_size):
        self.x, self.v = self.model.step(step_size, (self.F, self.F_d)).tolist()
