"""The contract of every slave of ``cosim.fmubuild.build.discover_slaves()``, in process (no FMU built).

Each slave documents every variable (a Real with its unit), refuses a bad parameter at
the first step (logged as ``bad parameter: ...`` when initialisation ends), refuses a
step size that is not finite and positive, and steps without error at its defaults.
"""
from __future__ import annotations

import importlib
from pathlib import Path
import math

import pytest
from pythonfmu import Integer, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Status

from controllers_fmu.slavekit import ModelSlave
from cosim.fmubuild.build import _slave_class_name, _unit_of, discover_slaves

SOURCES = discover_slaves()

#: per slave, a parameter value its pure code refuses
ROOT = Path(__file__).resolve().parents[2]

BAD_PARAMETER = {
    "AgvGuidance": ("trajectory", 2),
    "AgvPaperPlant": ("f_noise_std", -1.0),
    "AgvPlant": ("ke", -1.0),
    "AgvSpeedController": ("k", -1.0),
    "AgvSteeringADRC": ("observer", 3),
    "AgvSteeringTestPlant": ("b", 0.0),
    "AuvAttitudeController": ("J[2]", -1.0),
    "DCMotor": ("J", -1.0),
    "AuvPlant": ("J[1]", -1.0),
    "JointADRC": ("method", 3),
    "JointPID": ("anti_windup", 3),
    "LinearADRC": ("order", 4),
    "ManipulatorPlant": ("L1", -1.0),
    "ManipulatorTrajectory": ("Rx", -1.0),
    "MassSpringDamper": ("m", -1.0),
    "NonlinearADRC": ("order", 3),
    "Schedule": ("ev_channel[1]", 13),
}


def slave_class(source):
    module = importlib.import_module(f"{source.package_dir.name}.slaves.{source.script.stem}")
    return getattr(module, source.class_name)


CLASSES = [slave_class(s) for s in SOURCES]


def make(cls):
    return cls(instance_name="s", resources=".")


def step_size(cls):
    return float(cls.default_experiment.step_size)


def set_by_name(slave, name, value):
    vr, var = next((vr, v) for vr, v in slave.vars.items() if v.name == name)
    setter = slave.set_real if isinstance(var, Real) else slave.set_integer if isinstance(var, Integer) \
        else slave.set_boolean
    setter([vr], [value])


def initialise(cls, values=()):
    slave = make(cls)
    slave.setup_experiment(0.0, 1.0, None)
    slave.enter_initialization_mode()
    for name, value in values:
        set_by_name(slave, name, value)
    slave.exit_initialization_mode()
    return slave


def errors(slave):
    return [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]


def test_every_slave_has_a_bad_parameter_here():
    assert sorted(BAD_PARAMETER) == sorted(s.class_name for s in SOURCES)
    scripts = {p for pkg in ("controllers_fmu", "plants_fmu")
               for p in (ROOT / pkg / "slaves").glob("*_slave.py")}
    assert {s.script for s in SOURCES} == scripts  # discovery finds every slave script


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_variable_is_described_and_every_real_has_a_unit(cls):
    variables = list(make(cls).vars.values())
    assert variables
    for var in variables:
        assert var.description and var.description.strip(), (cls.__name__, var.name)
        if isinstance(var, Real) and var.name not in getattr(cls, "PLANT_UNITS", ()):
            assert _unit_of(var.description), (cls.__name__, var.name, var.description)
    # a general block's signals are in its plant's units: declared without one, and listed
    plant_units = getattr(cls, "PLANT_UNITS", frozenset())
    assert plant_units <= {v.name for v in variables if isinstance(v, Real) and not _unit_of(v.description)
                           and v.description.endswith("(in the plant's units)")}


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_names_are_unique_and_the_class_is_a_model_slave(cls):
    names = [v.name for v in make(cls).vars.values()]
    assert len(names) == len(set(names))
    assert issubclass(cls, ModelSlave)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_defaults_step_without_error(cls):
    slave = initialise(cls)
    assert slave.do_step(0.0, step_size(cls)) is True
    assert errors(slave) == []
    outputs = [vr for vr, v in slave.vars.items() if v.causality == Fmi2Causality.output and isinstance(v, Real)]
    assert all(math.isfinite(x) for x in slave.get_real(outputs))


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_a_bad_parameter_is_refused_at_the_first_step(cls):
    slave = initialise(cls, [BAD_PARAMETER[cls.__name__]])
    assert [m for m in errors(slave) if m.startswith("bad parameter: ")], errors(slave)
    slave.log_queue.clear()
    assert slave.do_step(0.0, step_size(cls)) is False
    assert errors(slave) and errors(slave)[0].startswith("bad parameter: ")
    assert slave.do_step(step_size(cls), step_size(cls)) is False  # and at every later step


@pytest.mark.parametrize("factor", [0.0, -1.0, math.nan, math.inf])
@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_a_bad_step_is_refused(cls, factor):
    slave = initialise(cls)
    bad = factor * step_size(cls) if factor else 0.0
    assert slave.do_step(0.0, bad) is False
    assert errors(slave) and "step" in errors(slave)[0]
    slave.log_queue.clear()
    assert slave.do_step(0.0, step_size(cls)) is True  # a bad step changes nothing
    assert errors(slave) == []


@pytest.mark.parametrize("cls", [c for c in CLASSES if c.STEP_IS_TS], ids=lambda c: c.__name__)
def test_a_step_other_than_Ts_is_refused(cls):
    slave = initialise(cls)
    assert slave.do_step(0.0, 2 * step_size(cls)) is False
    assert "differs from Ts" in errors(slave)[0]


@pytest.mark.parametrize("base", ["ModelSlave", "slavekit.ModelSlave", "Fmi2Slave"])
def test_the_build_finds_a_class_derived_from_either_base(tmp_path, base):
    script = tmp_path / "x_slave.py"
    script.write_text(f"class Helper:\n    pass\n\n\nclass X({base}):\n    pass\n")
    assert _slave_class_name(script) == "X"
