"""Private names for the code an FMU bundles, and the import rewrite that applies them.

pythonfmu puts an FMU's ``resources/`` folder first on ``sys.path`` and imports the slave
script by the module name in ``resources/slavemodule.txt``. Bundled under the shared names
(``controllers_fmu``, ``plants_fmu``, ``pythonfmu``), the first FMU loaded in a process
would serve every later one, and would shadow the installed project. So every top-level
name an FMU bundles is made its own:

* the slave script is the module ``P`` with ``P = _adrc_<ModelIdentifier>_<h>``, where
  ``h`` is the first 8 hex digits of the build's content digest (which covers the slave,
  every bundled file, the pythonfmu version and the build format);
* a bundled package ``name`` is the package ``P_name`` (``P_controllers_fmu``,
  ``P_plants_fmu``, ``P_pythonfmu``).

Two builds with different bundled content therefore have different names, and an FMU
adds nothing to ``sys.modules`` but names that start with ``P``.

:func:`rewrite_imports` renames the bundled top-level names in ``import`` and
``from ... import`` statements of a bundled copy (never in the repository's sources). It
works on the syntax tree: each statement that names a mapped package is replaced by the
unparsed renamed statement, and the result is parsed again and checked to be exactly
the renamed tree (nothing else changed) with no import of a mapped name left.
"""
from __future__ import annotations

import ast

from ..errors import BuildError

#: first characters of every private name
PREFIX = "_adrc_"

#: hex digits of the content digest in a private name
DIGEST_CHARS = 8


def private_name(model_identifier, digest):
    """The private module name of an FMU's slave script: ``_adrc_<id>_<digest[:8]>``."""
    return f"{PREFIX}{model_identifier}_{digest[:DIGEST_CHARS]}"


def package_mapping(private, packages):
    """Shared top-level name -> private name, for each bundled package."""
    return {name: f"{private}_{name}" for name in packages}


def is_private(module_name, private):
    """Whether ``module_name`` (a ``sys.modules`` key) is one of the names of ``private``."""
    return module_name == private or module_name.startswith(private + "_") \
        or module_name.startswith(private + ".")


def _renamed(node, mapping, filename):
    """The renamed copy of an import statement that names a mapped package, else None."""
    if isinstance(node, ast.ImportFrom):
        top, _, rest = (node.module or "").partition(".")
        if node.level or top not in mapping:
            return None
        return ast.ImportFrom(module=mapping[top] + (f".{rest}" if rest else ""),
                              names=node.names, level=0)
    if not isinstance(node, ast.Import) or not any(a.name.split(".")[0] in mapping for a in node.names):
        return None
    names = []
    for alias in node.names:
        top, _, rest = alias.name.partition(".")
        if top not in mapping:
            names.append(alias)
        elif alias.asname is None and rest:
            parent, _, last = alias.name.rpartition(".")
            raise BuildError(f"{filename}: line {node.lineno}: 'import {alias.name}' binds the shared "
                             f"name '{top}', which the FMU renames: write 'from {parent} import {last}' "
                             f"or 'import {alias.name} as {last}'")
        else:
            names.append(ast.alias(name=mapping[top] + (f".{rest}" if rest else ""), asname=alias.asname or top))
    return ast.Import(names=names)


def _line_starts(data):
    starts = [0]
    for i, b in enumerate(data):
        if b == 0x0A:
            starts.append(i + 1)
    return starts


def _parse(text, filename):
    try:
        return ast.parse(text, filename=filename)
    except SyntaxError as exc:
        raise BuildError(f"{filename}: line {exc.lineno}: {exc.msg}") from None


def rewrite_imports(text, mapping, filename="<bundled>"):
    """``text`` with the top-level package names of ``mapping`` renamed in its imports.

    Parameters
    ----------
    text : str
        Python source of a bundled file.
    mapping : dict
        Shared top-level name -> private name.
    filename : str
        Named in errors.

    Returns
    -------
    str
        The source with each ``import X...`` / ``from X... import`` of a mapped ``X``
        renamed (``import X`` becomes ``import P_X as X``); relative imports and every
        other byte are unchanged.

    Raises
    ------
    BuildError
        A syntax error, an ``import X.sub`` without ``as`` (it binds the shared name), or
        a rewrite that does not give exactly the renamed syntax tree.
    """
    tree = _parse(text, filename)
    edits = []
    for node in ast.walk(tree):
        new = _renamed(node, mapping, filename)
        if new is not None:
            edits.append((node, new))
    if not edits:
        return text
    data = text.encode("utf-8")  # ast offsets are UTF-8 byte offsets
    starts = _line_starts(data)
    for node, new in sorted(edits, key=lambda e: (e[0].lineno, e[0].col_offset), reverse=True):
        a = starts[node.lineno - 1] + node.col_offset
        b = starts[node.end_lineno - 1] + node.end_col_offset
        data = data[:a] + ast.unparse(new).encode("utf-8") + data[b:]
    out = data.decode("utf-8")
    _check(tree, edits, out, mapping, filename)
    return out


class _Replace(ast.NodeTransformer):
    def __init__(self, edits):
        self.new = {id(old): new for old, new in edits}

    def generic_visit(self, node):
        return self.new.get(id(node)) or super().generic_visit(node)


def _check(tree, edits, out, mapping, filename):
    """Raise :class:`BuildError` unless ``out`` parses to ``tree`` with exactly ``edits`` applied."""
    expected = ast.dump(_Replace(edits).visit(tree))
    got = _parse(out, filename)
    left = [n.lineno for n in ast.walk(got) if (isinstance(n, ast.Import) and any(
        a.name.split(".")[0] in mapping for a in n.names)) or (isinstance(n, ast.ImportFrom) and not n.level
        and (n.module or "").split(".")[0] in mapping)]
    if ast.dump(got) != expected or left:
        raise BuildError(f"{filename}: the import rewrite for the FMU's private names did not give the "
                         f"expected code (lines {left or 'changed'})")
