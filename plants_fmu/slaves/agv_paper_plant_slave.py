"""AgvPaperPlant: paper A's own simulation model of the AGV (eqs. 1-2, 25-26, 39).

Kinematics X_dot = V cos(theta), Y_dot = V sin(theta); steering theta_ddot = b0 u_theta + f;
speed V_dot = b_V u_V (b0 = 100, b_V = 1/M): the inner loops as the paper's transfer
functions, the plant of the paper's Fig. 12. The disturbance f is a step (f_step at
t_step) plus an optional white part, and the measured heading theta_meas carries optional
white noise (both seeded). Outputs: the true states, theta_meas and the total disturbance
f_total = f + f_ext + (b0 - b0_ref) u_theta (the ADRC's x3).

Equations and parameter reasons: plants_fmu/models/agv_paper.py.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from plants_fmu.models.agv import AgvDomainError
from plants_fmu.models.agv_paper import PaperAgvModel, PaperAgvParameters, parameter_table
from plants_fmu.models.parameters import SubstepLimitError, fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

_OUTPUTS = (("X", "position X [m]"), ("Y", "position Y [m]"), ("theta", "true heading theta (x1) [rad]"),
            ("omega", "true rate theta_dot (x2) [rad/s]"), ("V", "forward speed V [m/s]"),
            ("theta_meas", "measured heading theta + noise [rad]"),
            ("f", "steering disturbance f [rad/s2]"),
            ("f_total", "total disturbance f + f_ext + (b0 - b0_ref) u_theta (x3) [rad/s2]"))


class AgvPaperPlant(Fmi2Slave):
    """The paper's inner-loop model of the AGV (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: the paper's AGV model, kinematics + theta_ddot = b0 u + f + V_dot = b_V u_V"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.par = {}
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for row in parameter_table():
            name, value = row["name"], row["value"]
            doc = " ".join(f"{row['doc']} ({row['source']})".split())
            self.par[name] = value
            if isinstance(value, int):
                self.register_variable(Integer(name, description=doc, getter=lambda n=name: self.par[n],
                                               setter=lambda v, n=name: self.par.__setitem__(n, int(v)),
                                               **fixed))
            else:
                self.register_variable(Real(name, description=f"{doc} [{fmi_unit(row['unit'])}]",
                                            getter=lambda n=name: self.par[n],
                                            setter=lambda v, n=name: self.par.__setitem__(n, float(v)),
                                            **fixed))
        self.X0 = self.Y0 = self.theta0 = self.omega0 = self.V0 = 0.0
        self.dt_internal = 0.01
        for name, desc in (("X0", "initial position X [m]"), ("Y0", "initial position Y [m]"),
                           ("theta0", "initial heading [rad]"), ("omega0", "initial rate [rad/s]"),
                           ("V0", "initial speed [m/s]"), ("dt_internal", "largest internal RK4 step [s]")):
            self.register_variable(Real(name, description=desc, **fixed))
        self.u_V = self.u_theta = self.f_ext = 0.0
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("u_V", description="speed command u_V [V]", **inp))
        self.register_variable(Real("u_theta", description="steering command u_theta [V]", **inp))
        self.register_variable(Real("f_ext", description="extra disturbance acceleration [rad/s2]", **inp))
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        for name, desc in _OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, description=desc, **out))
        self._plant = None
        self._t0 = 0.0

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback; a bad parameter is logged and
        # refused at the first step.
        try:
            self._plant = PaperAgvModel(params=PaperAgvParameters(**self.par), X0=self.X0, Y0=self.Y0,
                                        theta0=self.theta0, omega0=self.omega0, V0=self.V0,
                                        dt_internal=self.dt_internal, t0=self._t0)
            self._outputs()
        except (ValueError, TypeError, ArithmeticError) as exc:
            self._plant = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _outputs(self):
        p = self._plant
        self.X, self.Y, self.theta, self.omega, self.V = (float(x) for x in p.state)
        self.theta_meas, self.f, self.f_total = p.theta_meas, p.f, p.f_total

    def do_step(self, current_time, step_size):
        if self._plant is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            self._plant.step(current_time, step_size, self.u_V, self.u_theta, self.f_ext)
        except SubstepLimitError as exc:  # dt_internal too small for this step: refused before any work
            self.log(f"bad parameter: {exc}", status=Fmi2Status.error)
            return False
        except (AgvDomainError, ValueError, ArithmeticError) as exc:
            self.log(f"t = {current_time}: {exc}", status=Fmi2Status.error)
            return False
        self._outputs()
        return True

    def _get_fmu_state(self):
        model = self._plant
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._plant is not None:
            self._plant.set_state(state["model"])
