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
import math

from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
)
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from plants_fmu.models.auv import (
    AuvAttitudePlant,
    AuvParameters,
    PlantDomainError,
    parameter_table,
)
from plants_fmu.models.parameters import fmi_unit

AXES = ("x", "y", "z")


#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

class AuvPlant(Fmi2Slave):
    """NQTAUV attitude plant with the paper's disturbances (paper C)."""

    author = "adrc-cosim"
    description = "Paper C: quad tilt-rotor AUV attitude plant (Rodrigues parameters, RK4)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=70.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.par = {}
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for row in parameter_table():
            name, value, unit = row["name"], row["value"], fmi_unit(row["unit"])
            doc = " ".join(f"{row['doc']} ({row['source']})".split())
            self.par[name] = value
            if isinstance(value, list):
                self._vector(name, value, f"{doc} {{a}} [{unit}]", fixed)
            elif isinstance(value, bool):
                self.register_variable(Boolean(name, description=doc, getter=lambda n=name: self.par[n],
                                               setter=lambda v, n=name: self._set(n, bool(v)), **fixed))
            elif isinstance(value, int):
                self.register_variable(Integer(name, description=doc, getter=lambda n=name: self.par[n],
                                               setter=lambda v, n=name: self._set(n, int(v)), **fixed))
            else:
                self.register_variable(Real(name, description=f"{doc} [{unit}]",
                                            getter=lambda n=name: self.par[n],
                                            setter=lambda v, n=name: self._set(n, float(v)), **fixed))
        self.xi0 = [0.0, 0.0, 0.0]
        self.omega0 = [0.0, 0.0, 0.0]
        self.dt_internal = 0.002
        self._vector("xi0", self.xi0, "initial Rodrigues parameter xi_{a} [1]", fixed)
        self._vector("omega0", self.omega0, "initial body rate omega_{a} [rad/s]", fixed)
        self.register_variable(Real("dt_internal", description="largest internal RK4 step [s]", **fixed))

        self.tau = [0.0, 0.0, 0.0]
        self.d_ext = [0.0, 0.0, 0.0]
        inp = dict(causality=Fmi2Causality.input)
        self._vector("tau", self.tau, "commanded control torque about {a} [N.m]", inp)
        self._vector("d_ext", self.d_ext, "extra disturbance torque about {a} [N.m]", inp)

        self.xi = [0.0, 0.0, 0.0]
        self.omega = [0.0, 0.0, 0.0]
        self.xi_true = [0.0, 0.0, 0.0]
        self.omega_true = [0.0, 0.0, 0.0]
        self.d = [0.0, 0.0, 0.0]
        self.tau_applied = [0.0, 0.0, 0.0]
        self.tilt = 0.0
        self.speed = 0.0
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self._vector("xi", self.xi, "measured Rodrigues parameter xi_{a} (with sensor noise) [1]", out)
        self._vector("omega", self.omega, "measured body rate omega_{a} (with gyro noise) [rad/s]", out)
        self._vector("xi_true", self.xi_true, "true Rodrigues parameter xi_{a} [1]", out)
        self._vector("omega_true", self.omega_true, "true body rate omega_{a} [rad/s]", out)
        self._vector("d", self.d, "disturbance torque d_{a} acting on the vehicle [N.m]", out)
        self._vector("tau_applied", self.tau_applied, "applied (saturated) torque about {a} [N.m]", out)
        self.register_variable(Real("tilt", description="rotor tilt angle alpha [rad]", **out))
        self.register_variable(Real("speed", description="forward speed U [m/s]", **out))
        self._plant = None

    def _set(self, name, value):
        self.par[name] = value

    def _vector(self, name, values, description, kind):
        for i, axis in enumerate(AXES):
            var = Real(f"{name}[{i + 1}]", description=description.format(a=axis),
                       getter=lambda i=i: values[i], setter=lambda v, i=i: values.__setitem__(i, v), **kind)
            var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
            self.register_variable(var)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback (its C++ error path corrupts the
        # interpreter state); a bad parameter is logged and refused at the first step.
        try:
            params = AuvParameters(**{k: tuple(v) if isinstance(v, list) else v
                                      for k, v in self.par.items()})
            self._plant = AuvAttitudePlant(params=params, xi0=self.xi0, omega0=self.omega0,
                                           dt_internal=self.dt_internal, t0=getattr(self, "_t0", 0.0))
            self._outputs()
        except (ValueError, TypeError, ArithmeticError) as exc:
            self._plant = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _outputs(self):
        (self.xi[:], self.omega[:], self.xi_true[:], self.omega_true[:], self.d[:],
         self.tau_applied[:], self.tilt, self.speed) = self._plant.outputs()

    def do_step(self, current_time, step_size):
        if self._plant is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            self._plant.step(current_time, step_size, self.tau, self.d_ext)
        except (PlantDomainError, ValueError, ArithmeticError) as exc:
            self.log(str(exc), status=Fmi2Status.error)
            return False
        self._outputs()
        return True

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state (observer, integrator,
        # filters, random generator): JSON-able copies, so serialisation is exact
        model = self._plant
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._plant is not None:
            self._plant.set_state(state["model"])
