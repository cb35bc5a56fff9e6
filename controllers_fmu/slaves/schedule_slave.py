"""Schedule: piecewise-constant Real, Boolean and Integer signals from a table of timed changes.

Carries a scenario's timed events into a system that other FMI tools run (SSP 1.0 has
no events): channel k of r[1..4] (Real), b[1..4] (Boolean) and i[1..4] (Integer, also for an
FMI 2.0 Enumeration input) starts at r0[k] / b0[k] / i0[k] and takes value ev_value[i] at time
ev_time[i] for every event i with ev_channel[i] = k (1..4: Real channels r[1..4]; 5..8:
Boolean channels b[1..4], true when ev_value > 0.5; 9..12: Integer channels i[1..4], the
value rounded to the nearest integer).
Unused events have ev_channel = 0. After doStep(t, h) the outputs are the values at t + h;
after initialisation, the values at the start time.
"""

from pythonfmu import Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.schedule import PiecewiseConstantSchedule
from controllers_fmu.slavekit import OUTPUT, PARAMETER, ModelSlave, vector

N_REAL = 4
N_BOOL = 4
N_INT = 4
N_EVENTS = 16

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

#: the events' parameters, event by event: ev_time[i], ev_channel[i], ev_value[i]
_EVENTS = tuple(zip(vector("ev_time", [0.0] * N_EVENTS, "time of event {i} [s]", PARAMETER),
              vector("ev_channel", [0] * N_EVENTS, "channel of event {i}: 1..4 r[k], 5..8 b[k-4], 9..12 i[k-8], 0 unused",
                     PARAMETER),
              vector("ev_value", [0.0] * N_EVENTS, "value of event {i} (Boolean channels: > 0.5 is true) [1]",
                     PARAMETER)))


class Schedule(ModelSlave):
    """Piecewise-constant signal source for exported experiments."""

    author = "adrc-cosim"
    description = "Piecewise-constant Real/Boolean/Integer signals from a table of timed changes"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.01)

    VARIABLES = (
        *vector("r0", [0.0] * N_REAL, "initial value of r[{i}] [1]", PARAMETER),
        *vector("b0", [False] * N_BOOL, "initial value of b[{i}]", PARAMETER),
        *(var for event in _EVENTS for var in event),
        *vector("r", [0.0] * N_REAL, "Real channel {i} [1]", OUTPUT),
        *vector("b", [False] * N_BOOL, "Boolean channel {i}", {**OUTPUT, "variability": Fmi2Variability.discrete}),
        # appended after the FMU's first variables, so their value references stay as they were
        *vector("i0", [0] * N_INT, "initial value of i[{i}]", PARAMETER),
        *vector("i", [0] * N_INT, "Integer channel {i}", {**OUTPUT, "variability": Fmi2Variability.discrete}),
    )

    def make_model(self):
        events = [(t, c - 1, v) for t, c, v in zip(self.ev_time, self.ev_channel, self.ev_value) if c != 0]
        initial = list(self.r0) + [1.0 if b else 0.0 for b in self.b0] + [float(v) for v in self.i0]
        schedule = PiecewiseConstantSchedule(initial=initial, events=events)
        self._publish(schedule.advance(self._t0))
        return schedule

    def _publish(self, values):
        self.r[:] = values[:N_REAL]
        self.b[:] = [v > 0.5 for v in values[N_REAL:N_REAL + N_BOOL]]
        self.i[:] = [round(v) for v in values[N_REAL + N_BOOL:]]

    def advance(self, current_time, step_size):
        self._publish(self.model.advance(current_time + step_size))
