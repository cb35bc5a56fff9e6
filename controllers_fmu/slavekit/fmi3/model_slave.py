"""ModelSlave: the FMI 3.0 base of every slave (pythonfmu3's ``Fmi3Slave``).

The same declaration as the FMI 2.0 base (:mod:`controllers_fmu.slavekit.model_slave`):
``VARIABLES``, ``make_model()`` and ``advance(t, h)``, with the same lifecycle
(:mod:`controllers_fmu.slavekit.lifecycle`). Here the variables are registered with
pythonfmu3 (:mod:`.registration`), ``setup_experiment(start_time)`` (FMI 3.0 passes only
the start time) keeps ``self._t0``, errors are logged with ``Fmi3Status.error`` and
``do_step`` returns pythonfmu3's ``Fmi3StepResult``: status OK, or Discard after a step
that failed (as the FMI 2.0 edition's False, which the master treats as a fault).

FMI 3.0 asks for exactly one independent variable: ``time`` [s] is registered after the
declared variables (so every declared variable keeps its FMI 2.0 value reference); it reads
the end of the last communication step (the start time before the first). The model attributes a slave sets on its class
(``author``, ``description``, ``default_experiment``, ...) are copied onto the instance,
where pythonfmu3's constructor has set them to None.
"""
from __future__ import annotations

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3StepResult, Fmi3Variability, Float64

from ..lifecycle import ModelLifecycle
from .registration import register

#: the model attributes a slave declares on its class (as for pythonfmu's FMI 2.0 slave)
_MODEL_ATTRIBUTES = ("author", "license", "version", "copyright", "description", "default_experiment")

_OK = Fmi3StepResult(status=Fmi3Status.ok)
_FAILED = Fmi3StepResult(status=Fmi3Status.discard)


class ModelSlave(ModelLifecycle, Fmi3Slave):
    """A pythonfmu3 slave around one pure model object (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in _MODEL_ATTRIBUTES:  # pythonfmu3 sets them to None on the instance
            value = getattr(type(self), name, None)
            if value is not None:
                setattr(self, name, value)
        self._init_storage()
        self._time = 0.0
        for var in self.VARIABLES:
            register(self, var)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="simulation time [s]", getter=lambda: self._time))

    def _log_error(self, text):
        self.log(text, status=Fmi3Status.error)

    def setup_experiment(self, start_time):
        self._t0 = self._time = start_time

    def do_step(self, current_time, step_size):
        if self._try_step(current_time, step_size):
            self._time = current_time + step_size
            return _OK
        return _FAILED
