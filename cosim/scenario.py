"""Scenario files: TOML documents that wire FMUs into an experiment.

A scenario is read with :func:`load_scenario` and checked completely (keys, types,
variables against each FMU's modelDescription, step ratios, events) before any FMU is
instantiated. Every problem is a :class:`~cosim.errors.ScenarioError` that names the file,
the key and what was expected.

Format (all tables except ``experiment`` and ``components`` optional)::

    [experiment]
    name = "auv_hover"            # default: file stem
    description = "..."
    start = 0.0                   # s
    stop = 70.0                   # s, > start
    base_step = 0.01              # s, > 0; (stop - start) an integer multiple of it
    coupling = "gauss-seidel"     # or "jacobi"
    order = ["controller", "plant"]   # Gauss-Seidel order; default: declaration order

    [components.plant]
    fmu = "AuvPlant"              # a class in build/fmus/, or a path to a .fmu file
    step = 0.01                   # communication step, integer multiple of base_step
    parameters = { omega_o = 1.5, "d_hang" = [0.08, 0.08, 0.0] }   # vectors expand to d_hang[1..3]
    inputs = { leso_on = false }  # start values of unconnected inputs

    [[connections]]
    from = "plant.xi"             # an output (vector names connect element by element)
    to = "controller.xi"          # an input

    [[events]]
    at = 30.0                     # s; applied at the first communication point >= at
    set = { "controller.leso_on" = true }

    [recording]
    signals = ["plant.xi_true", "controller.tau"]   # outputs; vectors expand
    decimation = 1                # record every n-th base step

    [[metrics]]                   # see cosim.metrics for the kinds and their keys
    name = "error_leso_off"
    kind = "max_abs"
    signals = ["plant.xi_true[1]", "plant.xi_true[2]"]
    window = [20.0, 30.0]

    [[figures]]                   # see cosim.plots
    name = "attitude"
    ...
"""
from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from . import metrics as _metrics
from .errors import ScenarioError

COUPLINGS = ("gauss-seidel", "jacobi")

_TOP_KEYS = {"experiment", "components", "connections", "events", "recording", "metrics", "figures"}
_EXPERIMENT_KEYS = {"name", "description", "start", "stop", "base_step", "coupling", "order"}
_COMPONENT_KEYS = {"fmu", "step", "parameters", "inputs"}
_CONNECTION_KEYS = {"from", "to"}
_EVENT_KEYS = {"at", "set"}
_RECORDING_KEYS = {"signals", "decimation"}
_FIGURE_KEYS = {"name", "title", "panels", "marks", "xlabel", "kind"}
_PANEL_KEYS = {"signals", "ylabel", "labels", "title", "x", "scale"}
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: a name that becomes a file or folder name: no separators, no leading dot, no NUL
_PATH_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}$")
#: largest scenario or sweep file read (a TOML file of a few kB; refuses /dev/zero and the like)
MAX_INPUT_BYTES = 1 << 20
_INDEX_RE = re.compile(r"^(.*)\[(\d+)\]$")


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU, as its modelDescription declares it."""

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    unit: str | None
    start: object


@dataclass(frozen=True)
class Component:
    """A component: one instance of an FMU with its step, parameters and input starts."""

    name: str
    fmu_path: Path
    guid: str
    model_identifier: str
    step: float
    ratio: int
    parameters: dict
    inputs: dict
    variables: dict = field(repr=False)

    def variable(self, name):
        return self.variables[name]


@dataclass(frozen=True)
class Connection:
    """``source.output`` drives ``destination.input``."""

    src: str
    src_var: str
    dst: str
    dst_var: str


@dataclass(frozen=True)
class Event:
    """At base step ``step`` (time ``time``) set ``component.variable`` to ``value``."""

    time: float
    step: int
    component: str
    variable: str
    value: object


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; build it with :func:`load_scenario`."""

    path: Path
    name: str
    description: str
    start: float
    stop: float
    base_step: float
    n_steps: int
    coupling: str
    components: tuple
    connections: tuple
    events: tuple
    record: tuple
    decimation: int
    metrics: tuple
    figures: tuple
    source: dict = field(repr=False, default_factory=dict)

    def component(self, name):
        return next(c for c in self.components if c.name == name)

    def time_at(self, step):
        """Time of base step ``step``: ``start + step * base_step`` (never accumulated)."""
        return self.start + step * self.base_step


