"""The names slave scripts import from pythonfmu, as pythonfmu3 gives them (FMI 3.0 edition).

The build bundles this package under the FMU's private ``pythonfmu`` name in the FMI 3.0
edition, so ``from pythonfmu import Fmi2Variability`` in a slave script (or in the kit's
:mod:`~controllers_fmu.slavekit.declarations`) resolves without pythonfmu: each FMI 2.0
enumeration is pythonfmu3's of the same member names (``Fmi2Causality`` ->
``Fmi3Causality``, ...) and ``Real``/``Integer`` are ``Float64``/``Int32``. It is never
imported by the project itself.
"""
from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability, Float64, Int32

Fmi2Causality = Fmi3Causality
Fmi2Initial = Fmi3Initial
Fmi2Variability = Fmi3Variability
Fmi2Status = Fmi3Status
Real = Float64
Integer = Int32

__all__ = ["Boolean", "Fmi2Causality", "Fmi2Initial", "Fmi2Status", "Fmi2Variability", "Integer", "Real"]
