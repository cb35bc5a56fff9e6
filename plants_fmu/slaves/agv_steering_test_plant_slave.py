"""AgvSteeringTestPlant: the paper's steering model theta_ddot = b*u + f (paper A, eq. 26).

A double integrator with input gain b (default the paper's b0 = 100, so the ADRC's model
is exact) and a step disturbance f = f_step for t >= t_step (default amplitude 1 from
t = 0: the paper's ESO test, Figs. 4-8), plus the input f_ext. It is the plant of the ESO
comparison and of the ADRC step responses (Figs. 9-11): the true states theta, omega and
the total disturbance f_total = f + f_ext + (b - b0_ref) u are outputs, so the estimation
errors of an observer can be measured. The disturbance is held over each internal step
(value at its start); RK4 is exact for the piecewise-constant acceleration.

Parameters and their reasons: plants_fmu/models/agv.py (SteeringTestParameters).
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar
from plants_fmu.models.agv import SteeringTestParameters, SteeringTestPlant, SubstepLimitError, parameter_table
from plants_fmu.models.parameters import fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class AgvSteeringTestPlant(ModelSlave):
    """The paper's steering model with a step disturbance (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: steering model theta_ddot = b u + f with a step disturbance (ESO test plant)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=0.01)

    VARIABLES = (
        *parameter_rows(parameter_table(SteeringTestParameters()), unit=fmi_unit),
        scalar("theta0", 0.0, "initial angle [rad]", PARAMETER),
        scalar("omega0", 0.0, "initial rate [rad/s]", PARAMETER),
        scalar("dt_internal", 0.01, "largest internal step [s]", PARAMETER),
        scalar("u", 0.0, "control input u [V]", INPUT),
        scalar("f_ext", 0.0, "extra disturbance acceleration [rad/s2]", INPUT),
        scalar("theta", 0.0, "true angle theta (x1) [rad]", OUTPUT),
        scalar("omega", 0.0, "true rate theta_dot (x2) [rad/s]", OUTPUT),
        scalar("f", 0.0, "step disturbance f [rad/s2]", OUTPUT),
        scalar("f_total", 0.0, "total disturbance f + f_ext + (b - b0_ref) u (x3) [rad/s2]", OUTPUT),
    )

    def make_model(self):
        plant = SteeringTestPlant(params=SteeringTestParameters(**self.par), theta0=self.theta0, omega0=self.omega0,
                                  dt_internal=self.dt_internal, t0=self._t0)
        self._outputs(plant)
        return plant

    def _outputs(self, p):
        self.theta, self.omega, self.f, self.f_total = p.theta, p.omega, p.f, p.f_total

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size, self.u, self.f_ext)
        self._outputs(self.model)

    def step_error(self, current_time, exc):
        if isinstance(exc, SubstepLimitError):  # dt_internal too small for this step: refused before any work
            return f"bad parameter: {exc}"
        return super().step_error(current_time, exc)