def read_input_file(path, chk, what="scenario"):
    """The bytes of a scenario or sweep file: a regular file of at most
    :data:`MAX_INPUT_BYTES`, else a :class:`ScenarioError` naming it."""
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        chk.fail("", f"cannot read the {what} file ({getattr(exc, 'strerror', None) or exc})")
    if not stat.S_ISREG(st.st_mode):
        chk.fail("", f"expected a {what} file, this is not a regular file")
    if st.st_size > MAX_INPUT_BYTES:
        chk.fail("", f"expected a {what} file of at most {MAX_INPUT_BYTES} bytes, this one has {st.st_size}")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        chk.fail("", f"cannot read the {what} file ({exc.strerror})")
    if len(raw) > MAX_INPUT_BYTES:
        chk.fail("", f"expected a {what} file of at most {MAX_INPUT_BYTES} bytes")
    return raw


class _Checker:
    """Small helpers that raise ScenarioError naming the file and key."""

    def __init__(self, path):
        self.path = path

    def fail(self, key, expected):
        raise ScenarioError(self.path, key, expected)

    def table(self, value, key):
        if not isinstance(value, dict):
            self.fail(key, f"expected a table, got {type(value).__name__}")
        return value

    def keys(self, table, allowed, key, required=()):
        for k in table:
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                self.fail(where, f"unknown key (expected one of: {', '.join(sorted(allowed))})")
        for k in required:
            if k not in table:
                self.fail(f"{key}.{k}" if key else k, "missing required key")

    def number(self, value, key, *, positive=False, nonnegative=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected a number, got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            self.fail(key, f"expected a finite number, got {value!r}")
        if positive and value <= 0:
            self.fail(key, f"expected a positive number, got {value!r}")
        if nonnegative and value < 0:
            self.fail(key, f"expected a non-negative number, got {value!r}")
        return value

    def string(self, value, key):
        if not isinstance(value, str):
            self.fail(key, f"expected a string, got {type(value).__name__} {value!r}")
        return value

    def integer(self, value, key, *, minimum=None):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"expected an integer, got {type(value).__name__} {value!r}")
        if minimum is not None and value < minimum:
            self.fail(key, f"expected an integer >= {minimum}, got {value}")
        return value

    def path_name(self, value, key):
        """A string that the run turns into a file or folder name inside its output folder:
        letters, digits, ``_ . + -``, not starting with a dot, at most 100 characters."""
        self.string(value, key)
        if not _PATH_NAME_RE.match(value) or ".." in value:
            self.fail(key, f"expected a file name of letters, digits and '_.+-' (not starting "
                           f"with '.', at most 100 characters), got {value!r}")
        return value

    def string_list(self, value, key):
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.fail(key, "expected a list of strings")
        return value


def _ratio(step, base, chk, key):
    r = step / base
    n = round(r)
    if n < 1 or abs(r - n) > 1e-9 * max(1.0, r):
        chk.fail(key, f"expected an integer multiple of the base step {base:g} s, got {step:g} s")
    return n


def _read_variables(fmu_path, chk, key):
    from fmpy import read_model_description

    try:
        md = read_model_description(str(fmu_path), validate=False)
    except Exception as exc:  # fmpy raises various errors for bad archives
        chk.fail(key, f"expected a readable FMI 2.0 FMU at {fmu_path}: {exc}".splitlines()[0])
    if md.coSimulation is None:
        chk.fail(key, f"expected a co-simulation FMU, {fmu_path} has no CoSimulation element")
    variables = {
        v.name: Variable(
            v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.start
        )
        for v in md.modelVariables
    }
    return md, variables


def _expand(name, variables):
    """``xi`` -> ``[xi[1], xi[2], ...]`` when ``xi`` is a vector; ``xi[2]`` -> itself."""
    if name in variables:
        return [name]
    elems = []
    i = 1
    while f"{name}[{i}]" in variables:
        elems.append(f"{name}[{i}]")
        i += 1
    return elems


def _typed(value, var, chk, key):
    if var.type == "Real":
        return chk.number(value, key)
    if var.type == "Integer":
        return chk.integer(value, key)
    if var.type == "Boolean":
        if not isinstance(value, bool):
            chk.fail(key, f"expected true or false for Boolean variable {var.name}, got {value!r}")
        return value
    return chk.string(value, key)


