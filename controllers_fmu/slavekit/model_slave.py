"""ModelSlave: the FMI 2.0 base of every slave (pythonfmu's ``Fmi2Slave``).

The slave declares ``VARIABLES`` (see :mod:`.declarations`) and supplies

* ``make_model()``: the pure algorithm object from the final parameters (called when
  initialisation ends; it may also set outputs that describe the start time);
* ``advance(t, h)``: one communication step ``[t, t + h]``: inputs in, outputs out.

The lifecycle (:mod:`.lifecycle`) is shared with the FMI 3.0 base
(:mod:`.fmi3.model_slave`); this class registers the variables with pythonfmu, keeps the
start time of ``setup_experiment`` (``self._t0``), logs with ``Fmi2Status.error`` (no
exception may leave a pythonfmu callback: its C++ error path corrupts the interpreter) and
returns ``do_step``'s result as pythonfmu's bool.
"""
from __future__ import annotations

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .declarations import register
from .lifecycle import ModelLifecycle


class ModelSlave(ModelLifecycle, Fmi2Slave):
    """A pythonfmu slave around one pure model object (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._init_storage()
        for var in self.VARIABLES:
            register(self, var)

    def _log_error(self, text):
        self.log(text, status=Fmi2Status.error)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = start_time

    #: pythonfmu's do_step result is the bool of ``_try_step`` itself (no call in between)
    do_step = ModelLifecycle._try_step
