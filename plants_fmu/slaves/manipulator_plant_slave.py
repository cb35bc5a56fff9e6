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
import math

from pythonfmu import (
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
)
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from plants_fmu.models.manipulator import (
    ManipulatorParameters,
    PlantDomainError,
    input_gain,
    parameter_table,
)
from plants_fmu.models.manipulator import ManipulatorPlant as _Model
from plants_fmu.models.parameters import fmi_unit

JOINTS = ("joint 1", "joint 2")


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class ManipulatorPlant(Fmi2Slave):
    """PM2R planar manipulator plant (paper B)."""

    author = "adrc-cosim"
    description = "Paper B: 2-DOF planar manipulator PM2R, gravity, geared DC motors, friction, encoders (RK4)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=18.0004, step_size=0.0011)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.par = {}
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for row in parameter_table():
            name, value, unit = row["name"], row["value"], fmi_unit(row["unit"])
            doc = " ".join(f"{row['doc']} ({row['source']})".split())
            self.par[name] = value
            if isinstance(value, list):
                self._vector(name, value, f"{doc} ({{j}}) [{unit}]", fixed)
            elif isinstance(value, int):
                self.register_variable(Integer(name, description=doc, getter=lambda n=name: self.par[n],
                                               setter=lambda v, n=name: self._set(n, int(v)), **fixed))
            else:
                self.register_variable(Real(name, description=f"{doc} [{unit}]",
                                            getter=lambda n=name: self.par[n],
                                            setter=lambda v, n=name: self._set(n, float(v)), **fixed))
        self.q0 = [0.0, 0.0]
        self.qd0 = [0.0, 0.0]
        self.dt_internal = 0.00055
        self._vector("q0", self.q0, "initial joint angle, {j} [rad]", fixed)
        self._vector("qd0", self.qd0, "initial joint velocity, {j} [rad/s]", fixed)
        self.register_variable(Real("dt_internal", description="largest internal RK4 step [s]", **fixed))

        self.u = [0.0, 0.0]
        self._vector("u", self.u, "motor voltage command, {j} (saturated to +-u_max) [V]",
                     dict(causality=Fmi2Causality.input))

        self.q = [0.0, 0.0]
        self.q_true = [0.0, 0.0]
        self.qd_true = [0.0, 0.0]
        self.u_applied = [0.0, 0.0]
        self.x = 0.0
        self.y = 0.0
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self._vector("q", self.q, "measured joint angle (motor encoder through the gear), {j} [rad]", out)
        self._vector("q_true", self.q_true, "true joint angle, {j} [rad]", out)
        self._vector("qd_true", self.qd_true, "true joint velocity, {j} [rad/s]", out)
        self._vector("u_applied", self.u_applied, "applied (saturated) motor voltage, {j} [V]", out)
        self.register_variable(Real("x", description="end-effector x = L1 s1 + L2 s12 (true) [m]", **out))
        self.register_variable(Real("y", description="end-effector y = -L1 c1 - L2 c12 (true) [m]", **out))
        self.b0_true = [0.0, 0.0]
        self._vector("b0_true", self.b0_true, "true input gain b_{j} = [M^-1]_jj k_I/(R eta) at the initial "
                     "configuration, to compare with the controllers' b_hat [rad/(s2.V)]", out)
        self._plant = None

    def _set(self, name, value):
        self.par[name] = value

    def _vector(self, name, values, description, kind):
        for i, joint in enumerate(JOINTS):
            var = Real(f"{name}[{i + 1}]", description=description.format(j=joint),
                       getter=lambda i=i: values[i], setter=lambda v, i=i: values.__setitem__(i, v), **kind)
            var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
            self.register_variable(var)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback (its C++ error path corrupts the
        # interpreter state); a bad parameter is logged and refused at the first step.
        try:
            params = ManipulatorParameters(**{k: tuple(v) if isinstance(v, list) else v
                                              for k, v in self.par.items()})
            self._plant = _Model(params=params, q0=self.q0, qd0=self.qd0,
                                 dt_internal=self.dt_internal, t0=getattr(self, "_t0", 0.0))
            self.b0_true[:] = input_gain(params, self.q0[1])
            self._outputs()
        except (ValueError, TypeError, ArithmeticError) as exc:
            self._plant = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _outputs(self):
        q, qt, qd, ua = self.q, self.q_true, self.qd_true, self.u_applied
        q[0], q[1], qt[0], qt[1], qd[0], qd[1], ua[0], ua[1], self.x, self.y = self._plant.outputs()

    def do_step(self, current_time, step_size):
        if self._plant is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            self._plant.step(current_time, step_size, self.u)
        except (PlantDomainError, ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False
        self._outputs()
        return True

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state: JSON-able copies, so
        # serialisation is exact
        model = self._plant
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._plant is not None:
            self._plant.set_state(state["model"])
