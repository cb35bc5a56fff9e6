"""The lifecycle every slave shares, apart from the FMI version it is built for.

:class:`ModelLifecycle` is mixed into the FMI 2.0 base (:class:`.model_slave.ModelSlave`,
on pythonfmu's ``Fmi2Slave``) and the FMI 3.0 base (:class:`.fmi3.model_slave.ModelSlave`,
on pythonfmu3's ``Fmi3Slave``); the one slave declaration (``VARIABLES``, ``make_model``,
``advance``) runs the same way in both editions. The base supplies ``_log_error(text)``
(the FMI logger with the edition's error status).

* ``exit_initialization_mode`` calls ``make_model``; a bad parameter (an exception in
  :attr:`ModelLifecycle.PARAMETER_ERRORS`) is logged as ``bad parameter: ...`` and every
  later step is refused with that message;
* :meth:`ModelLifecycle._try_step` refuses a step before a model exists, a step size that is
  not finite and positive, and (with ``STEP_IS_TS``) one that differs from the parameter
  ``Ts`` by more than 1e-9 Ts; an exception of :attr:`ModelLifecycle.STEP_ERRORS` in
  ``advance`` is logged (:meth:`ModelLifecycle.step_error`) and the step fails;
* ``_get_fmu_state``/``_set_fmu_state`` save every registered variable plus the model's
  own ``get_state()`` (JSON-able copies, so serialisation is exact) and the lifecycle's own
  attributes (:attr:`ModelLifecycle.LIFECYCLE_ATTRIBUTES`: the start time, FMI 3.0's time, a
  bad parameter's message). A state with a model set into a slave without one (a fresh
  instance, as fmusim restores) makes the model from the restored parameters first; a state
  without a model (taken before initialisation ended) leaves the slave without one.
"""
from __future__ import annotations

import math

from .declarations import make_storage


class ModelLifecycle:
    """The guarded lifecycle around one pure model object (see the module docstring)."""

    #: the variables, in value-reference order (:class:`~.declarations.Variable` rows)
    VARIABLES = ()

    #: exceptions of ``make_model`` that mean a bad parameter
    PARAMETER_ERRORS = (ValueError, TypeError, ArithmeticError)

    #: exceptions of ``advance`` that fail the step (plant domain errors are ArithmeticErrors)
    STEP_ERRORS = (ValueError, ArithmeticError)

    #: the communication step must equal the parameter ``Ts``
    STEP_IS_TS = False

    #: the slave attributes of the lifecycle an FMU state carries (set when present)
    LIFECYCLE_ATTRIBUTES = ("_t0", "_time", "_error")

    def _init_storage(self):
        """The model slot, the start time and every stored variable's storage."""
        self.par = {}
        self.model = None
        self._t0 = 0.0
        make_storage(self, self.VARIABLES)

    def make_model(self):  # pragma: no cover - every slave overrides it
        raise NotImplementedError

    def advance(self, current_time, step_size):  # pragma: no cover - every slave overrides it
        raise NotImplementedError

    def step_error(self, current_time, exc):
        """The message logged when ``advance`` raised ``exc``."""
        return f"t = {current_time}: {exc}"

    def exit_initialization_mode(self):
        try:
            self.model = self.make_model()
        except self.PARAMETER_ERRORS as exc:
            self.model = None
            self._error = f"bad parameter: {exc}"
            self._log_error(self._error)

    def _step_problem(self, step_size):
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"doStep: expected a positive finite step size, got {step_size!r}"
        if self.STEP_IS_TS and abs(step_size - self.Ts) > 1e-9 * self.Ts:
            return f"communication step {step_size} s differs from Ts = {self.Ts} s"
        return None

    def _try_step(self, current_time, step_size):
        """Advance one communication step: True, or False after logging why not."""
        problem = getattr(self, "_error", "doStep before initialisation") if self.model is None \
            else self._step_problem(step_size)
        if problem is None:
            try:
                self.advance(current_time, step_size)
                return True
            except self.STEP_ERRORS as exc:
                problem = self.step_error(current_time, exc)
        self._log_error(problem)
        return False

    def _get_fmu_state(self):
        model = self.model
        lifecycle = {name: getattr(self, name) for name in self.LIFECYCLE_ATTRIBUTES if hasattr(self, name)}
        return {"vars": super()._get_fmu_state(), "model": None if model is None else model.get_state(),
                "lifecycle": lifecycle}

    def _set_lifecycle(self, lifecycle):
        """The lifecycle attributes as saved; one the state has not (``_error``) is removed."""
        for name in self.LIFECYCLE_ATTRIBUTES:
            if name in lifecycle:
                setattr(self, name, lifecycle[name])
            elif hasattr(self, name) and name == "_error":
                del self._error

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        if "lifecycle" in state:  # (a state of an older build has none)
            self._set_lifecycle(state["lifecycle"])
        if state["model"] is None:
            self.model = None
            return
        if self.model is None:
            self.model = self.make_model()  # from the restored parameters, then the state's own outputs
            super()._set_fmu_state(state["vars"])
        self.model.set_state(state["model"])
