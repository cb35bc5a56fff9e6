"""The slave kit: what every FMU slave shares (it imports pythonfmu; the pure code does not).

A slave is a :class:`ModelSlave` with one table of variables (:mod:`.declarations`) and
two methods, ``make_model`` (the pure algorithm from the final parameters) and
``advance`` (one communication step). The build bundles this package into every FMU,
plants' included, under the FMU's private name; the pure packages never import it.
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
