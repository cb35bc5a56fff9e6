"""ManipulatorPlant: the PM2R planar 2R arm of paper B with gravity, geared DC motors and encoders.

Rigid-body dynamics M(q) q_dd + C(q, q_d) q_d + g(q) = tau_d - tau_f in terms of the paper's
p1..p5 (Table 1), motor rotors reflected through the gears eta = (1/36, 1/20.25), drive
torque tau_d = k_I/(R eta) (u - k_eps q_d/eta) (paper eq. 13), viscous and smooth Coulomb
(tanh(q_d/v_s)) friction at motor and joint, voltage saturation |u| <= u_max = 12 V held
over the step, fixed-step RK4 with internal steps of at most dt_internal (two per 1.1 ms
sample by default). Output q is the encoder reading: 500 impulses/rev on each motor shaft,
counted x4 (encoder_edges), converted to the joint angle; q_true, qd_true, x, y are the
noise-free state and end-effector position x = L1 s1 + L2 s12, y = -L1 c1 - L2 c12 (paper
eq. 24). m_payload is the E2 end-effector mass (0.2 kg; 0 in E1). Starts at rest at
q = (0, 0), end effector at (0, -0.43) m.

Every parameter, its unit and the reason for its value: plants_fmu/models/manipulator.py
(ManipulatorParameters), repeated in each variable's description. The true input gain at
the joints, b = [M^-1]_jj k_I/(R eta), is (6.85, 31.7) rad/s^2/V at q = (0, 0) in E1 and
(6.56, 15.6) in E2, against the paper's b_hat = 2.

The whole internal state (plant state, last voltage) is saved with the FMI
get/set/serialize FMU state functions.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, parameter_rows, scalar, vector
from plants_fmu.models.manipulator import ManipulatorParameters, input_gain, parameter_table
from plants_fmu.models.manipulator import ManipulatorPlant as _Model
from plants_fmu.models.parameters import fmi_unit

JOINTS = ("joint 1", "joint 2")


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


def _vec(name, description, kind):
    return vector(name, (0.0, 0.0), description, kind, labels=JOINTS)


class ManipulatorPlant(ModelSlave):
    """PM2R planar manipulator plant (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: 2-DOF planar manipulator PM2R, gravity, geared DC motors, friction, encoders (RK4)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    VARIABLES = (
        *parameter_rows(parameter_table(), vector_description="{doc} ({{j}}) [{unit}]", labels=JOINTS,
                        unit=fmi_unit),
        *_vec("q0", "initial joint angle, {j} [rad]", PARAMETER),
        *_vec("qd0", "initial joint velocity, {j} [rad/s]", PARAMETER),
        scalar("dt_internal", 0.00055, "largest internal RK4 step [s]", PARAMETER),
        *_vec("u", "motor voltage command, {j} (saturated to +-u_max) [V]", INPUT),
        *_vec("q", "measured joint angle (motor encoder through the gear), {j} [rad]", OUTPUT),
        *_vec("q_true", "true joint angle, {j} [rad]", OUTPUT),
        *_vec("qd_true", "true joint velocity, {j} [rad/s]", OUTPUT),
        *_vec("u_applied", "applied (saturated) motor voltage, {j} [V]", OUTPUT),
        scalar("x", 0.0, "end-effector x = L1 s1 + L2 s12 (true) [m]", OUTPUT),
        scalar("y", 0.0, "end-effector y = -L1 c1 - L2 c12 (true) [m]", OUTPUT),
        *_vec("b0_true", "true input gain b_{j} = [M^-1]_jj k_I/(R eta) at the initial configuration, to "
              "compare with the controllers' b_hat [rad/(s2.V)]", OUTPUT),
    )

    def make_model(self):
        params = ManipulatorParameters(**{k: tuple(v) if isinstance(v, list) else v for k, v in self.par.items()})
        plant = _Model(params=params, q0=self.q0, qd0=self.qd0, dt_internal=self.dt_internal, t0=self._t0)
        self.b0_true[:] = input_gain(params, self.q0[1])
        self._outputs(plant)
        return plant

    def _outputs(self, plant):
        q, qt, qd, ua = self.q, self.q_true, self.qd_true, self.u_applied
        q[0], q[1], qt[0], qt[1], qd[0], qd[1], ua[0], ua[1], self.x, self.y = plant.outputs()

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size, self.u)
        self._outputs(self.model)