def _assign(values, comp_name, variables, chk, key, causalities):
    """Expand and type-check a ``{name: value}`` table against the FMU's variables."""
    out = {}
    for name, value in values.items():
        k = f"{key}.{name}"
        elems = _expand(name, variables)
        if not elems:
            chk.fail(k, f"unknown variable '{name}' of component '{comp_name}'")
        vals = value if isinstance(value, list) else [value]
        if len(elems) > 1 or isinstance(value, list):
            if len(vals) != len(elems):
                chk.fail(k, f"expected a list of {len(elems)} values for vector '{name}', got {len(vals)}")
        for e, v in zip(elems, vals):
            var = variables[e]
            if var.causality not in causalities:
                chk.fail(k, f"expected a variable with causality {' or '.join(causalities)}, "
                            f"'{e}' is {var.causality}")
            out[e] = _typed(v, var, chk, k)
    return out


def _split_ref(ref, comps, chk, key):
    if not isinstance(ref, str) or "." not in ref:
        chk.fail(key, f"expected 'component.variable', got {ref!r}")
    comp, var = ref.split(".", 1)
    if comp not in comps:
        chk.fail(key, f"unknown component '{comp}' (expected one of: {', '.join(comps)})")
    elems = _expand(var, comps[comp][1])
    if not elems:
        chk.fail(key, f"unknown variable '{var}' of component '{comp}'")
    return comp, elems


def resolve_fmu(spec, scenario_path, fmu_dir):
    """The path of the FMU named by a component's ``fmu`` value."""
    if spec.endswith(".fmu"):
        p = Path(spec)
        return p if p.is_absolute() else (Path(scenario_path).parent / p)
    return Path(fmu_dir) / f"{spec}.fmu"


