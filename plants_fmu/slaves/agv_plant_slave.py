"""AgvPlant: two-wheel differential-drive AGV with fluctuating friction and load (paper A).

Kinematics X_dot = V cos(theta), Y_dot = V sin(theta), theta_dot = omega. Each drive wheel
has a DC motor without inductance, T_m = (kr/kR)(u - ke*omega_wheel) (paper Table 1:
ke = 1, kr = 0.1, kR = 1), wheel inertia J = 0.005 kg.m2, radius r = 0.1 m, wheel mass
m = 1 kg, body mass M = 20 kg; rolling without slip on a track b:
(M + 2m + 2J/r^2) V_dot = G_L + G_R + F_ext and Jz_eff omega_dot = (b/2)(G_R - G_L) +
Jz_eff f_ext with G_i the net drive force of wheel i (motor torque minus the fluctuating
load torque and bearing drag, over r, minus the rolling resistance). Motor voltages
u_R = sat(u_V + u_theta), u_L = sat(u_V - u_theta), |u| <= u_supply. Disturbances: a
seeded uneven-floor rolling resistance, a payload step (load change) and a fluctuating
motor load torque. Fixed-step RK4 with substeps of at most dt_internal.

Effective gains: speed b_V = 0.087 m/s2/V, steering b_theta = 0.352 rad/s2/V (output
b_theta) -- the paper's b0 = 100 is 284 times larger. f_total = theta_ddot - b0_ref*u_theta
is the ADRC total disturbance for b0_ref = 100, f_theta = theta_ddot - b_theta*u_theta the
physical one.

Every parameter, its unit and the reason for its value: plants_fmu/models/agv.py
(AgvParameters), repeated in each variable's description.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar
from plants_fmu.models.agv import AgvParameters, parameter_table
from plants_fmu.models.agv import AgvPlant as AgvModel
from plants_fmu.models.parameters import fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

INITIAL = (("X0", "initial position X [m]"), ("Y0", "initial position Y [m]"), ("theta0", "initial heading [rad]"),
           ("V0", "initial speed [m/s]"), ("omega0", "initial yaw rate [rad/s]"))
INPUTS = (
    ("u_V", "speed voltage u_V (both motors) [V]"),
    ("u_theta", "steering voltage u_theta (+right, -left motor) [V]"),
    ("F_ext", "extra longitudinal force on the body [N]"),
    ("f_ext", "extra yaw acceleration disturbance [rad/s2]"),
)
OUTPUTS = (
    ("X", "position X [m]"),
    ("Y", "position Y [m]"),
    ("theta", "heading theta, continuous (not wrapped) [rad]"),
    ("V", "forward speed V [m/s]"),
    ("omega", "yaw rate omega [rad/s]"),
    ("u_L", "applied left motor voltage (saturated) [V]"),
    ("u_R", "applied right motor voltage (saturated) [V]"),
    ("f_theta", "physical steering disturbance theta_ddot - b_theta*u_theta [rad/s2]"),
    ("f_total", "ADRC total disturbance theta_ddot - b0_ref*u_theta [rad/s2]"),
    ("b_theta", "effective steering input gain b*kr/(kR*r*Jz_eff) [rad/s2/V]"),
)


class AgvPlant(ModelSlave):
    """Differential-drive AGV plant (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: two-wheel differential-drive AGV, DC motors, fluctuating friction (RK4)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    VARIABLES = (
        *parameter_rows(parameter_table(), unit=fmi_unit),
        *(scalar(name, 0.0, desc, PARAMETER) for name, desc in INITIAL),
        scalar("dt_internal", 0.0025, "largest internal RK4 step [s]", PARAMETER),
        *(scalar(name, 0.0, desc, INPUT) for name, desc in INPUTS),
        *(scalar(name, 0.0, desc, OUTPUT) for name, desc in OUTPUTS),
    )

    def make_model(self):
        plant = AgvModel(params=AgvParameters(**self.par), X0=self.X0, Y0=self.Y0, theta0=self.theta0, V0=self.V0,
                         omega0=self.omega0, dt_internal=self.dt_internal, t0=self._t0)
        self._outputs(plant)
        return plant

    def _outputs(self, p):
        self.X, self.Y, self.theta, self.V, self.omega = (float(v) for v in p.state[:5])
        self.u_L, self.u_R = p.applied
        d = p.disturbances()
        self.f_theta = d["f_theta"]
        self.f_total = d["f_total"]
        self.b_theta = p.params.b_theta

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size, self.u_V, self.u_theta, self.F_ext, self.f_ext)
        self._outputs(self.model)
