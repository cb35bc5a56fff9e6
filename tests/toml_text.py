"""TOML text of a Python value, for tests that write scenario files.

``toml_value(v)``: a bool as ``true``/``false``, a number by ``repr``, a string quoted (JSON's
quoting is valid TOML for basic strings), a dict as an inline table, any other iterable as an
array.
"""
from __future__ import annotations

import json


def toml_value(value):
    """``value`` as a TOML value (see the module docstring)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    return "[" + ", ".join(toml_value(v) for v in value) + "]"
