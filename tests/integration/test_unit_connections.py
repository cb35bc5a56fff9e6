"""Connected units are compared by their FMI BaseUnit (cosim.units): ``N.m`` and ``N*m``
connect, ``deg`` to ``rad`` is refused with the scale to declare, a unit that cannot be
read is one line naming the variable; the FMU's own UnitDefinitions come first."""
from __future__ import annotations

import math
import re
import zipfile

import pytest

import cosim
from cosim.errors import ScenarioError
from cosim.locations import scenario_root

_UNIT_DEFINITIONS = re.compile(r"\s*<UnitDefinitions>.*?</UnitDefinitions>", re.S)


def _relabelled(fmu_dir, tmp_path, old, new, definitions=None):
    """A copy of AuvPlant.fmu whose variables of unit ``old`` declare ``new``; its
    UnitDefinitions replaced by ``definitions`` (XML text; none by default, so the unit
    strings are parsed)."""
    src, dst = fmu_dir / "AuvPlant.fmu", tmp_path / f"AuvPlant_{len(list(tmp_path.glob('*.fmu')))}.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                text = _UNIT_DEFINITIONS.sub("", data.decode())
                text = text.replace(f'unit="{old}"', f'unit="{new}"')
                if definitions:
                    text = text.replace("<ModelVariables>", f"{definitions}\n  <ModelVariables>", 1)
                data = text.encode()
            zout.writestr(item, data)
    return dst


def _hover(plant_fmu, write_scenario, conversion=""):
    text = (scenario_root() / "auv" / "hover.toml").read_text()
    text = text.replace('fmu = "AuvPlant"', f'fmu = "{plant_fmu}"')
    text = text.replace('from = "plant.omega"\nto = "controller.omega"',
                        f'from = "plant.omega"\nto = "controller.omega"\n{conversion}')
    return write_scenario(text)


def test_n_dot_m_and_n_times_m_connect(fmu_dir, tmp_path, write_scenario):
    """The plant's torques in N*m, the controller's in N.m (refused as strings before)."""
    plant = _relabelled(fmu_dir, tmp_path, "N.m", "N*m")
    scn = cosim.load_scenario(_hover(plant, write_scenario), fmu_dir=fmu_dir)
    assert scn.component("plant").variables["tau[1]"].unit == "N*m"
    assert scn.component("controller").variables["tau[1]"].unit == "N.m"


def test_degrees_to_radians_is_refused_with_the_scale_to_write(fmu_dir, tmp_path, write_scenario):
    plant = _relabelled(fmu_dir, tmp_path, "rad/s", "deg/s")
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(_hover(plant, write_scenario), fmu_dir=fmu_dir)
    message = str(info.value)
    assert "\n" not in message
    assert "connections[1]: unit mismatch: 'plant.omega[1]' is [deg/s], 'controller.omega[1]' is [rad/s]" in message
    assert f"scale = {math.pi / 180!r}, offset = 0.0" in message
    # written as told, it loads
    scn = cosim.load_scenario(_hover(plant, write_scenario, f"scale = {math.pi / 180!r}"), fmu_dir=fmu_dir)
    assert [c.scale for c in scn.connections if c.dst_var == "omega[1]"] == [math.pi / 180]


def test_a_unit_that_cannot_be_read_names_the_variable(fmu_dir, tmp_path, write_scenario):
    plant = _relabelled(fmu_dir, tmp_path, "rad/s", "furlong")
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(_hover(plant, write_scenario), fmu_dir=fmu_dir)
    assert str(info.value).endswith(
        "connections[1]: 'plant.omega[1]' has unit [furlong], which is not declared in its FMU's "
        "UnitDefinitions and cannot be read: unknown unit symbol 'furlong' in 'furlong'")


def test_the_fmus_unit_definitions_come_first(fmu_dir, tmp_path, write_scenario):
    """A unit name no parser knows, declared with its BaseUnit by the FMU: compared by it."""
    declared = ('<UnitDefinitions><Unit name="furlong"><BaseUnit rad="1" s="-1" factor="201.168"/></Unit>'
                '</UnitDefinitions>')
    plant = _relabelled(fmu_dir, tmp_path, "rad/s", "furlong", declared)
    with pytest.raises(ScenarioError, match=r"declare the conversion scale = 201\.168, offset = 0\.0"):
        cosim.load_scenario(_hover(plant, write_scenario), fmu_dir=fmu_dir)
