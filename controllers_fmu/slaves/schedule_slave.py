"""Schedule: piecewise-constant Real and Boolean signals from a table of timed changes.

Carries a scenario's timed events into a system that other FMI tools run (SSP 1.0 has
no events): channel k of r[1..4] (Real) and b[1..4] (Boolean) starts at r0[k] / b0[k] and
takes value ev_value[i] at time ev_time[i] for every event i with ev_channel[i] = k
(1..4: Real channels r[1..4]; 5..8: Boolean channels b[1..4], true when ev_value > 0.5).
Unused events have ev_channel = 0. After doStep(t, h) the outputs are the values at t + h;
after initialisation, the values at the start time.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from controllers_fmu.adrc.schedule import PiecewiseConstantSchedule

N_REAL = 4
N_BOOL = 4
N_EVENTS = 16

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

class Schedule(Fmi2Slave):
    """Piecewise-constant signal source for exported experiments."""

    author = "adrc-cosim"
    description = "Piecewise-constant Real/Boolean signals from a table of timed changes"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.r0 = [0.0] * N_REAL
        self.b0 = [False] * N_BOOL
        self.ev_time = [0.0] * N_EVENTS
        self.ev_channel = [0] * N_EVENTS
        self.ev_value = [0.0] * N_EVENTS
        self.r = [0.0] * N_REAL
        self.b = [False] * N_BOOL
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        for k in range(N_REAL):
            self._reg(Real, f"r0[{k + 1}]", self.r0, k, f"initial value of r[{k + 1}] [1]", fixed)
        for k in range(N_BOOL):
            self._reg(Boolean, f"b0[{k + 1}]", self.b0, k, f"initial value of b[{k + 1}]", fixed)
        for i in range(N_EVENTS):
            self._reg(Real, f"ev_time[{i + 1}]", self.ev_time, i, f"time of event {i + 1} [s]", fixed)
            self._reg(Integer, f"ev_channel[{i + 1}]", self.ev_channel, i,
                      f"channel of event {i + 1}: 1..4 r[k], 5..8 b[k-4], 0 unused", fixed)
            self._reg(Real, f"ev_value[{i + 1}]", self.ev_value, i,
                      f"value of event {i + 1} (Boolean channels: > 0.5 is true) [1]", fixed)
        for k in range(N_REAL):
            self._reg(Real, f"r[{k + 1}]", self.r, k, f"Real channel {k + 1} [1]", out)
        for k in range(N_BOOL):
            self._reg(Boolean, f"b[{k + 1}]", self.b, k, f"Boolean channel {k + 1}",
                      dict(out, variability=Fmi2Variability.discrete))
        self._schedule = None
        self._t0 = 0.0

    def _reg(self, kind, name, store, i, description, attrs):
        var = kind(name, description=description, getter=lambda: store[i],
                   setter=lambda v: store.__setitem__(i, v), **attrs)
        var.cosim_item = (store, i)  # the build's fast exchange reads/writes store[i] directly
        self.register_variable(var)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        try:
            events = [(t, c - 1, v) for t, c, v in zip(self.ev_time, self.ev_channel, self.ev_value) if c != 0]
            initial = list(self.r0) + [1.0 if b else 0.0 for b in self.b0]
            self._schedule = PiecewiseConstantSchedule(initial=initial, events=events)
            self._publish(self._schedule.advance(self._t0))
        except (ValueError, TypeError) as exc:
            self._schedule = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _publish(self, values):
        self.r[:] = values[:N_REAL]
        self.b[:] = [v > 0.5 for v in values[N_REAL:]]

    def do_step(self, current_time, step_size):
        if self._schedule is None:
            self.log(getattr(self, "_error", "doStep before initialisation"), status=Fmi2Status.error)
            return False
        self._publish(self._schedule.advance(current_time + step_size))
        return True

    def _get_fmu_state(self):
        # every registered variable plus the algorithm's own state (observer, integrator,
        # filters, random generator): JSON-able copies, so serialisation is exact
        model = self._schedule
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self._schedule is not None:
            self._schedule.set_state(state["model"])
