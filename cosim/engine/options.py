"""The settings of a run that are not in its scenario: how the master steps and whether it
reuses instances (do-mpc style: a documented dataclass, passed to :func:`cosim.engine.run.run`,
never a module global).
"""
from __future__ import annotations

import dataclasses
import os


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """How the master runs a scenario (never what it computes: every choice gives the same bits).

    Attributes
    ----------
    native : bool
        Step with the compiled helper of :mod:`cosim.engine.native` when it is available (else the
        Python loop). ``COSIM_NATIVE=0`` in the environment turns it off as well.
    reuse_instances : bool
        Take instances from the :class:`~cosim.engine.pool.InstancePool` (``fmi2Reset`` /
        ``fmi3Reset``) instead of instantiating anew; ``COSIM_REUSE_INSTANCES=0`` turns the
        default off.
    block_rows : int
        Recorded rows per flush of ``signals.csv``.
    """

    native: bool = True
    reuse_instances: bool = True
    block_rows: int = 2048

    def __post_init__(self):
        if not isinstance(self.block_rows, int) or self.block_rows < 1:
            raise ValueError(f"RunOptions.block_rows: expected a positive integer, got {self.block_rows!r}")

    @classmethod
    def from_environment(cls, environ=None):
        """The defaults, with ``COSIM_NATIVE`` and ``COSIM_REUSE_INSTANCES`` (``"0"``: off)."""
        env = os.environ if environ is None else environ
        return cls(native=env.get("COSIM_NATIVE", "1") != "0",
                   reuse_instances=env.get("COSIM_REUSE_INSTANCES", "1") != "0")
