"""The dependency direction of DESIGN.md, with the slave kit in it.

* the pure code (``controllers_fmu`` and ``plants_fmu`` outside ``slaves/`` and
  ``slavekit/``) imports neither pythonfmu nor fmpy, and neither package's pure code
  imports the other package;
* the slave kit (``controllers_fmu/slavekit/``) imports pythonfmu and itself only;
* a plant slave takes from ``controllers_fmu`` only the kit; a controller slave nothing
  from ``plants_fmu``.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
PACKAGES = ("controllers_fmu", "plants_fmu")


def imported(path):
    """The absolute module names a file imports (relative imports resolved in its package)."""
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            out.add(f"{base}.{node.module}" if node.level and node.module else base if node.level
                    else node.module)
    return out


def files(package, part=None):
    for f in sorted((ROOT / package).rglob("*.py")):
        rel = f.relative_to(ROOT / package).parts
        if part is None and rel[0] not in ("slaves", "slavekit") or part is not None and rel[0] == part:
            yield f


def tops(names):
    return {n.split(".")[0] for n in names}


@pytest.mark.parametrize("package", PACKAGES)
def test_pure_code_imports_no_fmi_library_and_not_the_other_package(package):
    other = next(p for p in PACKAGES if p != package)
    for f in files(package):
        assert not tops(imported(f)) & {"pythonfmu", "fmpy", other}, f


def test_the_kit_imports_pythonfmu_and_itself_only():
    names = set().union(*(imported(f) for f in files("controllers_fmu", "slavekit")))
    project = {n for n in names if tops([n]) & {*PACKAGES, "cosim"}}
    assert project and all(n.startswith("controllers_fmu.slavekit") for n in project)
    assert "pythonfmu" in tops(names)


@pytest.mark.parametrize("package", PACKAGES)
def test_slaves_take_only_the_kit_from_the_other_package(package):
    other = next(p for p in PACKAGES if p != package)
    for f in files(package, "slaves"):
        names = imported(f)
        assert "cosim" not in tops(names), f
        foreign = {n for n in names if tops([n]) == {other}}
        assert foreign <= ({"controllers_fmu.slavekit"} if other == "controllers_fmu" else set()), f


def cosim_import_graph():
    """``{module: modules of cosim it imports}`` for every module of ``cosim`` (its own
    export layers and guard bundled into FMUs included), from every import statement, also
    those inside functions: a cycle through a deferred import is a cycle all the same."""
    mods = {}
    for f in sorted((ROOT / "cosim").rglob("*.py")):
        parts = f.relative_to(ROOT).with_suffix("").parts
        mods[".".join(parts[:-1]) if parts[-1] == "__init__" else ".".join(parts)] = f
    graph = {}
    for name, f in mods.items():
        package = name if f.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module
                if node.level:
                    base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                    base = f"{base}.{node.module}" if node.module else base
                targets.update(f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names)
        resolved = set()
        for t in targets:
            while t and t not in mods:
                t = t.rpartition(".")[0]
            if t and t not in (name, "cosim"):
                resolved.add(t)
        graph[name] = resolved
    return graph


def import_cycles(graph):
    """The strongly connected groups of more than one module (Tarjan): each holds a cycle."""
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while not group or group[-1] != v:
                group.append(stack.pop())
                on_stack.discard(group[-1])
            if len(group) > 1:
                groups.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return groups


def test_cosim_has_no_import_cycle():
    graph = cosim_import_graph()
    assert "cosim.engine.run" in graph and "cosim.engine.scenario" in graph["cosim.engine.run"]
    assert import_cycles(graph) == []


def test_the_cycle_check_sees_a_cycle():
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


#: exception classes that stay in their module: private control flow that never leaves it
PRIVATE_EXCEPTIONS = {"cosim.sweep.sweeps._LostScheduler", "cosim.sweep.sweeps._NoWorkers"}


def test_every_cosim_exception_class_is_in_cosim_errors():
    """The packages bundled into FMUs (``fmi2_export``, ``fmi3_export``) keep their own."""
    import importlib

    elsewhere = []
    for name in cosim_import_graph():
        if name in ("cosim.errors", "cosim.__main__") or "_export" in name:
            continue
        module = importlib.import_module(name)
        for attr, value in vars(module).items():
            if isinstance(value, type) and issubclass(value, BaseException) and value.__module__ == name \
                    and f"{name}.{attr}" not in PRIVATE_EXCEPTIONS:
                elsewhere.append(f"{name}.{attr}")
    assert elsewhere == []
