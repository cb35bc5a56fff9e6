"""The slave kit's declarations: vectors, parameter tables, Integer choices, storage."""
from __future__ import annotations

import pytest
from pythonfmu import Boolean, Integer, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Variability

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, choose, parameter_rows, scalar, vector


def test_vector_elements_are_numbered_and_labelled():
    elems = vector("tau", (0.0, 1.0, 2.0), "torque {i} about {a} [N.m]", INPUT, labels=("x", "y", "z"))
    assert [(v.name, v.index, v.description) for v in elems] == [
        ("tau[1]", 0, "torque 1 about x [N.m]"), ("tau[2]", 1, "torque 2 about y [N.m]"),
        ("tau[3]", 2, "torque 3 about z [N.m]")]
    assert {v.fmi_type for v in elems} == {"Real"}


@pytest.mark.parametrize("default, fmi_type", [(0.5, "Real"), (3, "Integer"), (True, "Boolean")])
def test_the_fmi_type_follows_the_default(default, fmi_type):
    assert scalar("x", default, "x [1]", PARAMETER).fmi_type == fmi_type


def test_parameter_rows_describe_with_source_and_unit():
    rows = [{"name": "m", "value": 2.0, "unit": "kg", "doc": "mass\n  of the body", "source": "Table 1"},
            {"name": "n", "value": 4, "unit": "1", "doc": "count", "source": "ours"},
            {"name": "J", "value": [1.0, 2.0], "unit": "kg.m2", "doc": "inertia", "source": "Table 2"}]
    out = parameter_rows(rows, vector_description="{doc} ({{j}}) [{unit}]", labels=("a", "b"))
    assert [(v.name, v.description, v.fmi_type, v.in_table) for v in out] == [
        ("m", "mass of the body (Table 1) [kg]", "Real", True), ("n", "count (ours)", "Integer", True),
        ("J[1]", "inertia (Table 2) (a) [kg.m2]", "Real", True), ("J[2]", "inertia (Table 2) (b) [kg.m2]", "Real", True)]


@pytest.mark.parametrize("value, message", [
    (3, "method: expected 0, 1 or 2, got 3"), (-1, "method: expected 0, 1 or 2, got -1"),
    (True, "method: expected 0, 1 or 2, got True"), (1.0, "method: expected 0, 1 or 2, got 1.0")])
def test_choose_refuses_what_is_not_an_index(value, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        choose("method", value, ("a", "b", "c"))


def test_choose_names_labelled_choices():
    assert choose("trajectory", 1, ("eight", "circle")) == "circle"
    with pytest.raises(ValueError, match=r"^trajectory: expected 0 \(figure eight\) or 1 \(circle\), got 5$"):
        choose("trajectory", 5, ("eight", "circle"), labels=("figure eight", "circle"))


class _Demo(ModelSlave):
    """A slave of every kind of variable, around a model that adds its input to a sum."""

    VARIABLES = (
        *parameter_rows([{"name": "g", "value": 2.0, "unit": "1", "doc": "gain", "source": "s"}]),
        scalar("on", True, "switch", INPUT, variability=Fmi2Variability.discrete),
        scalar("n", 1, "repeats", PARAMETER),
        *vector("x", (0.0, 0.0), "input {i} [m]", INPUT),
        scalar("y", 0.0, "output [m]", OUTPUT),
        scalar("twice", 0.0, "2 y, computed when read [m]", OUTPUT, getter=lambda s: 2 * s.y),
    )

    def make_model(self):
        if self.n < 1:
            raise ValueError(f"n: expected >= 1, got {self.n}")
        return _Sum(self.par["g"])

    def advance(self, current_time, step_size):
        self.y = self.model.add(sum(self.x) * self.n if self.on else 0.0)


class _Sum:
    def __init__(self, g):
        self.g, self.total = g, 0.0

    def add(self, v):
        self.total += self.g * v
        return self.total

    def get_state(self):
        return {"total": self.total}

    def set_state(self, state):
        self.total = state["total"]


def test_a_declared_slave_registers_stores_and_delegates():
    s = _Demo(instance_name="d", resources=".")
    kinds = [(v.name, type(v).__name__, v.causality) for v in s.vars.values()]
    assert kinds == [("g", "Real", Fmi2Causality.parameter), ("on", "Boolean", Fmi2Causality.input),
                     ("n", "Integer", Fmi2Causality.parameter), ("x[1]", "Real", Fmi2Causality.input),
                     ("x[2]", "Real", Fmi2Causality.input), ("y", "Real", Fmi2Causality.output),
                     ("twice", "Real", Fmi2Causality.output)]
    assert isinstance(s.vars[1], Boolean) and isinstance(s.vars[2], Integer) and isinstance(s.vars[0], Real)
    assert s.vars[3].cosim_item == (s.x, 0)
    s.setup_experiment(0.0, 1.0, None)
    s.enter_initialization_mode()
    s.set_real([0, 3, 4], [3.0, 1.0, 0.5])
    s.set_integer([2], [2])
    s.exit_initialization_mode()
    assert s.par == {"g": 3.0} and s.x == [1.0, 0.5]
    assert s.do_step(0.0, 0.1) is True
    assert s.get_real([5, 6]) == [9.0, 18.0]
    state = s._get_fmu_state()
    assert s.do_step(0.1, 0.1) is True and s.get_real([5]) == [18.0]
    s._set_fmu_state(state)
    assert s.model.total == 9.0 and s.get_real([5]) == [9.0]


def test_a_declared_slave_refuses_its_bad_parameter():
    s = _Demo(instance_name="d", resources=".")
    s.set_integer([2], [0])
    s.exit_initialization_mode()
    assert s.model is None and s.do_step(0.0, 0.1) is False
    assert [m.msg for m in s.log_queue][-1] == "bad parameter: n: expected >= 1, got 0"
