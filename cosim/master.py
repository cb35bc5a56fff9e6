"""The master's public calls under their old module name, for code written before the engine
was split into :mod:`cosim.engine` (one concept per module: see
:mod:`cosim.engine.run`). New code imports from :mod:`cosim.engine` directly;
``/work/briefs/layout_move.py`` rewrites the remaining imports and removes this module.
"""
from __future__ import annotations

from .engine.initialise import initialisation_order
from .engine.options import RunOptions
from .engine.run import run
from .engine.sizing import check_size, signals_used
from .engine.stop import request_stop, stepping
from .errors import SizeError

__all__ = ["RunOptions", "SizeError", "check_size", "initialisation_order", "request_stop", "run",
           "signals_used", "stepping"]
