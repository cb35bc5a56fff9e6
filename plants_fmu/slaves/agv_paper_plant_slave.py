"""AgvPaperPlant: paper A's own simulation model of the AGV (eqs. 1-2, 25-26, 39).

Kinematics X_dot = V cos(theta), Y_dot = V sin(theta); steering theta_ddot = b0 u_theta + f;
speed V_dot = b_V u_V (b0 = 100, b_V = 1/M): the inner loops as the paper's transfer
functions, the plant of the paper's Fig. 12. The disturbance f is a step (f_step at
t_step) plus an optional white part, and the measured heading theta_meas carries optional
white noise (both seeded). Outputs: the true states, theta_meas and the total disturbance
f_total = f + f_ext + (b0 - b0_ref) u_theta (the ADRC's x3).

Equations and parameter reasons: plants_fmu/models/agv_paper.py.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar
from plants_fmu.models.agv_paper import PaperAgvModel, PaperAgvParameters, parameter_table
from plants_fmu.models.parameters import SubstepLimitError, fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

INITIAL = (("X0", "initial position X [m]"), ("Y0", "initial position Y [m]"), ("theta0", "initial heading [rad]"),
           ("omega0", "initial rate [rad/s]"), ("V0", "initial speed [m/s]"))
INPUTS = (("u_V", "speed command u_V [V]"), ("u_theta", "steering command u_theta [V]"),
          ("f_ext", "extra disturbance acceleration [rad/s2]"))
OUTPUTS = (("X", "position X [m]"), ("Y", "position Y [m]"), ("theta", "true heading theta (x1) [rad]"),
           ("omega", "true rate theta_dot (x2) [rad/s]"), ("V", "forward speed V [m/s]"),
           ("theta_meas", "measured heading theta + noise [rad]"), ("f", "steering disturbance f [rad/s2]"),
           ("f_total", "total disturbance f + f_ext + (b0 - b0_ref) u_theta (x3) [rad/s2]"))


class AgvPaperPlant(ModelSlave):
    """The paper's inner-loop model of the AGV (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: the paper's AGV model, kinematics + theta_ddot = b0 u + f + V_dot = b_V u_V"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    VARIABLES = (
        *parameter_rows(parameter_table(), unit=fmi_unit),
        *(scalar(name, 0.0, desc, PARAMETER) for name, desc in INITIAL),
        scalar("dt_internal", 0.01, "largest internal RK4 step [s]", PARAMETER),
        *(scalar(name, 0.0, desc, INPUT) for name, desc in INPUTS),
        *(scalar(name, 0.0, desc, OUTPUT) for name, desc in OUTPUTS),
    )

    def make_model(self):
        plant = PaperAgvModel(params=PaperAgvParameters(**self.par), X0=self.X0, Y0=self.Y0, theta0=self.theta0,
                              omega0=self.omega0, V0=self.V0, dt_internal=self.dt_internal, t0=self._t0)
        self._outputs(plant)
        return plant

    def _outputs(self, p):
        self.X, self.Y, self.theta, self.omega, self.V = (float(x) for x in p.state)
        self.theta_meas, self.f, self.f_total = p.theta_meas, p.f, p.f_total

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size, self.u_V, self.u_theta, self.f_ext)
        self._outputs(self.model)

    def step_error(self, current_time, exc):
        if isinstance(exc, SubstepLimitError):  # dt_internal too small for this step: refused before any work
            return f"bad parameter: {exc}"
        return super().step_error(current_time, exc)
