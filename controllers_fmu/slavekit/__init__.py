"""The slave kit: what every FMU slave shares (it imports pythonfmu; the pure code does not).

A slave is a :class:`ModelSlave` with one table of variables (:mod:`.declarations`) and
two methods, ``make_model`` (the pure algorithm from the final parameters) and
``advance`` (one communication step). The build bundles this package into every FMU,
plants' included, under the FMU's private name; the pure packages never import it.

It is a public API for users' own slaves too: a file with ``from controllers_fmu.slavekit
import ModelSlave, scalar, PARAMETER, INPUT, OUTPUT`` and one ``ModelSlave`` class is built
by ``cosim build FILE.py`` (:mod:`cosim.user_build`), in FMI 2.0 and, with ``--fmi3``, FMI
3.0 from the same declaration. The public names are those of ``__all__``:

* :class:`ModelSlave` -- the base (``VARIABLES``, ``make_model()``, ``advance(t, h)``;
  ``STEP_IS_TS``, ``PARAMETER_ERRORS``, ``STEP_ERRORS``: :mod:`.lifecycle`);
* :func:`scalar`, :func:`vector`, :func:`parameter_rows` and the row type
  :class:`Variable` -- the variables (a Real's unit ends its description: ``"[K]"``);
* :data:`PARAMETER`, :data:`INPUT`, :data:`OUTPUT` -- the kinds;
* :func:`choose` -- an Integer option's choice; :func:`in_plant_units` -- a block's signals
  in the units of the plant it serves.

The worked example is ``docs/own_plant.md``.
"""
from .declarations import (
    INPUT,
    OUTPUT,
    PARAMETER,
    TUNABLE_PARAMETER,
    Variable,
    choose,
    in_plant_units,
    parameter_rows,
    scalar,
    vector,
)
from .model_slave import ModelSlave

__all__ = ["INPUT", "OUTPUT", "PARAMETER", "TUNABLE_PARAMETER", "ModelSlave", "Variable", "choose", "in_plant_units", "parameter_rows",
           "scalar", "vector"]
