"""The FMI 3.0 base of the slave kit (pythonfmu3's ``Fmi3Slave``).

The same slave declaration builds both editions: the build bundles the slave against this
base for its FMI 3.0 edition by rewriting the bundled kit's ``from .model_slave import
ModelSlave`` to ``from .fmi3.model_slave import ModelSlave``, and bundles
:mod:`.fmi2_names` under the FMU's private ``pythonfmu`` name, so the names a slave script
imports from pythonfmu (``Fmi2Variability``, ``DefaultExperiment``) resolve to pythonfmu3's.
"""