def load_scenario(path, *, fmu_dir=None):
    """Read, check and return a :class:`Scenario`.

    Parameters
    ----------
    path : str or Path
        The TOML scenario file.
    fmu_dir : str or Path, optional
        Where FMUs named by class are found (default ``build/fmus``).

    Raises
    ------
    ScenarioError
        On the first problem, naming the file and the key.
    """
    from .build import default_fmu_dir

    path = Path(path)
    chk = _Checker(path)
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    raw = read_input_file(path, chk)
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        chk.fail("", f"malformed TOML: {exc}")
    chk.keys(doc, _TOP_KEYS, "", required=("experiment", "components"))

    exp = chk.table(doc["experiment"], "experiment")
    chk.keys(exp, _EXPERIMENT_KEYS, "experiment", required=("stop", "base_step"))
    name = chk.string(exp.get("name", path.stem), "experiment.name")
    description = chk.string(exp.get("description", ""), "experiment.description")
    start = chk.number(exp.get("start", 0.0), "experiment.start", nonnegative=True)
    stop = chk.number(exp["stop"], "experiment.stop", nonnegative=True)
    if stop <= start:
        chk.fail("experiment.stop", f"expected a stop time greater than start ({start:g} s), got {stop:g}")
    base = chk.number(exp["base_step"], "experiment.base_step", positive=True)
    n_steps = _ratio(stop - start, base, chk, "experiment.stop")
    coupling = chk.string(exp.get("coupling", "gauss-seidel"), "experiment.coupling")
    if coupling not in COUPLINGS:
        chk.fail("experiment.coupling", f"expected one of {', '.join(COUPLINGS)}, got {coupling!r}")

    comps_raw = chk.table(doc["components"], "components")
    if not comps_raw:
        chk.fail("components", "expected at least one component")
    comps = {}
    for cname, craw in comps_raw.items():
        key = f"components.{cname}"
        if not _NAME_RE.match(cname):
            chk.fail(key, "expected a component name of letters, digits and '_'")
        chk.table(craw, key)
        chk.keys(craw, _COMPONENT_KEYS, key, required=("fmu",))
        fmu_spec = chk.string(craw["fmu"], f"{key}.fmu")
        fmu_path = resolve_fmu(fmu_spec, path, fmu_dir)
        if not fmu_path.is_file():
            chk.fail(f"{key}.fmu", f"FMU '{fmu_spec}' not found (looked for {fmu_path})")
        md, variables = _read_variables(fmu_path, chk, f"{key}.fmu")
        step = chk.number(craw.get("step", base), f"{key}.step", positive=True)
        comps[cname] = (craw, variables, md, fmu_path, step, _ratio(step, base, chk, f"{key}.step"))

    components = []
    for cname, (craw, variables, md, fmu_path, step, ratio) in comps.items():
        key = f"components.{cname}"
        params = _assign(chk.table(craw.get("parameters", {}), f"{key}.parameters"), cname,
                         variables, chk, f"{key}.parameters", ("parameter",))
        inputs = _assign(chk.table(craw.get("inputs", {}), f"{key}.inputs"), cname,
                         variables, chk, f"{key}.inputs", ("input",))
        components.append(Component(cname, fmu_path, md.guid, md.coSimulation.modelIdentifier,
                                    step, ratio, params, inputs, variables))

    order = exp.get("order")
    if order is not None:
        chk.string_list(order, "experiment.order")
        if sorted(order) != sorted(comps):
            chk.fail("experiment.order", f"expected each component exactly once: {', '.join(comps)}")
        components.sort(key=lambda c: order.index(c.name))

    connections = []
    driven = {}
    conns_raw = doc.get("connections", [])
    if not isinstance(conns_raw, list):
        chk.fail("connections", "expected an array of tables [[connections]]")
    for i, c in enumerate(conns_raw):
        key = f"connections[{i}]"
        chk.table(c, key)
        chk.keys(c, _CONNECTION_KEYS, key, required=("from", "to"))
        src, src_elems = _split_ref(c["from"], comps, chk, f"{key}.from")
        dst, dst_elems = _split_ref(c["to"], comps, chk, f"{key}.to")
        if len(src_elems) != len(dst_elems):
            chk.fail(key, f"expected equal lengths, '{c['from']}' has {len(src_elems)} elements "
                          f"and '{c['to']}' has {len(dst_elems)}")
        for s, d in zip(src_elems, dst_elems):
            sv, dv = comps[src][1][s], comps[dst][1][d]
            if sv.causality != "output":
                chk.fail(f"{key}.from", f"expected an output, '{src}.{s}' is {sv.causality}")
            if dv.causality != "input":
                chk.fail(f"{key}.to", f"expected an input, '{dst}.{d}' is {dv.causality}")
            if sv.type != "Real" or dv.type != "Real":
                chk.fail(key, f"expected Real-to-Real connections, got {sv.type} -> {dv.type}")
            if (dst, d) in driven:
                chk.fail(f"{key}.to", f"input '{dst}.{d}' is already driven by {driven[(dst, d)]}")
            driven[(dst, d)] = f"{src}.{s}"
            connections.append(Connection(src, s, dst, d))

    for comp in components:
        for v in comp.variables.values():
            if v.causality == "input" and (comp.name, v.name) not in driven \
                    and v.name not in comp.inputs and v.start is None:
                chk.fail(f"components.{comp.name}.inputs",
                         f"input '{v.name}' is unconnected and has no start value")

    events = []
    ev_raw = doc.get("events", [])
    if not isinstance(ev_raw, list):
        chk.fail("events", "expected an array of tables [[events]]")
    for i, e in enumerate(ev_raw):
        key = f"events[{i}]"
        chk.table(e, key)
        chk.keys(e, _EVENT_KEYS, key, required=("at", "set"))
        at = chk.number(e["at"], f"{key}.at", nonnegative=True)
        if not start <= at <= stop:
            chk.fail(f"{key}.at", f"expected a time within [{start:g}, {stop:g}] s, got {at:g}")
        step_index = math.ceil((at - start) / base - 1e-9)
        for ref, value in chk.table(e["set"], f"{key}.set").items():
            k = f"{key}.set.{ref}"
            comp, elems = _split_ref(ref, comps, chk, k)
            variables = comps[comp][1]
            vals = value if isinstance(value, list) else [value]
            if len(vals) != len(elems):
                chk.fail(k, f"expected {len(elems)} values, got {len(vals)}")
            for el, v in zip(elems, vals):
                var = variables[el]
                if (comp, el) in driven:
                    chk.fail(k, f"expected an unconnected input or a tunable parameter, '{el}' is connected")
                if not (var.causality == "input" or
                        (var.causality == "parameter" and var.variability == "tunable")):
                    chk.fail(k, f"expected an input or a tunable parameter, '{el}' is "
                                f"{var.causality} ({var.variability})")
                events.append(Event(at, step_index, comp, el, _typed(v, var, chk, k)))
    events.sort(key=lambda ev: ev.step)

    rec = chk.table(doc.get("recording", {}), "recording")
    chk.keys(rec, _RECORDING_KEYS, "recording")
    record = []
    for i, ref in enumerate(chk.string_list(rec.get("signals", []), "recording.signals")):
        comp, elems = _split_ref(ref, comps, chk, f"recording.signals[{i}]")
        for el in elems:
            var = comps[comp][1][el]
            if var.causality != "output" or var.type != "Real":
                chk.fail(f"recording.signals[{i}]", f"expected a Real output, '{comp}.{el}' is "
                                                    f"{var.type} {var.causality}")
            if (comp, el) not in record:
                record.append((comp, el))
    decimation = chk.integer(rec.get("decimation", 1), "recording.decimation", minimum=1)
    recorded_names = {f"{c}.{v}" for c, v in record}

    metric_specs = []
    m_raw = doc.get("metrics", [])
    if not isinstance(m_raw, list):
        chk.fail("metrics", "expected an array of tables [[metrics]]")
    for i, m in enumerate(m_raw):
        key = f"metrics[{i}]"
        chk.table(m, key)
        metric_specs.append(_metrics.check_spec(m, key, recorded_names, chk))
    names = [m["name"] for m in metric_specs]
    if len(set(names)) != len(names):
        chk.fail("metrics", "expected unique metric names")

    figures = []
    f_raw = doc.get("figures", [])
    if not isinstance(f_raw, list):
        chk.fail("figures", "expected an array of tables [[figures]]")
    for i, f in enumerate(f_raw):
        key = f"figures[{i}]"
        chk.table(f, key)
        chk.keys(f, _FIGURE_KEYS, key, required=("name", "panels"))
        chk.string(f["name"], f"{key}.name")
        if not isinstance(f["panels"], list) or not f["panels"]:
            chk.fail(f"{key}.panels", "expected a non-empty array of panel tables")
        for j, p in enumerate(f["panels"]):
            pk = f"{key}.panels[{j}]"
            chk.table(p, pk)
            chk.keys(p, _PANEL_KEYS, pk, required=("signals",))
            for s in chk.string_list(p["signals"], f"{pk}.signals"):
                if s not in recorded_names and not any(
                    n.startswith(s + "[") for n in recorded_names
                ):
                    chk.fail(f"{pk}.signals", f"expected a recorded signal, '{s}' is not recorded")
        if "marks" in f:
            for t in f["marks"] if isinstance(f["marks"], list) else [None]:
                chk.number(t, f"{key}.marks")
        figures.append(f)

    return Scenario(path, name, description, start, stop, base, n_steps, coupling,
                    tuple(components), tuple(connections), tuple(events), tuple(record),
                    decimation, tuple(metric_specs), tuple(figures), doc)


