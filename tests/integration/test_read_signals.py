"""``cosim.read_signals`` gives each column back with the type it was recorded with: from
``signal_types`` in the ``run.json`` beside ``signals.csv``, else inferred from the cells
(see its docstring)."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import cosim
from c_fmus import c_fmus  # noqa: F401  (the session fixture)
from test_any_fmu import scenario

RECORD = ["ty.y", "ty.count", "ty.b_out", "ty.m_out", "ty.s_out", "ty.toggle"]


@pytest.fixture
def typed_run(c_fmus, tmp_path):
    path = scenario(tmp_path, {"ty": (c_fmus["Types"], 0.1, {"inputs": {"k": -7, "s": "a,b \"c\""}})}, [],
                    RECORD, events=[(0.5, {"ty.b": True, "ty.m": 1})])
    return cosim.run(cosim.load_scenario(path), out_dir=tmp_path / "out")


def test_the_types_come_from_run_json(typed_run, tmp_path):
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["signal_types"] == {"time": "Real", "ty.y": "Real", "ty.count": "Integer", "ty.b_out": "Boolean",
                                    "ty.m_out": "Enumeration", "ty.s_out": "String", "ty.toggle": "Boolean"}
    back = cosim.read_signals(tmp_path / "out" / "signals.csv")
    sig = typed_run.signals
    assert back.dtype == sig.dtype
    assert [back.dtype[n].str for n in back.dtype.names] == ["<f8", "<f8", "<i4", "|b1", "<i4", "<U10", "|b1"]
    assert back.tolist() == sig.tolist()


def test_without_run_json_the_types_are_inferred_from_the_cells(typed_run, tmp_path):
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(tmp_path / "out" / "signals.csv", alone / "signals.csv")
    back = cosim.read_signals(alone / "signals.csv")
    sig = typed_run.signals
    # Integer and Enumeration: int32; Booleans cannot be told from integers: int32 0/1
    assert [back.dtype[n].str for n in back.dtype.names] == ["<f8", "<f8", "<i4", "<i4", "<i4", "<U10", "<i4"]
    for n in sig.dtype.names:
        assert back[n].tolist() == (sig[n].astype(np.int32) if sig.dtype[n] == np.bool_ else sig[n]).tolist(), n


def test_a_run_json_of_other_columns_is_not_used(typed_run, tmp_path):
    info_path = tmp_path / "out" / "run.json"
    info = json.loads(info_path.read_text())
    del info["signal_types"]["ty.toggle"]  # (as if the run.json were another run's)
    info_path.write_text(json.dumps(info))
    back = cosim.read_signals(tmp_path / "out" / "signals.csv")
    assert back.dtype["ty.b_out"] == np.int32 and back.dtype["ty.y"] == np.float64


@pytest.mark.parametrize("cells, dtype", [
    (["1.0", "2.5"], "<f8"), (["1", "-2"], "<i4"), (["nan", "inf"], "<f8"), (["1e-05", "3"], "<f8"),
    (["x", "1"], "<U1"), (["１", "2"], "<U1"),  # a fullwidth digit is text, not an integer
])
def test_inferred_column_types(tmp_path, cells, dtype):
    (tmp_path / "signals.csv").write_text("time [s],c.v [1]\n" + "".join(f"{k}.0,{v}\n" for k, v in enumerate(cells)))
    back = cosim.read_signals(tmp_path / "signals.csv")
    assert back.dtype["time"] == np.float64 and back.dtype["c.v"].str == dtype
