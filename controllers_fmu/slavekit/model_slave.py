"""ModelSlave: the lifecycle every slave shares, around a pure model object.

The slave declares ``VARIABLES`` (see :mod:`.declarations`) and supplies

* ``make_model()``: the pure algorithm object from the final parameters (called when
  initialisation ends; it may also set outputs that describe the start time);
* ``advance(t, h)``: one communication step ``[t, t + h]``: inputs in, outputs out.

The base does the rest, the same way for every slave:

* ``setup_experiment`` keeps the start time ``t0`` (``self._t0``);
* ``exit_initialization_mode`` calls ``make_model``; a bad parameter (an exception in
  :attr:`ModelSlave.PARAMETER_ERRORS`) is logged as ``bad parameter: ...`` and every later
  step is refused with that message (no exception may leave a pythonfmu callback: its
  C++ error path corrupts the interpreter);
* ``do_step`` refuses a step before a model exists, a step size that is not finite and
  positive, and (with ``STEP_IS_TS``) one that differs from the parameter ``Ts`` by more
  than 1e-9 Ts; an exception of :attr:`ModelSlave.STEP_ERRORS` in ``advance`` is logged
  (:meth:`ModelSlave.step_error`) and the step returns False;
* ``_get_fmu_state``/``_set_fmu_state`` save every registered variable plus the model's
  own ``get_state()`` (JSON-able copies, so serialisation is exact).
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .declarations import make_storage, register


class ModelSlave(Fmi2Slave):
    """A pythonfmu slave around one pure model object (see the module docstring)."""

    #: the variables, in value-reference order (:class:`~.declarations.Variable` rows)
    VARIABLES = ()

    #: exceptions of ``make_model`` that mean a bad parameter
    PARAMETER_ERRORS = (ValueError, TypeError, ArithmeticError)

    #: exceptions of ``advance`` that fail the step (plant domain errors are ArithmeticErrors)
    STEP_ERRORS = (ValueError, ArithmeticError)

    #: the communication step must equal the parameter ``Ts``
    STEP_IS_TS = False

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.par = {}
        self.model = None
        self._t0 = 0.0
        make_storage(self, self.VARIABLES)
        for var in self.VARIABLES:
            register(self, var)

    def make_model(self):  # pragma: no cover - every slave overrides it
        raise NotImplementedError

    def advance(self, current_time, step_size):  # pragma: no cover - every slave overrides it
        raise NotImplementedError

    def step_error(self, current_time, exc):
        """The message logged when ``advance`` raised ``exc``."""
        return f"t = {current_time}: {exc}"

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    def exit_initialization_mode(self):
        try:
            self.model = self.make_model()
        except self.PARAMETER_ERRORS as exc:
            self.model = None
            self._error = f"bad parameter: {exc}"
            self.log(self._error, status=Fmi2Status.error)

    def _step_problem(self, step_size):
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"doStep: expected a positive finite step size, got {step_size!r}"
        if self.STEP_IS_TS and abs(step_size - self.Ts) > 1e-9 * self.Ts:
            return f"communication step {step_size} s differs from Ts = {self.Ts} s"
        return None

    def do_step(self, current_time, step_size):
        problem = getattr(self, "_error", "doStep before initialisation") if self.model is None \
            else self._step_problem(step_size)
        if problem is None:
            try:
                self.advance(current_time, step_size)
                return True
            except self.STEP_ERRORS as exc:
                problem = self.step_error(current_time, exc)
        self.log(problem, status=Fmi2Status.error)
        return False

    def _get_fmu_state(self):
        model = self.model
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state()}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if state["model"] is not None and self.model is not None:
            self.model.set_state(state["model"])
