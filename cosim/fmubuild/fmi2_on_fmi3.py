"""pythonfmu's FMI 2.0 API on pythonfmu3: the FMI 3.0 edition of a user's plain ``Fmi2Slave``.

Never imported by the project. :mod:`cosim.fmubuild.user_build` bundles this file as the private
``pythonfmu/__init__.py`` of the FMI 3.0 edition of a user's file that derives from
pythonfmu's ``Fmi2Slave`` (with the slave kit's ``enums`` and ``default_experiment``
stand-ins), so that the file's ``from pythonfmu import Fmi2Slave, Real, ...`` resolve to
pythonfmu3 without a change to the file:

* the enumerations are pythonfmu3's of the same member names (``Fmi2Causality`` ->
  ``Fmi3Causality``, ...), ``Real`` is ``Float64``, ``Integer`` is ``Int32``;
* ``Fmi2Slave`` is a ``Fmi3Slave`` that copies the model attributes a slave sets on its
  class (``author``, ``description``, ...) onto the instance (pythonfmu3 sets them to None
  there), registers the independent variable ``time`` [s] that FMI 3.0 asks for after the
  variables the slave's own ``__init__`` registered (so each keeps its FMI 2.0 value
  reference), takes FMI 3.0's ``setup_experiment(start_time)`` and hands the slave
  pythonfmu's ``setup_experiment(start_time, stop_time, tolerance)`` with ``None`` for the
  two FMI 3.0 does not pass, and keeps ``time`` at the end of the last ``do_step`` (a
  ``do_step`` returning ``bool``, as pythonfmu's, is what the export layer expects).

Limits: the ``time`` variable is registered when the outermost ``__init__`` of the slave's
own classes returns; a slave that registers variables outside ``__init__`` gets them after
``time``. ``String`` is pythonfmu3's ``String``.
"""
import functools

from pythonfmu3 import (Boolean, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Status, Fmi3Variability, Float64,
                        Int32, String)

Fmi2Causality = Fmi3Causality
Fmi2Initial = Fmi3Initial
Fmi2Variability = Fmi3Variability
Fmi2Status = Fmi3Status
Real = Float64
Integer = Int32

_MODEL_ATTRIBUTES = ("author", "license", "version", "copyright", "description", "default_experiment")


def _with_time(init):
    """``init`` followed, in the outermost call only, by the registration of ``time``."""
    @functools.wraps(init)
    def wrapped(self, *args, **kwargs):
        depth = self.__dict__.get("_fmi2_init_depth", 0)
        self.__dict__["_fmi2_init_depth"] = depth + 1
        try:
            init(self, *args, **kwargs)
        finally:
            self.__dict__["_fmi2_init_depth"] = depth
        if depth == 0:
            self._fmi2_register_time()
    return wrapped


class Fmi2Slave(Fmi3Slave):
    """pythonfmu's ``Fmi2Slave`` as an ``Fmi3Slave`` (see the module docstring)."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "__init__" in cls.__dict__:
            cls.__init__ = _with_time(cls.__dict__["__init__"])
        if "do_step" in cls.__dict__:
            cls.do_step = _track_time(cls.__dict__["do_step"])
        if "setup_experiment" in cls.__dict__:
            cls.setup_experiment = _fmi2_setup(cls.__dict__["setup_experiment"])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in _MODEL_ATTRIBUTES:
            value = getattr(type(self), name, None)
            if value is not None:
                setattr(self, name, value)
        self._fmi2_time = 0.0

    def _fmi2_register_time(self):
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="simulation time", getter=lambda: self._fmi2_time))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._fmi2_time = start_time


def _fmi2_setup(setup):
    """A slave's FMI 2.0 ``setup_experiment(start, stop, tolerance)`` called by FMI 3.0's
    ``setup_experiment(start_time)``."""
    @functools.wraps(setup)
    def wrapped(self, start_time, stop_time=None, tolerance=None):
        self._fmi2_time = start_time
        return setup(self, start_time, stop_time, tolerance)
    return wrapped


def _track_time(do_step):
    @functools.wraps(do_step)
    def wrapped(self, current_time, step_size):
        result = do_step(self, current_time, step_size)
        self._fmi2_time = current_time + step_size
        return result
    return wrapped


__all__ = ["Boolean", "Fmi2Causality", "Fmi2Initial", "Fmi2Slave", "Fmi2Status", "Fmi2Variability", "Integer",
           "Real", "String"]
