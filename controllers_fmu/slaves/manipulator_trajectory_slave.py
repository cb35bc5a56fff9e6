"""ManipulatorTrajectory: rectangle path with LSPB timing and closed-loop Jacobian IK (paper B).

Designed trajectory (paper section 5.1): the rectangle centred at (Ox, Oy) = (0.25, 0) m
with sides Rx = 0.15 m, Ry = 0.5 m (x in 0.175..0.325, y in -0.25..0.25), one cycle of
cycle_time = 6 s, four sections of T/4, each an LSPB profile with blend time
Tb = blend_fraction * T = T/24 and V = d/(T/4 - Tb); n_cycles = 3 cycles from start_corner
0 (bottom-left, nearest the rest point) counter-clockwise (direction = 1), then rest.

Reference trajectory (section 5.2, eq. 27): q_dot = J_A^-1 (v_d + alpha (x_d - x(q))),
alpha = 5 1/s, integrated inside this FMU with forward Euler at the communication step,
from q0 = (0, 0), on its OWN integrated q (not the measured joint angles). Where
|det J_A| = |L1 L2 sin q2| < det_min the joint velocity is held at the last regular value;
at the singular start q = (0, 0) no such value exists and the damped-least-squares
solution of the first sample (damping dls_damping) is held until the elbow has bent to
|sin q2| >= det_min/(L1 L2) (0.42 s); the CLIK term then brings the reference onto the
designed trajectory (within 0.6 mm by 1.5 s).

Outputs at the communication point t_k: q_d, qd_dot (the CLIK velocity at t_k), the
designed point x_d, y_d and velocity vx_d, vy_d, the side it is on (1 bottom, 2 right,
3 top, 4 left), the direct kinematics x_ik, y_ik of q_d and the singular-hold flag. Put
this component last in a Gauss-Seidel order (it has no inputs) so that a controller
stepped at t_k reads the reference of t_k. Algorithm: controllers_fmu/adrc/trajectory.py.

The whole internal state (IK joint state and held velocity, sample time) is saved with
the FMI get/set/serialize FMU state functions.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.trajectory import JacobianIK, RectangleLSPBPath, TrajectoryGenerator
from controllers_fmu.slavekit import OUTPUT, PARAMETER, ModelSlave, scalar, vector

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

#: (name, default, description) of the parameters, Real then Integer
PARAMETERS = (
    ("Ox", 0.25, "rectangle centre O_x [m]"), ("Oy", 0.0, "rectangle centre O_y [m]"),
    ("Rx", 0.15, "horizontal side length R_x [m]"), ("Ry", 0.5, "vertical side length R_y [m]"),
    ("cycle_time", 6.0, "time T of one cycle (four sections of T/4) [s]"),
    ("blend_fraction", 1.0 / 24.0, "LSPB blend time as a fraction of T (paper: Tb = T/24) [1]"),
    ("t_start", 0.0, "start time of the first section [s]"),
    ("L1", 0.25, "link 1 length used by the IK [m]"), ("L2", 0.18, "link 2 length used by the IK [m]"),
    ("alpha", 5.0, "CLIK error gain alpha (paper: 5) [1/s]"),
    ("det_min", 0.3 * 0.25 * 0.18, "singular region |det J_A| < det_min: joint velocities held [m2]"),
    ("dls_damping", 0.01, "damping lambda of the damped-least-squares start at a singular q0 [m]"),
    ("n_cycles", 3, "number of cycles; afterwards the point rests at the start corner"),
    ("start_corner", 0, "start corner: 0 bottom-left, 1 bottom-right, 2 top-right, 3 top-left"),
    ("direction", 1, "1 counter-clockwise, -1 clockwise"),
)
#: (name, start, description) of the outputs set from the generator after each step
OUTPUTS = (
    ("x_d", 0.0, "designed end-effector x_d [m]"), ("y_d", 0.0, "designed end-effector y_d [m]"),
    ("vx_d", 0.0, "designed velocity vx_d [m/s]"), ("vy_d", 0.0, "designed velocity vy_d [m/s]"),
    ("side", 1.0, "rectangle side of the designed point: 1 bottom, 2 right, 3 top, 4 left [1]"),
    ("singular", 0.0, "1 while the singular-region velocity hold is active, else 0 [1]"),
)


class ManipulatorTrajectory(ModelSlave):
    """Designed rectangle trajectory + closed-loop Jacobian inverse kinematics (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: rectangle LSPB path and closed-loop Jacobian inverse kinematics (CLIK)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    # x_ik, y_ik are computed when asked for (two sines and cosines not needed every step)
    VARIABLES = (
        *(scalar(name, default, desc, PARAMETER) for name, default, desc in PARAMETERS),
        *vector("q0", (0.0, 0.0), "initial IK joint angle q_{j} [rad]", PARAMETER),
        *vector("q_d", (0.0, 0.0), "reference joint angle q_d,{j} (IK state) [rad]", OUTPUT),
        *vector("qd_dot", (0.0, 0.0), "reference joint velocity qd_dot,{j} (CLIK) [rad/s]", OUTPUT),
        *(scalar(name, start, desc, OUTPUT) for name, start, desc in OUTPUTS),
        scalar("x_ik", 0.0, "direct kinematics x of q_d (reference trajectory) [m]", OUTPUT,
               getter=lambda s: s.model.x_ik if s.model else 0.0),
        scalar("y_ik", 0.0, "direct kinematics y of q_d (reference trajectory) [m]", OUTPUT,
               getter=lambda s: s.model.y_ik if s.model else 0.0),
    )

    def make_model(self):
        path = RectangleLSPBPath(centre=(self.Ox, self.Oy), size=(self.Rx, self.Ry), cycle_time=self.cycle_time,
                                 blend_time=self.blend_fraction * self.cycle_time, n_cycles=self.n_cycles,
                                 start_corner=self.start_corner, direction=self.direction, t_start=self.t_start)
        ik = JacobianIK(L1=self.L1, L2=self.L2, alpha=self.alpha, det_min=self.det_min,
                        dls_damping=self.dls_damping, q0=self.q0)
        gen = TrajectoryGenerator(path=path, ik=ik)
        gen.start(self._t0)
        self._outputs(gen)
        return gen

    def _outputs(self, g):
        self.q_d[:] = g.q_d
        self.qd_dot[:] = g.qd_dot
        self.x_d, self.y_d, self.vx_d, self.vy_d = g.x_d, g.y_d, g.vx_d, g.vy_d
        self.side = float(g.side)
        self.singular = 1.0 if g.singular else 0.0

    def advance(self, current_time, step_size):
        self.model.step(current_time, step_size)
        self._outputs(self.model)
