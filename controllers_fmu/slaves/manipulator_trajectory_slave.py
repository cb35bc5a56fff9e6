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
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.trajectory import JacobianIK, RectangleLSPBPath, TrajectoryGenerator


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class ManipulatorTrajectory(Fmi2Slave):
    """Designed rectangle trajectory + closed-loop Jacobian inverse kinematics (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: rectangle LSPB path and closed-loop Jacobian inverse kinematics (CLIK)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Ox = 0.25
        self.Oy = 0.0
        self.Rx = 0.15
        self.Ry = 0.5
        self.cycle_time = 6.0
        self.blend_fraction = 1.0 / 24.0
        self.n_cycles = 3
        self.start_corner = 0
        self.direction = 1
        self.t_start = 0.0
        self.L1 = 0.25
        self.L2 = 0.18
        self.alpha = 5.0
        self.det_min = 0.3 * 0.25 * 0.18
        self.dls_damping = 0.01
        self.q0 = [0.0, 0.0]
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, desc in (
                ("Ox", "rectangle centre O_x [m]"), ("Oy", "rectangle centre O_y [m]"),
                ("Rx", "horizontal side length R_x [m]"), ("Ry", "vertical side length R_y [m]"),
                ("cycle_time", "time T of one cycle (four sections of T/4) [s]"),
                ("blend_fraction", "LSPB blend time as a fraction of T (paper: Tb = T/24) [1]"),
                ("t_start", "start time of the first section [s]"),
                ("L1", "link 1 length used by the IK [m]"), ("L2", "link 2 length used by the IK [m]"),
                ("alpha", "CLIK error gain alpha (paper: 5) [1/s]"),
                ("det_min", "singular region |det J_A| < det_min: joint velocities held [m2]"),
                ("dls_damping", "damping lambda of the damped-least-squares start at a singular q0 [m]")):
            self.register_variable(Real(name, description=desc, **par))
        for name, desc in (
                ("n_cycles", "number of cycles; afterwards the point rests at the start corner"),
                ("start_corner", "start corner: 0 bottom-left, 1 bottom-right, 2 top-right, 3 top-left"),
                ("direction", "1 counter-clockwise, -1 clockwise")):
            self.register_variable(Integer(name, description=desc, **par))
        self._vector("q0", "initial IK joint angle q_{j} [rad]", par)

        self.q_d = [0.0, 0.0]
        self.qd_dot = [0.0, 0.0]
        self.x_d = self.y_d = self.vx_d = self.vy_d = 0.0
        self.side = 1.0
        self.singular = 0.0
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self._vector("q_d", "reference joint angle q_d,{j} (IK state) [rad]", out)
        self._vector("qd_dot", "reference joint velocity qd_dot,{j} (CLIK) [rad/s]", out)
        for name, desc in (("x_d", "designed end-effector x_d [m]"), ("y_d", "designed end-effector y_d [m]"),
                           ("vx_d", "designed velocity vx_d [m/s]"), ("vy_d", "designed velocity vy_d [m/s]"),
                           ("side", "rectangle side of the designed point: 1 bottom, 2 right, 3 top, 4 left [1]"),
                           ("singular", "1 while the singular-region velocity hold is active, else 0 [1]")):
            self.register_variable(Real(name, description=desc, **out))
        # computed when asked for (two sines and cosines not needed every step)
        self.register_variable(Real("x_ik", description="direct kinematics x of q_d (reference trajectory) [m]",
                                    getter=lambda: self._gen.x_ik if self._gen else 0.0, **out))
        self.register_variable(Real("y_ik", description="direct kinematics y of q_d (reference trajectory) [m]",
                                    getter=lambda: self._gen.y_ik if self._gen else 0.0, **out))
        self._gen = None

    def _vector(self, name, description, kind):
        values = getattr(self, name)
        for i in range(2):
            var = Real(f"{name}[{i + 1}]", description=description.format(j=i + 1),
                       getter=lambda i=i: values[i], setter=lambda v, i=i: values.__setitem__(i, v), **kind)
            var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
            self.register_variable(var)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback; a bad parameter is logged and
        # refused at the first step.
        try:
            path = RectangleLSPBPath(centre=(self.Ox, self.Oy), size=(self.Rx, self.Ry),
                                     cycle_time=self.cycle_time,
                                     blend_time=self.blend_fraction * self.cycle_time,
                                     n_cycles=self.n_cycles, start_corner=self.start_corner,
                                     direction=self.direction, t_start=self.t_start)
            ik = JacobianIK(L1=self.L1, L2=self.L2, alpha=self.alpha, det_min=self.det_min,
                            dls_damping=self.dls_damping, q0=self.q0)
            self._gen = TrajectoryGenerator(path=path, ik=ik)
            self._gen.start(getattr(self, "_t0", 0.0))
            self._outputs()
        except (ValueError, TypeError, ArithmeticError) as exc:
            self._gen = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _outputs(self):
        g = self._gen
        self.q_d[0], self.q_d[1] = g.q_d
        self.qd_dot[0], self.qd_dot[1] = g.qd_dot
        self.x_d, self.y_d, self.vx_d, self.vy_d = g.x_d, g.y_d, g.vx_d, g.vy_d
        self.side = float(g.side)
        self.singular = 1.0 if g.singular else 0.0

    def do_step(self, current_time, step_size):
        if self._gen is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            self._gen.step(current_time, step_size)
            self._outputs()
        except (ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False
        return True

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state: JSON-able copies, so
        # serialisation is exact
        model = self._gen
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._gen is not None:
            self._gen.set_state(state["model"])
