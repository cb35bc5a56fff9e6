"""pythonfmu's ``default_experiment.DefaultExperiment``, as pythonfmu3's (FMI 3.0 edition)."""
from pythonfmu3.default_experiment import DefaultExperiment

__all__ = ["DefaultExperiment"]
