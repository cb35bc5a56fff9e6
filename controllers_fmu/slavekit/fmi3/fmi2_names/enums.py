"""pythonfmu's ``enums``, as pythonfmu3's (FMI 3.0 edition): see the package docstring."""
from . import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

__all__ = ["Fmi2Causality", "Fmi2Initial", "Fmi2Status", "Fmi2Variability"]
