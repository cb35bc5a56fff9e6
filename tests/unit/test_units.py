"""cosim.units: unit strings to FMI BaseUnit exponents, factor and offset; the check of a
connection between two units; the UnitDefinitions the build writes."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest

from cosim import units
from cosim.errors import UnitError


def _exps(**e):
    return tuple(e.get(k, 0) for k in units.BASE_NAMES)


@pytest.mark.parametrize("text, exponents, factor", [
    ("", {}, 1.0),
    ("1", {}, 1.0),
    ("s", {"s": 1}, 1.0),
    ("m/s2", {"m": 1, "s": -2}, 1.0),
    ("N", {"kg": 1, "m": 1, "s": -2}, 1.0),
    ("N.m", {"kg": 1, "m": 2, "s": -2}, 1.0),
    ("N*m", {"kg": 1, "m": 2, "s": -2}, 1.0),
    ("kg.m2/s2", {"kg": 1, "m": 2, "s": -2}, 1.0),
    ("kg*m^2*s^-2", {"kg": 1, "m": 2, "s": -2}, 1.0),
    ("m**2", {"m": 2}, 1.0),
    ("1/s", {"s": -1}, 1.0),
    ("N.m.s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
    ("V/(rad.s)", {"kg": 1, "m": 2, "s": -4, "A": -1, "rad": -1}, 1.0),
    ("rad/(s2.V)", {"rad": 1, "kg": -1, "m": -2, "s": 1, "A": 1}, 1.0),
    ("(m/s)2", {"m": 2, "s": -2}, 1.0),
    ("deg", {"rad": 1}, math.pi / 180),
    ("km/h", {"m": 1, "s": -1}, 1000 / 3600),
    ("mm", {"m": 1}, 1e-3),
    ("ms", {"s": 1}, 1e-3),
    ("min", {"s": 1}, 60.0),
    ("mN.m", {"kg": 1, "m": 2, "s": -2}, 1e-3),
    ("g", {"kg": 1}, 1e-3),
    ("mol", {"mol": 1}, 1.0),
    ("cd", {"cd": 1}, 1.0),
    ("K", {"K": 1}, 1.0),
    ("W", {"kg": 1, "m": 2, "s": -3}, 1.0),
    ("%", {}, 0.01),
])
def test_parse(text, exponents, factor):
    b = units.parse(text)
    assert b.exponents == _exps(**exponents)
    assert b.factor == pytest.approx(factor, rel=1e-14)
    assert b.offset == 0.0


def test_degree_celsius_has_an_offset():
    b = units.parse("degC")
    assert (b.exponents, b.factor, b.offset) == (_exps(K=1), 1.0, 273.15)


@pytest.mark.parametrize("text", ["foo", "m/", "(m", "m)", "N..m", "m^x", "kdegC", "degC/s", "/s", "kkg"])
def test_a_unit_that_cannot_be_read_is_one_line(text):
    with pytest.raises(UnitError) as info:
        units.parse(text)
    assert "\n" not in str(info.value)
    assert repr(text) in str(info.value) or repr(text.split("/")[0]) in str(info.value)


def test_every_unit_the_slaves_declare_parses_to_the_table_the_build_had():
    """The per-unit table cosim/fmubuild/build.py held before this module (copied here), parsed."""
    table = {
        "m/s2": {"m": 1, "s": -2}, "kg/m3": {"kg": 1, "m": -3}, "N.m": {"kg": 1, "m": 2, "s": -2},
        "rad/s2": {"rad": 1, "s": -2}, "1/s2": {"s": -2}, "kg.m2": {"kg": 1, "m": 2},
        "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
        "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
        "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
        "N.m/A": {"kg": 1, "m": 2, "s": -2, "A": -1}, "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1},
        "V/rad": {"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1},
    }
    for text, exps in table.items():
        assert units.parse(text) == units.BaseUnit(_exps(**exps)), text


@pytest.mark.parametrize("a, b", [("N.m", "N*m"), ("N.m", "kg.m2/s2"), ("1/s", "Hz"), ("J", "N.m")])
def test_equal_base_units_connect(a, b):
    assert units.connection_check("x.y", a, units.parse(a), "u.v", b, units.parse(b)) is None


def test_degrees_to_radians_is_refused_with_the_scale_to_declare():
    why = units.connection_check("p.angle", "deg", units.parse("deg"), "c.y", "rad", units.parse("rad"))
    assert why.startswith("unit mismatch: 'p.angle' is [deg], 'c.y' is [rad]")
    assert f"scale = {math.pi / 180!r}, offset = 0.0" in why
    back = units.connection_check("c.y", "rad", units.parse("rad"), "p.angle", "deg", units.parse("deg"))
    assert f"scale = {180 / math.pi!r}" in back


def test_celsius_to_kelvin_names_the_offset():
    why = units.connection_check("a.T", "degC", units.parse("degC"), "b.T", "K", units.parse("K"))
    assert "scale = 1.0, offset = 273.15" in why


def test_other_dimensions_are_refused_naming_both():
    why = units.connection_check("a.x", "m", units.parse("m"), "b.v", "m/s", units.parse("m/s"))
    assert "declare a conversion with scale/offset" in why and "m against m/s" in why


def test_a_declared_unit_wins_over_its_name():
    """An FMU's UnitDefinitions say what its unit names mean (a name no parser knows)."""
    defs = {"furlong": units.BaseUnit(_exps(m=1), 201.168)}
    assert units.of("furlong", defs, "p.x").factor == 201.168
    with pytest.raises(UnitError, match=r"'p\.x' has unit \[furlong\], which is not declared"):
        units.of("furlong", {}, "p.x")


