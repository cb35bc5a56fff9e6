"""Each FMU's ``documentation/index.html`` stands on its own (issue 21).

A source file the page names is a member of the FMU (the page then also carries that
module's docstring), or the page says it is a project file not bundled in the FMU. Before,
the pages named ``controllers_fmu/adrc/linear_adrc.py`` and the like, which no FMU holds.
"""
from __future__ import annotations

import html
import re
import zipfile

import pytest

NOT_BUNDLED = " (a project file, not bundled in this FMU)"


def _fmus(fmu_dir):
    return sorted(fmu_dir.glob("*.fmu")) + sorted(fmu_dir.glob("fmi3/*.fmu"))


def test_every_source_file_a_page_names_is_in_the_fmu_or_said_not_to_be(fmu_dir):
    pages = 0
    for fmu in _fmus(fmu_dir):
        with zipfile.ZipFile(fmu) as z:
            page = html.unescape(z.read("documentation/index.html").decode())
            members = set(z.namelist())
        for match in re.finditer(r"[\w./-]*\w\.py\b", page):
            name = match.group(0)
            said = page[match.end():match.end() + len(NOT_BUNDLED)] == NOT_BUNDLED
            assert name in members or said, f"{fmu.relative_to(fmu_dir)}: names {name}, not in the FMU"
        pages += 1
    assert pages >= 17  # every FMU (and the FMI 3.0 editions, when the folder holds them)


@pytest.mark.parametrize("name", ["LinearADRC", "NonlinearADRC", "DCMotor"])
def test_the_page_carries_the_algorithm_it_points_to(fmu_dir, name):
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        page = html.unescape(z.read("documentation/index.html").decode())
    module = {"LinearADRC": "linear_adrc.py", "NonlinearADRC": "nonlinear_adrc.py", "DCMotor": "linear_plants.py"}
    assert re.search(rf"--- resources/_adrc_{name}_\w+_(controllers|plants)_fmu/[\w/]*{module[name]} ---", page)
