"""The planned Float64 exchange of adrc-cosim's FMI 3.0 export layer (cosim/fmubuild/fmi3_export).

The layer asks the loader (``slave_loader3.plan3``) once per set of value references how to
reach each variable, then reads and writes the values in C (``python_runtime.h``, shared with
the FMI 2.0 layer). Here:

* the plan of every kind of variable: the slave kit's stored Float64 (``cosim_item``: the
  subscript its accessors are), pythonfmu3's default accessors (the owner's attribute), a
  variable's own getter or setter, and the generic path for arrays, other types and a
  variable without a setter, on slaves built in this process by the loader's own
  ``instantiate3`` (the loader text run as the layer runs it);
* each planned access gives what pythonfmu3's generic ``get_float64``/``set_float64`` give;
* through ctypes, on a built FMU: a set planned before initialisation does not let a fixed
  parameter be set after it, a getter that raises is fmi3Error with its text on every read of
  a planned set, and planned reads and writes return the values.
"""
from __future__ import annotations

import ctypes
import math

import pytest

from cosim.fmubuild import export_layer
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, parameter_rows, scalar, vector
from controllers_fmu.slavekit.fmi3.model_slave import ModelSlave as ModelSlave3

from test_fmi3_export_layer import ERROR, OK, Host3, fmi3_dir, probe  # noqa: F401 (fixtures)

ATTR, ITEM, CALL = 0, 1, 2


def _loader():
    """The namespace of the FMI 3.0 layer's loader (both texts, one namespace, as the layer)."""
    ns = {"__name__": "adrc_cosim_slave_loader"}
    exec(export_layer.LOADER.read_text() + export_layer.LOADER3.read_text(), ns)
    return ns


class _Kit3(ModelSlave3):
    """A kit slave of every kind of stored and computed variable (FMI 3.0 base)."""

    VARIABLES = (
        *parameter_rows([{"name": "g", "value": 2.0, "unit": "1", "doc": "gain", "source": "s"}]),
        scalar("on", True, "switch", INPUT),
        *vector("x", (0.0, 0.0), "input {i} [m]", INPUT),
        scalar("y", 0.0, "output [m]", OUTPUT),
        scalar("twice", 0.0, "2 y, computed when read [m]", OUTPUT, getter=lambda s: 2 * s.y),
        scalar("k", 1.5, "a fixed parameter [1]", PARAMETER),
    )

    def make_model(self):
        return object()

    def advance(self, current_time, step_size):
        self.y = self.par["g"] * sum(self.x)


_PLAIN = '''
import numpy as np
from pythonfmu3 import Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32


class Plain3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.u, self.y, self.n = 0.0, 0.0, 1.0, 2
        self.v = np.zeros(2)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("y", causality=Fmi3Causality.output))
        self.register_variable(Int32("n", causality=Fmi3Causality.output))
        self.register_variable(Float64("v", causality=Fmi3Causality.input, dimensions=[Dimension(start="2")],
                                       start=self.v))
        self.register_variable(Float64("w", causality=Fmi3Causality.output, getter=lambda: 3.0 * self.y))
        self.register_variable(Float64("z", causality=Fmi3Causality.input, getter=lambda: 0.0))
'''


def _plain_class():
    ns = {}
    exec(_PLAIN, ns)
    return ns["Plain3"]


def _instantiate(cls):
    """``(slave, planner)`` by the loader's instantiate3."""
    got = _loader()["instantiate3"](cls, "t", ".", False)
    return got[0], got[6]


def _vr(slave, name):
    return next(vr for vr, var in slave.vars.items() if var.name == name)


def _kinds(plan):
    return None if plan is None else [p[0] for p in plan]


def test_kit_variables_are_planned_by_their_subscript_or_getter():
    s, plan = _instantiate(_Kit3)
    vr = {name: _vr(s, name) for name in ("g", "x[1]", "x[2]", "y", "twice", "k", "time")}
    got = plan([vr["g"], vr["x[2]"], vr["y"], vr["k"]], False)
    assert got == ((ITEM, s.par, "g"), (ITEM, s.x, 1), (ITEM, s.__dict__, "y"), (ITEM, s.__dict__, "k"))
    assert _kinds(plan([vr["twice"], vr["time"]], False)) == [CALL, CALL]
    assert plan([vr["x[1]"], vr["g"]], True) == ((ITEM, s.x, 0), (ITEM, s.par, "g"))
    assert plan([vr["twice"]], True) is None  # computed: no setter, the generic path says so
    assert plan([_vr(s, "on")], False) is None  # a Boolean: never planned