def test_unit_definitions_write_base_units():
    ud = units.unit_definitions(["N.m", "deg", "1"], ET)
    got = {u.get("name"): u.find("BaseUnit").attrib for u in ud.findall("Unit")}
    assert got["N.m"] == {"kg": "1", "m": "2", "s": "-2"}
    assert got["deg"] == {"rad": "1", "factor": repr(math.pi / 180)}
    assert got["1"] == {}


def test_declared_reads_fmpy_unit_definitions(tmp_path):
    from fmpy.model_description import BaseUnit, Unit

    u = Unit("deg")
    u.baseUnit = BaseUnit()
    u.baseUnit.rad, u.baseUnit.factor = 1, math.pi / 180

    class MD:
        unitDefinitions = [u, Unit("plain")]

    assert units.declared(MD) == {"deg": units.BaseUnit(_exps(rad=1), math.pi / 180)}


_MD2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{0}">
  <CoSimulation modelIdentifier="m"/>
  <UnitDefinitions><Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit></UnitDefinitions>
  <TypeDefinitions><SimpleType name="Torque"><Real unit="N.m"/></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="tau" valueReference="1" causality="output" variability="continuous">
      <Real declaredType="Torque"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="continuous">
      <Real declaredType="Torque" unit="N*m"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>
"""
_MD3 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{0}">
  <CoSimulation modelIdentifier="m"/>
  <UnitDefinitions><Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit></UnitDefinitions>
  <TypeDefinitions><Float64Type name="Torque" unit="N.m"/></TypeDefinitions>
  <ModelVariables>
    <Float64 name="tau" valueReference="1" causality="output" variability="continuous" declaredType="Torque"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous" declaredType="Torque" unit="N*m"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="1"/><Output valueReference="2"/></ModelStructure>
</fmiModelDescription>
"""


@pytest.mark.parametrize("text", [_MD2, _MD3], ids=["fmi2", "fmi3"])
def test_a_unit_from_the_declared_type(text, tmp_path):
    """A variable without its own unit takes its declared type's (FMI 2.0 SimpleType,
    FMI 3.0 Float64Type); its own wins; the UnitDefinitions give the BaseUnit."""
    from fmpy import read_model_description

    from cosim.engine.scenario import _unit

    path = tmp_path / "modelDescription.xml"
    path.write_text(text)
    md = read_model_description(str(path), validate=False)
    by_name = {v.name: v for v in md.modelVariables}
    assert _unit(by_name["tau"]) == "N.m"
    assert _unit(by_name["x"]) == "N*m"
    assert units.declared(md)["N.m"] == units.parse("N*m")
