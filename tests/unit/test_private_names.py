"""The import rewrite that gives an FMU's bundled copies their private names."""
from __future__ import annotations

import ast

import pytest

from cosim.errors import BuildError
from cosim.fmubuild.private_names import is_private, package_mapping, private_name, rewrite_imports

P = "_adrc_JointADRC_3f9c1a2b"
MAPPING = package_mapping(P, ["controllers_fmu", "pythonfmu"])


def test_private_name_follows_the_digest():
    assert private_name("JointADRC", "3f9c1a2b" + "0" * 56) == P
    assert private_name("JointADRC", "3f9c1a2c" + "0" * 56) != P
    assert MAPPING == {"controllers_fmu": f"{P}_controllers_fmu", "pythonfmu": f"{P}_pythonfmu"}


@pytest.mark.parametrize("name, private", [(P, True), (f"{P}_pythonfmu.enums", True), (f"{P}.x", True),
                                           (f"{P}0", False), ("pythonfmu", False), ("_adrc_JointADRC", False)])
def test_is_private(name, private):
    assert is_private(name, P) is private


@pytest.mark.parametrize("src, expected", [
    ("import pythonfmu\n", f"import {P}_pythonfmu as pythonfmu\n"),
    ("import os, pythonfmu as pf\n", f"import os, {P}_pythonfmu as pf\n"),
    ("import pythonfmu.enums as e\n", f"import {P}_pythonfmu.enums as e\n"),
    ("from pythonfmu.enums import Fmi2Status\n", f"from {P}_pythonfmu.enums import Fmi2Status\n"),
    ("from controllers_fmu.adrc.eso import (LinearESO,\n    X)  # note\n",
     f"from {P}_controllers_fmu.adrc.eso import LinearESO, X  # note\n"),
    ("def f():\n    from pythonfmu import Real  # é\n    return Real\n",
     f"def f():\n    from {P}_pythonfmu import Real  # é\n    return Real\n"),
])
def test_imports_of_bundled_names_are_renamed(src, expected):
    assert rewrite_imports(src, MAPPING) == expected


@pytest.mark.parametrize("src", [
    "from . import eso\nfrom .eso import LinearESO\n",  # relative: inside the package already
    "import numpy as np\nfrom plants_fmu.models import auv\n",  # not bundled under this mapping
    "text = 'import pythonfmu'\n# from pythonfmu import x\n",  # strings and comments
    "import controllers_fmu_extra\nfrom pythonfmux import y\n",  # other names with the same start
])
def test_everything_else_is_unchanged(src):
    assert rewrite_imports(src, MAPPING) == src


def test_rewrite_is_idempotent_and_keeps_the_tree_otherwise():
    src = "import math\nfrom pythonfmu import Real\nx = math.pi\n"
    once = rewrite_imports(src, MAPPING)
    assert rewrite_imports(once, MAPPING) == once
    assert ast.dump(ast.parse(once).body[2]) == ast.dump(ast.parse(src).body[2])


def test_import_of_a_submodule_without_as_is_refused():
    with pytest.raises(BuildError, match=r"x\.py: line 2: 'import pythonfmu\.enums' binds the shared name"):
        rewrite_imports("import os\nimport pythonfmu.enums\n", MAPPING, "x.py")


def test_a_syntax_error_names_the_file_and_line():
    with pytest.raises(BuildError, match=r"^bad\.py: line 1: "):
        rewrite_imports("from pythonfmu import (\n", MAPPING, "bad.py")