def with_values(scenario, values, *, source=None, key="parameters"):
    """A copy of ``scenario`` with parameters or input starts changed.

    Parameters
    ----------
    values : dict
        ``{"component.variable": value}``; a vector name with a list sets every element,
        a vector name with a number sets every element to it.
    source : path, optional
        The file named in errors (default: the scenario file).

    Raises
    ------
    ScenarioError
        Unknown component or variable, wrong type, or not a parameter/input.
    """
    import dataclasses

    chk = _Checker(source or scenario.path)
    comps = {c.name: (None, c.variables) for c in scenario.components}
    new = {c.name: (dict(c.parameters), dict(c.inputs)) for c in scenario.components}
    for ref, value in values.items():
        k = f"{key}.{ref}"
        comp, elems = _split_ref(ref, comps, chk, k)
        vals = value if isinstance(value, list) else [value] * len(elems)
        if len(vals) != len(elems):
            chk.fail(k, f"expected {len(elems)} values, got {len(vals)}")
        for el, v in zip(elems, vals):
            var = comps[comp][1][el]
            if var.causality == "parameter":
                new[comp][0][el] = _typed(v, var, chk, k)
            elif var.causality == "input":
                new[comp][1][el] = _typed(v, var, chk, k)
            else:
                chk.fail(k, f"expected a parameter or an input, '{comp}.{el}' is {var.causality}")
    comps_new = tuple(dataclasses.replace(c, parameters=new[c.name][0], inputs=new[c.name][1])
                      for c in scenario.components)
    return dataclasses.replace(scenario, components=comps_new)