def test_pythonfmu3_default_accessors_are_planned_as_the_attribute():
    s, plan = _instantiate(_plain_class())
    vr = {name: _vr(s, name) for name in ("time", "u", "y", "n", "v", "w", "z")}
    assert plan([vr["y"], vr["u"], vr["time"]], False) == ((ATTR, s, "y"), (ATTR, s, "u"), (ATTR, s, "time"))
    assert plan([vr["u"]], True) == ((ATTR, s, "u"),)
    assert _kinds(plan([vr["w"]], False)) == [CALL]
    assert plan([vr["z"]], True) is None  # its own getter and no setter: the generic path
    assert plan([vr["u"], vr["v"]], False) is None  # an array in the set
    assert plan([vr["n"]], False) is None  # an Int32
    assert plan([987654], False) is None


def _read(access):
    kind, obj, key = access
    return getattr(obj, key) if kind == ATTR else obj[key] if kind == ITEM else obj()


def _write(access, value):
    kind, obj, key = access
    if kind == ATTR:
        setattr(obj, key, value)
    elif kind == ITEM:
        obj[key] = value
    else:
        obj(value)


@pytest.mark.parametrize("cls", [_Kit3, _plain_class()], ids=["slave kit", "pythonfmu3 defaults"])
def test_a_planned_access_reads_and_writes_what_the_generic_path_does(cls):
    """Every scalar Float64 that has a plan: its read equals ``get_float64``, and a write
    through it leaves the slave as ``set_float64`` of the same value does."""
    s, plan = _instantiate(cls)
    twin, _ = _instantiate(cls)
    floats = [vr for vr, var in s.vars.items() if type(var).__name__ == "Float64" and not var.dimensions]
    assert floats
    for k, vr in enumerate(floats):
        got = plan([vr], False)
        assert float(_read(got[0])) == s.get_float64([vr])[0]
        put = plan([vr], True)
        if put is not None:
            _write(put[0], 0.25 + k)
            twin.set_float64([vr], [0.25 + k])
    assert [s.get_float64([vr]) for vr in floats] == [twin.get_float64([vr]) for vr in floats]
    assert floats == [vr for vr in floats if plan([vr], False) is not None]


# --- through the C layer -----------------------------------------------------------------

def test_a_set_planned_before_initialisation_does_not_open_a_fixed_parameter(fmi3_dir, tmp_path):
    h = Host3(fmi3_dir / "LinearADRC.fmu", tmp_path)
    ts = h.vr("Ts")  # fixed (b0 and the other gains are tunable: issue 21)
    assert h.set("Float64", ts, 0.002) == OK
    assert h.set("Float64", ts, 0.0025) == OK  # the planned set, again before initialisation
    h.init()
    assert h.set("Float64", ts, 0.003) == ERROR
    assert any("Ts" in m and "fixed parameter" in m for m in h.errors()), h.errors()
    h.free()


def test_planned_reads_and_writes_return_the_values(probe, tmp_path):
    h = Host3(probe, tmp_path)
    x, gain, y = h.vr("x"), h.vr("gain"), h.vr("y")
    h.init()
    for k in range(3):
        assert h.set("Float64", [x, gain], [1.0 + k, 3.0]) == OK
        assert h.step(0.01 * k)[0] == OK
        assert h.get("Float64", [y, x, gain]) == (OK, [3.0 * (1.0 + k) + 1.0, 1.0 + k, 3.0])
    assert h.set("Float64", [x, gain], [1.0, math.nan]) == ERROR  # checked before the plan is used
    assert not any("boom" in m for m in h.errors())
    h.free()


def test_a_getter_that_raises_in_a_planned_set_is_an_error_with_its_text(probe, tmp_path):
    for round_ in range(2):  # the second instance finds nothing planned from the first
        h = Host3(probe, tmp_path)
        y, boom = h.vr("y"), h.vr("boom")
        h.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0), ctypes.c_double(0),
               ctypes.c_bool(False), ctypes.c_double(0))
        assert h.get("Float64", [y, boom]) == (OK, [0.0, 0.0])  # not armed yet: the set is planned
        assert h.call("fmi3ExitInitializationMode") == OK
        status, _ = h.get("Float64", [y, boom])
        assert status == ERROR, round_
        assert any("fmi3GetFloat64" in m and "boom cannot be read" in m for m in h.errors()), h.errors()
        h.free()
