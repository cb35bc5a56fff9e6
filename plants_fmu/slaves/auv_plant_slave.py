"""AuvPlant: attitude dynamics of the negative-buoyancy quad tilt-rotor AUV (paper C).

Rodrigues-parameter kinematics xi_dot = H(xi) omega, H = (I + S(xi) + xi xi^T)/2, and
(J + I_A) omega_dot = -S(omega) J omega - C(omega) omega - D(omega) - c_joint omega + tau + d
with C(omega) = S(I_A omega), D(omega) = D_lin omega + D_quad |omega| omega (paper eq. 2).
The commanded torque tau is saturated to the thruster limits (15 N per thruster on arms
l1, l2) and held over the communication step; fixed-step RK4 with internal steps of at most
dt_internal. Disturbance d: the hanging weight d_hang, the transition-mode torques (rotor
tilt 0 -> alpha_final during [t_tilt_start, t_tilt_start + tilt_duration], hydrofoil torque
growing with the forward speed, servo reaction, thrust-line moment) when
transition_enabled, and the input d_ext. Outputs xi, omega carry seeded Gaussian sensor
noise; xi_true, omega_true are the noise-free state. Near the Rodrigues singularity
(rotation of +-pi, |xi| > xi_limit) the step ends with an error.

Every parameter, its unit and the reason for its value: plants_fmu/models/auv.py
(AuvParameters), repeated in each variable's description.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar, vector
from plants_fmu.models.auv import AuvAttitudePlant, AuvParameters, parameter_table
from plants_fmu.models.parameters import fmi_unit

AXES = ("x", "y", "z")
_ZERO = (0.0, 0.0, 0.0)


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def _vec(name, description, kind):
    return vector(name, _ZERO, description, kind, labels=AXES)


class AuvPlant(ModelSlave):
    """NQTAUV attitude plant with the paper's disturbances (paper C)."""

    author = "adrc-cosim"
    description = "Paper C: quad tilt-rotor AUV attitude plant (Rodrigues parameters, RK4)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=70.0, step_size=0.01)

    VARIABLES = (
        *parameter_rows(parameter_table(), vector_description="{doc} {{a}} [{unit}]", labels=AXES, unit=fmi_unit),
        *_vec("xi0", "initial Rodrigues parameter xi_{a} [1]", PARAMETER),
        *_vec("omega0", "initial body rate omega_{a} [rad/s]", PARAMETER),
        scalar("dt_internal", 0.002, "largest internal RK4 step [s]", PARAMETER),
        *_vec("tau", "commanded control torque about {a} [N.m]", INPUT),
        *_vec("d_ext", "extra disturbance torque about {a} [N.m]", INPUT),
        *_vec("xi", "measured Rodrigues parameter xi_{a} (with sensor noise) [1]", OUTPUT),
        *_vec("omega", "measured body rate omega_{a} (with gyro noise) [rad/s]", OUTPUT),
        *_vec("xi_true", "true Rodrigues parameter xi_{a} [1]", OUTPUT),
        *_vec("omega_true", "true body rate omega_{a} [rad/s]", OUTPUT),
        *_vec("d", "disturbance torque d_{a} acting on the vehicle [N.m]", OUTPUT),
        *_vec("tau_applied", "applied (saturated) torque about {a} [N.m]", OUTPUT),
        scalar("tilt", 0.0, "rotor tilt angle alpha [rad]", OUTPUT),
        scalar("speed", 0.0, "forward speed U [m/s]", OUTPUT),
    )

    def make_model(self):
        params = AuvParameters(**{k: tuple(v) if isinstance(v, list) else v for k, v in self.par.items()})
        plant = AuvAttitudePlant(params=params, xi0=self.xi0, omega0=self.omega0, dt_internal=self.dt_internal,
                                 t0=self._t0)
        self._outputs(plant)
        return plant

    def _outputs(self, plant):
        (self.xi[:], self.omega[:], self.xi_true[:], self.omega_true[:], self.d[:],
         self.tau_applied[:], self.tilt, self.speed) = plant.outputs()

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size, self.tau, self.d_ext)
        self._outputs(self.model)

    def step_error(self, current_time, exc):
        return str(exc)
