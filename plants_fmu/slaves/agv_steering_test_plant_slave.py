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
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from plants_fmu.models.agv import (
    AgvDomainError,
    SteeringTestParameters,
    SteeringTestPlant,
    SubstepLimitError,
    parameter_table,
)
from plants_fmu.models.parameters import fmi_unit

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class AgvSteeringTestPlant(Fmi2Slave):
    """The paper's steering model with a step disturbance (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: steering model theta_ddot = b u + f with a step disturbance (ESO test plant)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.par = {}
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for row in parameter_table(SteeringTestParameters()):
            name = row["name"]
            doc = " ".join(f"{row['doc']} ({row['source']})".split())
            self.par[name] = row["value"]
            self.register_variable(Real(name, description=f"{doc} [{fmi_unit(row['unit'])}]",
                                        getter=lambda n=name: self.par[n],
                                        setter=lambda v, n=name: self.par.__setitem__(n, float(v)), **fixed))
        self.theta0 = self.omega0 = 0.0
        self.dt_internal = 0.01
        self.register_variable(Real("theta0", description="initial angle [rad]", **fixed))
        self.register_variable(Real("omega0", description="initial rate [rad/s]", **fixed))
        self.register_variable(Real("dt_internal", description="largest internal step [s]", **fixed))
        self.u = self.f_ext = 0.0
        inp = dict(causality=Fmi2Causality.input)
        self.register_variable(Real("u", description="control input u [V]", **inp))
        self.register_variable(Real("f_ext", description="extra disturbance acceleration [rad/s2]", **inp))
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.theta = self.omega = self.f = self.f_total = 0.0
        self.register_variable(Real("theta", description="true angle theta (x1) [rad]", **out))
        self.register_variable(Real("omega", description="true rate theta_dot (x2) [rad/s]", **out))
        self.register_variable(Real("f", description="step disturbance f [rad/s2]", **out))
        self.register_variable(Real("f_total", description="total disturbance f + f_ext + (b - b0_ref) u (x3) "
                                                           "[rad/s2]", **out))
        self._plant = None
        self._t0 = 0.0

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        # No exception may leave a pythonfmu callback; a bad parameter is logged and
        # refused at the first step.
        try:
            self._plant = SteeringTestPlant(params=SteeringTestParameters(**self.par), theta0=self.theta0,
                                            omega0=self.omega0, dt_internal=self.dt_internal, t0=self._t0)
            self._outputs()
        except (ValueError, TypeError, ArithmeticError) as exc:
            self._plant = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _outputs(self):
        p = self._plant
        self.theta, self.omega, self.f, self.f_total = p.theta, p.omega, p.f, p.f_total

    def do_step(self, current_time, step_size):
        if self._plant is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: expected a positive finite step size, got {step_size!r}", status=Fmi2Status.error)
            return False
        try:
            self._plant.step(current_time, step_size, self.u, self.f_ext)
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
