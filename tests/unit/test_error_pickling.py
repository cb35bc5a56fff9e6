"""Every error a user can meet pickles and unpickles to the same class, message and attributes
(process pools send them from their workers; an exception's own pickling calls ``__init__``
with its message only, which fails for RunFault and ScenarioError)."""
from __future__ import annotations

import pickle

import pytest

from cosim.errors import BuildError, CosimError, OptionError, RunFault, ScenarioError
from cosim.errors import SizeError
from cosim.outputs.outdir import OutputError
from cosim.engine.realtime import RealTimeOverrun

ERRORS = [
    RunFault("plant", "y", 0.51, 50, "non-finite value nan"),
    RunFault("plant", None, 1.0, 100, "fmi2DoStep returned Error"),
    ScenarioError("scenarios/x.toml", "components.a.fmu", "expected a file name"),
    SizeError("scenarios/x.toml", "recording", "would need 9 GB"),
    OptionError("--speed: expected a positive finite number, got 0"),
    BuildError("cc failed"),
    OutputError("out/signals.csv: No space left on device"),
    RealTimeOverrun("fell behind"),
]


@pytest.mark.parametrize("exc", ERRORS, ids=lambda e: type(e).__name__)
def test_an_error_survives_pickling(exc):
    exc.extra = [1, 2]  # an attribute set after construction (as the master sets RunFault.result)
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc) and str(back) == str(exc) and back.args == exc.args
    assert vars(back) == vars(exc)
    assert isinstance(back, CosimError) and back.exit_code == exc.exit_code


def test_a_run_fault_keeps_where_it_happened():
    back = pickle.loads(pickle.dumps(ERRORS[0]))
    assert (back.component, back.variable, back.time, back.step) == ("plant", "y", 0.51, 50)
