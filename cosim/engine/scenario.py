"""Scenario files: TOML documents that wire FMUs into an experiment.

A scenario is read with :func:`load_scenario` and checked completely (keys, types,
variables against each FMU's modelDescription, units of connected variables, step ratios,
events, metric and figure specs) before any FMU is instantiated. Every problem is a
:class:`~cosim.errors.ScenarioError` that names the file, the key and what was expected,
on one line.

Format (all tables except ``experiment`` and ``components`` optional)::

    [experiment]
    name = "auv_hover"            # default: file stem; becomes a folder name (letters,
                                  # digits and '_.+-', not starting with '.')
    description = "..."
    start = 0.0                   # s
    stop = 70.0                   # s, > start
    base_step = 0.01              # s, > 0; (stop - start) an integer multiple of it
    coupling = "gauss-seidel"     # or "jacobi"
    order = ["controller", "plant"]   # Gauss-Seidel order; default: declaration order

    [components.plant]
    fmu = "AuvPlant"              # a class in build/fmus/, or a path to an FMI 2.0 or 3.0
                                  # co-simulation .fmu file (relative to this file; its
                                  # edition is read from the file)
    fmi = "2.0"                   # or "3.0": the class's FMI 3.0 edition (build/fmus/fmi3/);
                                  # for a path optional, and then the file's edition
    step = 0.01                   # communication step, integer multiple of base_step
                                  # that divides the run length (stop - start)
    parameters = { omega_o = 1.5, "d_hang" = [0.08, 0.08, 0.0] }   # vectors expand to d_hang[1..3]
    inputs = { leso_on = false }  # start values of unconnected inputs (a connected input
                                  # takes its value from the connection)

    [[connections]]
    from = "plant.xi"             # a Real output (vector names connect element by element)
    to = "controller.xi"          # a Real input, driven by one connection only
    scale = 1.0                   # optional unit conversion, the input receives
    offset = 0.0                  # scale * output + offset (scale finite and nonzero,
                                  # offset finite). Without one, two ends that both declare
                                  # a unit must declare units of one FMI BaseUnit ("N.m"
                                  # and "N*m" connect; "deg" to "rad" is refused with the
                                  # scale to declare: cosim.units); "1" is a unit

    [[events]]
    at = 30.0                     # s, within [start, stop]; applied at the first
    set = { "controller.leso_on" = true }   # base step >= at; one value per variable and step

    [recording]
    signals = ["plant.xi_true", "controller.tau"]   # outputs; vectors expand
    decimation = 1                # record every n-th base step (and the last)

    [[metrics]]                   # see cosim.outputs.metrics for the kinds and their keys
    name = "error_leso_off"       # unique; a file name (a sweep plots <name>.png)
    kind = "max_abs"
    signals = ["plant.xi_true[1]", "plant.xi_true[2]"]
    window = [20.0, 30.0]         # within [start, stop], holding a recorded sample

    [[figures]]                   # see cosim.outputs.plots.check_figure for every key
    name = "attitude"             # unique; the file name attitude.png
    ...

    [[checks]]                    # see cosim.outputs.checks for the kinds, their keys and formulas
    metric = "error_leso_on"      # a bound on a metric above ...
    max = 0.002
    [[checks]]
    signals = ["controller.tau"]  # ... on signals in a window ...
    window = [0.0, 70.0]
    min = -1.0
    max = 1.0
    [[checks]]
    signals = ["plant.xi_true[1]"]   # ... or "settles within 3 s to +-5 %"
    reference = 0.0
    since = 30.0
    settles_within = 3.0
    tolerance = 0.005             # or percent = 5.0 (of |reference|)

Integer values (parameters, inputs, events) must lie in the FMI Integer range
``[-2**31, 2**31 - 1]``; those of FMI 3.0's Int8 to UInt64 in their type's range, a UInt64
above ``2**63 - 1`` (which TOML cannot hold as an integer) written as a string of decimal
digits (``"18446744073709551615"``); a Float32 value within Float32's range; a Binary value
as hex text (``"c0ffee"``, two digits a byte; signals.csv writes it so too).

An FMI 3.0 variable the master cannot exchange (a Clock, a Binary array, an array whose
size is a structural parameter without a start value) refuses its FMU only where the
scenario uses it, naming it; an array sized by a structural parameter has the size of its
start value, or of the positive integer the component's ``parameters`` give it (set in
Configuration Mode). An FMU with Scheduled Execution only is refused naming its Clocks.
No key or string may hold control characters (line breaks and
tabs are allowed in the free texts ``description``, ``title``, ``xlabel``, ``ylabel`` and
``labels``). The file is UTF-8 text (a byte-order mark is allowed) of at most 1 MiB, its
tables and arrays nested at most 100 deep (:func:`parse_toml`, which reads sweep files too).
"""
from __future__ import annotations

import math
import os
import re
import shlex
import stat
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from ..outputs import checks as _checks
from ..outputs import metrics as _metrics
from . import modeldesc
from ..errors import ScenarioError

COUPLINGS = ("gauss-seidel", "jacobi")
#: output types that can be recorded (a column of signals.csv; a String's is its text, a
#: Binary's its hex)
RECORDABLE_TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String", "Float32", "Int8", "UInt8", "Int16",
                    "UInt16", "UInt32", "Int64", "UInt64", "Binary")
#: the range of each FMI 3.0 integer type besides Int32 (the master's Integer)
INTEGER_RANGES = {"Int8": (-(2 ** 7), 2 ** 7 - 1), "UInt8": (0, 2 ** 8 - 1), "Int16": (-(2 ** 15), 2 ** 15 - 1),
                  "UInt16": (0, 2 ** 16 - 1), "UInt32": (0, 2 ** 32 - 1), "Int64": (-(2 ** 63), 2 ** 63 - 1),
                  "UInt64": (0, 2 ** 64 - 1)}
#: the largest finite Float32
FLOAT32_MAX = 3.4028234663852886e38
#: the range of an FMI 2.0 Integer (``fmi2Integer`` is a 32-bit signed int)
FMI_INTEGER_MIN, FMI_INTEGER_MAX = -(2 ** 31), 2 ** 31 - 1

_TOP_KEYS = {"experiment", "components", "connections", "events", "recording", "metrics", "figures",
             "checks"}
_EXPERIMENT_KEYS = {"name", "description", "start", "stop", "base_step", "coupling", "order"}
_COMPONENT_KEYS = {"fmu", "step", "parameters", "inputs", "fmi"}

#: the FMU editions a component picks with ``fmi`` (default FMI 2.0); a class name of
#: FMI 3.0 is looked up in the FMU folder's ``fmi3/`` (cosim/fmubuild/build.py, FMI3_FOLDER)
_EDITIONS = ("2.0", "3.0")
_CONNECTION_KEYS = {"from", "to", "scale", "offset"}
_EVENT_KEYS = {"at", "set"}
_RECORDING_KEYS = {"signals", "decimation"}
#: every name pattern is used with ``fullmatch`` (``$`` would let a trailing newline pass)
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: a name that becomes a file or folder name: no separators, no leading dot, no NUL
_PATH_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}")
#: C0 and C1 control characters (NUL, line breaks, escape sequences, ...)
_CONTROL_RE = re.compile(r"[\x00-\x1f\x7f-\x9f]")
#: keys whose strings are free text, where line breaks and tabs are allowed
_FREE_TEXT_KEYS = {"description", "title", "xlabel", "ylabel", "labels"}
#: largest scenario or sweep file read (a TOML file of a few kB; refuses /dev/zero and the like)
MAX_INPUT_BYTES = 1 << 20
#: the deepest nesting of tables and arrays a scenario or sweep file may have (a scenario
#: needs 4: components.plant.parameters.d_hang); deeper is refused as malformed
MAX_TOML_DEPTH = 100
_BOM = b"\xef\xbb\xbf"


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
    items: tuple = ()  # an Enumeration's ``(value, name)`` items, from its declared type
    element: tuple = ()  # an FMI 3.0 array's element ``name[i]``: (0-based index, array size)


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
    fmi: str = "2.0"  # the FMI version of its FMU: "2.0" or "3.0" (cosim/engine/fmi3.py)

    def variable(self, name):
        return self.variables[name]


@dataclass(frozen=True)
class Connection:
    """``source.output`` drives ``destination.input``.

    The input receives ``scale * output + offset``: a unit conversion the scenario declares
    (by default 1 and 0, the output unchanged).
    """

    src: str
    src_var: str
    dst: str
    dst_var: str
    scale: float = 1.0
    offset: float = 0.0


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
    checks: tuple = ()  # the [[checks]] specs (cosim.outputs.checks.check_spec)
    #: the values set over the file's (``--set``, ``set=``, a sweep point):
    #: ``{"component.variable": value}`` as given; ``run.json`` records them
    overrides: dict = field(default_factory=dict)

    def component(self, name):
        return next(c for c in self.components if c.name == name)

    def time_at(self, step):
        """Time of base step ``step``: ``start + step * base_step`` (never accumulated)."""
        return self.start + step * self.base_step


def read_input_file(path, chk, what="scenario"):
    """The bytes of a scenario or sweep file: a regular file of at most
    :data:`MAX_INPUT_BYTES`, else a :class:`ScenarioError` naming it. A UTF-8 byte-order
    mark (which some editors write) is stripped."""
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
    return raw[len(_BOM):] if raw.startswith(_BOM) else raw


def _depth(doc):
    """How deeply tables and arrays nest in ``doc`` (iteratively: no recursion limit)."""
    deepest = 0
    stack = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > deepest:
            deepest = depth
            if deepest > MAX_TOML_DEPTH:
                break
        children = value.values() if isinstance(value, dict) else value
        stack.extend((v, depth + 1) for v in children if isinstance(v, (dict, list)))
    return deepest


def parse_toml(raw, chk):
    """The TOML document in the bytes ``raw`` of a scenario or sweep file (as
    :func:`read_input_file` returns them): UTF-8 (a byte-order mark allowed), well formed,
    tables and arrays nested at most :data:`MAX_TOML_DEPTH` deep. Else a
    :class:`ScenarioError` ``malformed TOML: ...`` (one line) naming ``chk``'s file."""
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))
    except RecursionError:
        chk.fail("", "malformed TOML: nested too deeply")
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, ValueError) as exc:
        # ValueError: an integer of more than 4300 digits
        chk.fail("", f"malformed TOML: {exc}".splitlines()[0])
    if _depth(doc) > MAX_TOML_DEPTH:
        chk.fail("", "malformed TOML: nested too deeply")
    return doc


def _show_int(value):
    """An integer for a message: its digits, or its size when it has very many."""
    return str(value) if value.bit_length() <= 256 else f"an integer of {value.bit_length()} bits"


def _is_path_name(value):
    return bool(_PATH_NAME_RE.fullmatch(value)) and ".." not in value


class InputChecker:
    """The validation of an input file's values (scenario, sweep, metrics, checks, figures):
    each method checks one value and returns it (converted where it says), or raises a
    :class:`~cosim.errors.ScenarioError` naming the file, the key and what was expected.

    Parameters
    ----------
    path : path
        The file the checked values come from (named in every error).
    """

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

    def tables(self, doc, name, allowed=None, required=()):
        """The ``[[name]]`` tables of ``doc`` as ``(key, table)`` pairs, ``key`` being
        ``name[i]``; each checked for its keys unless ``allowed`` is ``None``."""
        raw = doc.get(name, [])
        if not isinstance(raw, list):
            self.fail(name, f"expected an array of tables [[{name}]], got {type(raw).__name__}")
        for i, table in enumerate(raw):
            key = f"{name}[{i}]"
            self.table(table, key)
            if allowed is not None:
                self.keys(table, allowed, key, required)
            yield key, table

    def number(self, value, key, *, positive=False, nonnegative=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected a number, got {type(value).__name__} {value!r}")
        try:
            value = float(value)
        except OverflowError:
            self.fail(key, f"expected a finite number, got {_show_int(value)}")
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

    def integer(self, value, key, *, minimum=None, maximum=None):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"expected an integer, got {type(value).__name__} {value!r}")
        if minimum is not None and maximum is not None and not minimum <= value <= maximum:
            self.fail(key, f"expected an integer in [{minimum}, {maximum}], got {_show_int(value)}")
        if minimum is not None and value < minimum:
            self.fail(key, f"expected an integer >= {minimum}, got {_show_int(value)}")
        if maximum is not None and value > maximum:
            self.fail(key, f"expected an integer <= {maximum}, got {_show_int(value)}")
        return value

    def fmi_integer(self, value, key):
        """An integer for an FMI Integer variable: within ``[-2**31, 2**31 - 1]``."""
        self.integer(value, key)
        if not FMI_INTEGER_MIN <= value <= FMI_INTEGER_MAX:
            self.fail(key, f"expected an integer in the FMI Integer range [{FMI_INTEGER_MIN}, "
                           f"{FMI_INTEGER_MAX}], got {_show_int(value)}")
        return value

    def path_name(self, value, key):
        """A string that the run turns into a file or folder name inside its output folder:
        letters, digits, ``_ . + -``, not starting with a dot, at most 100 characters."""
        self.string(value, key)
        if not _is_path_name(value):
            self.fail(key, f"expected a file name of letters, digits and '_.+-' (not starting "
                           f"with '.', at most 100 characters), got {value!r}")
        return value

    def string_list(self, value, key):
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            got = (type(value).__name__ if not isinstance(value, list) else
                   f"a list holding {type(next(v for v in value if not isinstance(v, str))).__name__}")
            self.fail(key, f"expected a list of strings, got {got}")
        return value



class _Loaded(NamedTuple):
    """A component as read from its FMU, before its values are checked.

    ``refused``: the FMI 3.0 variables the master cannot exchange, ``{name: why}``;
    :func:`_split_ref` and :func:`_assign` refuse them when the scenario names them.
    """

    raw: dict
    variables: dict
    md: object
    fmu_path: Path
    step: float
    ratio: int
    fmi: str = "2.0"
    refused: dict | None = None  # {name: why} of the variables the master cannot exchange


@dataclass(frozen=True)
class _Experiment:
    """The checked ``[experiment]`` table."""

    name: str
    description: str
    start: float
    stop: float
    base: float
    n_steps: int
    coupling: str
    order: list | None


def _ratio(step, base, chk, key):
    r = step / base
    if not math.isfinite(r):
        chk.fail(key, f"expected an integer multiple of the base step {base:g} s, got {step:g} s "
                      f"(too many base steps)")
    n = round(r)
    if n < 1 or abs(r - n) > 1e-9 * max(1.0, r):
        chk.fail(key, f"expected an integer multiple of the base step {base:g} s, got {step:g} s")
    return n


def _shown(text):
    """``text`` for a key path in a message: control characters escaped."""
    return repr(text)[1:-1] if _CONTROL_RE.search(text) else text


def _check_text(value, chk, key="", name=""):
    """Refuse control characters in every key and string of the document (line breaks
    and tabs are allowed in the free texts of :data:`_FREE_TEXT_KEYS`)."""
    if isinstance(value, dict):
        for k, v in value.items():
            where = f"{key}.{_shown(k)}" if key else _shown(k)
            if _CONTROL_RE.search(k):
                chk.fail(where, f"expected a key without control characters, got {k!r}")
            _check_text(v, chk, where, k)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_text(v, chk, f"{key}[{i}]", name)
    elif isinstance(value, str):
        bad = set(_CONTROL_RE.findall(value))
        if bad and (name not in _FREE_TEXT_KEYS or not bad <= {"\n", "\r", "\t"}):
            chk.fail(key, f"expected text without control characters, got {value!r}")


def _read_document(path, chk):
    """The parsed TOML document: readable, well formed, no control characters, known
    top-level tables."""
    doc = parse_toml(read_input_file(path, chk), chk)
    _check_text(doc, chk)
    chk.keys(doc, _TOP_KEYS, "", required=("experiment", "components"))
    return doc


def _read_experiment(doc, path, chk):
    """The ``[experiment]`` table, checked."""
    exp = chk.table(doc["experiment"], "experiment")
    chk.keys(exp, _EXPERIMENT_KEYS, "experiment", required=("stop", "base_step"))
    if "name" in exp:
        name = chk.path_name(exp["name"], "experiment.name")
    elif _is_path_name(path.stem):
        name = path.stem
    else:
        chk.fail("experiment.name", f"expected a name of letters, digits and '_.+-' (it names the "
                                    f"output folder); the default, the file stem {path.stem!r}, "
                                    f"is not one: set experiment.name")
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
    order = exp.get("order")
    if order is not None:
        chk.string_list(order, "experiment.order")
    return _Experiment(name, description, start, stop, base, n_steps, coupling, order)


def _known_classes(fmu_dir):
    """The FMU classes this project builds and those in ``fmu_dir``'s manifest, or
    ``None`` if none can be listed."""
    from ..fmubuild import build

    classes = set()
    for found in (lambda: [s.class_name for s in build.discover_slaves()],
                  lambda: list(build._read_manifest(fmu_dir)[0])):
        try:
            classes.update(found())
        except Exception:  # only for a hint in a message: never hide the message itself
            pass
    return classes or None


def _not_found(spec, fmu_path, fmu_dir):
    """The message for an FMU file that does not exist."""
    if spec.endswith(".fmu"):
        return f"FMU '{spec}' not found (looked for {fmu_path})"
    classes = _known_classes(fmu_dir)
    if classes is not None and spec not in classes:
        return (f"FMU class '{spec}' not found (looked for {fmu_path}): expected one of the "
                f"classes {', '.join(sorted(classes))}, or a path to a .fmu file")
    return (f"FMU '{spec}' not found (looked for {fmu_path}): build it with "
            f"'cosim build --fmu-dir {shlex.quote(str(fmu_dir))}' or cosim.build_all({str(fmu_dir)!r})")


def _locate_fmu(spec, scenario_path, fmu_dir, chk, key, fmi="2.0"):
    """The path of the FMU file named by a component's ``fmu`` value: an existing
    regular file. A user's slave file (``fmu = "thermal.py"``, relative to the scenario) is
    built into the cache of ``fmu_dir`` when missing or changed
    (:func:`cosim.fmubuild.user_build.cached_fmu`), in edition ``fmi``; a build error is this key's."""
    chk.string(spec, key)
    if not spec.endswith((".fmu", ".py")) and not _NAME_RE.fullmatch(spec):
        chk.fail(key, f"expected an FMU class name (letters, digits and '_') or a path ending "
                      f"in '.fmu', got {spec!r} (or your own slave file, ending in '.py')")
    if spec.endswith(".py"):
        return _user_fmu(spec, scenario_path, fmu_dir, chk, key, fmi)
    fmu_path = resolve_fmu(spec, scenario_path, fmu_dir)
    try:
        st = os.stat(fmu_path)
    except (FileNotFoundError, NotADirectoryError):
        chk.fail(key, _not_found(spec, fmu_path, fmu_dir))
    except (OSError, ValueError) as exc:
        chk.fail(key, f"expected a readable FMU file, cannot read {fmu_path} "
                      f"({getattr(exc, 'strerror', None) or exc})")
    if stat.S_ISDIR(st.st_mode):
        chk.fail(key, f"expected an FMU file (a zip archive), {fmu_path} is a directory")
    if not stat.S_ISREG(st.st_mode):
        chk.fail(key, f"expected an FMU file (a zip archive), {fmu_path} is not a regular file")
    return fmu_path


def _user_fmu(spec, scenario_path, fmu_dir, chk, key, fmi):
    """The cached FMU of the user's slave file ``spec`` (see :func:`_locate_fmu`)."""
    from ..errors import BuildError
    from ..fmubuild.user_build import cached_fmu

    source = resolve_fmu(spec, scenario_path, fmu_dir)
    try:
        return cached_fmu(source, fmu_dir, edition=fmi, log=lambda m: print(f"cosim: {m}", file=sys.stderr))
    except BuildError as exc:
        chk.fail(key, str(exc))


def _check_fmi2_cs(md, fmu_path, chk, key, fmi="2.0"):
    """The modelDescription is FMI ``fmi`` (2.0 or 3.0) with a CoSimulation element; an FMU
    that offers Scheduled Execution only is refused naming it and its Clocks."""
    if str(md.fmiVersion) != fmi:
        hint = f" (set fmi = \"{md.fmiVersion}\" to run it)" if str(md.fmiVersion) in _EDITIONS else ""
        chk.fail(key, f"expected an FMI {fmi} co-simulation FMU, {fmu_path} is an FMI "
                      f"{md.fmiVersion} FMU{hint}")
    if md.coSimulation is None:
        clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
        what = ("a model-exchange-only FMU" if md.modelExchange is not None
                else f"a Scheduled Execution FMU (Clocks: {', '.join(clocks) or 'none'}), which the master "
                     f"does not run" if getattr(md, "scheduledExecution", None) is not None
                else "an FMU without a CoSimulation element")
        chk.fail(key, f"expected an FMI {fmi} co-simulation FMU, {fmu_path} is {what}")


def _check_binary(md, fmu_path, chk, key):
    """The FMU holds the shared library of its model for this platform."""
    import zipfile

    from fmpy import platform, platform_tuple, sharedLibraryExtension

    folder = platform_tuple if str(md.fmiVersion) == "3.0" else platform  # x86_64-linux / linux64
    want = f"binaries/{folder}/{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    try:
        with zipfile.ZipFile(fmu_path) as z:
            names = z.namelist()
    except (OSError, zipfile.BadZipFile) as exc:
        chk.fail(key, f"expected a readable FMU (a zip archive) at {fmu_path}: {exc}".splitlines()[0])
    if want not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2}
                      - {""})
        chk.fail(key, f"expected an FMU with a binary for this platform ({want}), {fmu_path} has "
                      f"none (binaries for: {', '.join(have) or 'no platform'})")


def _unit(v):
    """The unit of a model variable, its own or its declared type's (``None`` if none)."""
    unit = getattr(v, "unit", None)
    if not unit and getattr(v, "declaredType", None) is not None:
        unit = getattr(v.declaredType, "unit", None)
    return unit or None


def _read_model_description(fmu_path, chk, key, fmi):
    """The model description of the FMU file (:func:`cosim.engine.modeldesc.read_model_description`;
    ``fmi``: the edition expected, None when it is read from the file)."""
    try:
        return modeldesc.read_model_description(fmu_path)
    except Exception as exc:  # fmpy raises various errors for bad archives
        what = f"FMI {fmi} FMU" if fmi else "FMI 2.0 or 3.0 FMU"
        chk.fail(key, f"expected a readable {what} at {fmu_path}: {exc}".splitlines()[0])


def _read_variables(md, fmu_path, chk, key, fmi="2.0", structural=None):
    """``(variables, refused)`` of a checked co-simulation FMU of edition ``fmi``: the
    variables the master exchanges by name, and ``{name: why}`` of those it cannot
    exchange (FMI 3.0 only: refused when the scenario uses them, :func:`_unknown`).
    ``structural``: FMI 3.0 structural parameter values the scenario sets."""
    _check_fmi2_cs(md, fmu_path, chk, key, fmi)
    _check_binary(md, fmu_path, chk, key)
    if fmi == "3.0":
        return _fmi3_variables(md, fmu_path, structural or {})
    variables = {
        v.name: Variable(
            v.name, v.valueReference, v.type, v.causality, v.variability, _unit(v), v.start, _items(v)
        )
        for v in md.modelVariables
    }
    return variables, {}


def _fmi3_variables(md, fmu_path, structural):
    """``(variables, refused)`` of an FMI 3.0 FMU: the variables under the master's type
    names, an array as its elements (:func:`cosim.engine.modeldesc.elements`; one sized by
    structural parameters takes their values in ``structural``, else their start values),
    and ``{name: why}`` of each variable that is neither a scalar nor an array of known
    size of a type the master exchanges. Nothing is refused here: a variable the scenario
    does not use never refuses its FMU."""
    types = modeldesc.FMI3_TYPES
    texts = modeldesc.string_array_starts(fmu_path) if any(v.type == "String" and v.dimensions
                                                           for v in md.modelVariables) else {}
    out, refused = {}, {}
    for v in md.modelVariables:
        why = _not_exchanged(v, types, structural)
        if why:
            refused[v.name] = why
            continue
        for name, start, element in modeldesc.elements(_sized(v, structural), texts.get(v.name)) or ():
            out[name] = Variable(name, v.valueReference, types.get(v.type, v.type), v.causality, v.variability,
                                 _unit(v), start, _items(v), element)
    return out, refused


def _not_exchanged(v, types, structural):
    """Why the master cannot exchange FMI 3.0 variable ``v`` ('' if it can)."""
    if v.type not in types:
        return f"of type {v.type}"
    if v.type == "Binary" and getattr(v, "dimensions", None):
        return "a Binary array (Binary variables are exchanged as scalars only)"
    for d in getattr(v, "dimensions", None) or ():
        size = d.variable.name if d.variable is not None else None
        if d.start is None and (size is None or (size not in structural and d.variable.start is None)):
            return (f"a {v.type} array sized by structural parameter '{size}', which has no start value"
                    if size else f"a {v.type} array of unknown size")
    return ""


def _sized(v, structural):
    """``v`` with each dimension its size: the structural parameter's value in
    ``structural``, else its start value (a copy; ``v`` itself when its shape is fixed)."""
    dims = getattr(v, "dimensions", None) or []
    if all(d.start is not None for d in dims):
        return v
    import copy

    sized = copy.copy(v)
    sized.dimensions = [d if d.start is not None else
                        type(d)(start=str(structural.get(d.variable.name, d.variable.start)),
                                valueReference=d.valueReference, variable=d.variable) for d in dims]
    return sized


def _structural_values(craw, md, chk, key):
    """``{name: size}`` of the FMI 3.0 structural parameters that size arrays, set in the
    component's ``parameters`` (a positive integer each; Configuration Mode sets them)."""
    sizing = {d.variable.name for v in md.modelVariables for d in getattr(v, "dimensions", None) or ()
              if d.variable is not None}
    params = craw.get("parameters", {})
    if not isinstance(params, dict):
        return {}
    return {name: chk.integer(params[name], f"{key}.parameters.{name}", minimum=1)
            for name in sorted(sizing & set(params))}


def _edition(craw, chk, key):
    """The component's ``fmi`` value: "2.0" or "3.0", None when not given."""
    fmi = craw.get("fmi")
    if fmi is not None and fmi not in _EDITIONS:
        chk.fail(f"{key}.fmi", f"expected \"2.0\" or \"3.0\" (a string), got {fmi!r}")
    return fmi


def _file_edition(md, given, spec):
    """The edition a component runs: ``given`` (its ``fmi``), else the file's own for an
    FMU named by path (FMI 2.0 or 3.0), else FMI 2.0 (a class's default edition)."""
    if given is not None:
        return given
    if spec.endswith(".fmu") and str(md.fmiVersion) in _EDITIONS:
        return str(md.fmiVersion)
    return "2.0"


def _items(v):
    """``((value, name), ...)`` of an Enumeration variable's declared type, else ``()``."""
    items = getattr(getattr(v, "declaredType", None), "items", None) if v.type == "Enumeration" else None
    try:
        return tuple((int(i.value), i.name) for i in items or ())
    except (TypeError, ValueError):
        return ()


def _expand(name, variables):
    """``xi`` -> ``[xi[1], xi[2], ...]`` when ``xi`` is a vector, an FMI 3.0 array ``m`` ->
    its elements ``m[1,1], m[1,2], ...`` (row-major); ``xi[2]`` -> itself."""
    if name in variables:
        return [name]
    elems = []
    i = 1
    while f"{name}[{i}]" in variables:
        elems.append(f"{name}[{i}]")
        i += 1
    return elems or _array_elements(name, variables)


def _array_elements(name, variables):
    """The elements of the FMI 3.0 array ``name``, in their order (``[]`` if none)."""
    return [n for n, v in variables.items() if v.element and n.startswith(f"{name}[")]


def _nearest(name, candidates):
    """``"; did you mean 'a' or 'b'?"`` for the names of ``candidates`` closest to
    ``name`` (:func:`difflib.get_close_matches`), ``""`` when none is close."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    if not close:
        return ""
    quoted = [f"'{c}'" for c in close]
    return f"; did you mean {', '.join(quoted[:-1]) + ' or ' if len(quoted) > 1 else ''}{quoted[-1]}?"


def _variable_names(variables):
    """The names a scenario may give: each variable and each vector's or array's name."""
    return dict.fromkeys([*variables, *(n.split("[", 1)[0] for n in variables if "[" in n)])


def _unknown(name, comp, variables, refused=None):
    """The error for a name that is no variable: the nearest names of the component (did you
    mean); an element out of an FMI 3.0 array's range says which elements the array has; a
    variable the master cannot exchange (``refused``, :func:`_fmi3_variables`) says why."""
    array = name.split("[", 1)[0]
    if refused and array in refused:
        return (f"variable '{array}' of component '{comp}' is {refused[array]}: expected a scalar or an "
                f"array of known size of type {', '.join(modeldesc.FMI3_TYPES)} (FMI 3.0)")
    elems = _array_elements(array, variables) if "[" in name else []
    where = f" (array '{array}' has elements {elems[0]} to {elems[-1]})" if elems else ""
    return f"unknown variable '{name}' of component '{comp}'{where}{_nearest(name, _variable_names(variables))}"


def _typed(value, var, chk, key):
    if var.type == "Real":
        return chk.number(value, key)
    if var.type in ("Integer", "Enumeration"):  # an Enumeration is an Integer in FMI 2
        value = chk.fmi_integer(value, key)
        if var.items and value not in {v for v, _ in var.items}:
            listed = ", ".join(f"{v} {n}" for v, n in var.items)
            chk.fail(key, f"expected one of the items of Enumeration variable {var.name} ({listed}), got {value}")
        return value
    if var.type == "Boolean":
        if not isinstance(value, bool):
            chk.fail(key, f"expected true or false for Boolean variable {var.name}, got {value!r}")
        return value
    if var.type == "String":
        return chk.string(value, key)
    if var.type in INTEGER_RANGES:
        return _sized_integer(value, var.type, chk, key)
    if var.type == "Float32":
        value = chk.number(value, key)
        if abs(value) > FLOAT32_MAX:
            chk.fail(key, f"expected a number within Float32's range (|x| <= {FLOAT32_MAX:g}), got {value!r}")
        return value
    if var.type == "Binary":
        return _binary(value, chk, key)
    chk.fail(key, f"expected a Real, Integer, Enumeration, Boolean or String variable, '{var.name}' is "
                  f"{var.type} (not supported)")


def _sized_integer(value, fmi_type, chk, key):
    """An integer within FMI 3.0 type ``fmi_type``'s range; a UInt64 may be a string of
    decimal digits (TOML's integers end at 2^63 - 1)."""
    if fmi_type == "UInt64" and isinstance(value, str):
        if not re.fullmatch(r"[0-9]{1,30}", value):
            chk.fail(key, f"expected an integer (a string of decimal digits for a UInt64), got {value!r}")
        value = int(value)
    low, high = INTEGER_RANGES[fmi_type]
    return chk.integer(value, key, minimum=low, maximum=high)


def _binary(value, chk, key):
    """The bytes of a Binary value given as hex text (``"c0ffee"``; two digits a byte)."""
    if not isinstance(value, str) or not re.fullmatch(r"(?:[0-9A-Fa-f]{2})*", value):
        chk.fail(key, f"expected Binary as hex text (two digits a byte), got {value!r}")
    return bytes.fromhex(value)


def _assign(values, comp_name, variables, chk, key, causalities, refused=None):
    """Expand and type-check a ``{name: value}`` table against the FMU's variables."""
    out = {}
    given = {}
    for name, value in values.items():
        k = f"{key}.{name}"
        elems = _expand(name, variables)
        if not elems:
            chk.fail(k, _unknown(name, comp_name, variables, refused))
        for e in elems:  # the causality first: a list of values cannot mend it
            if variables[e].causality not in causalities:
                what = f"'{e}' is" if elems == [name] else f"'{name}' is a vector of"
                chk.fail(k, f"expected a variable with causality {' or '.join(causalities)}, "
                            f"{what} {variables[e].causality}")
        vals = value if isinstance(value, list) else [value]
        if len(elems) > 1 or isinstance(value, list):
            if len(vals) != len(elems):
                chk.fail(k, f"expected a list of {len(elems)} values for vector '{name}', got {len(vals)}")
        for e, v in zip(elems, vals):
            var = variables[e]
            if e in given:
                chk.fail(k, f"expected each variable once, '{e}' is also set by '{given[e]}'")
            given[e] = name
            out[e] = _typed(v, var, chk, k)
    return out


def _split_ref(ref, comps, chk, key):
    if not isinstance(ref, str) or "." not in ref:
        chk.fail(key, f"expected 'component.variable', got {ref!r}")
    if _CONTROL_RE.search(ref):
        chk.fail(key, f"expected 'component.variable' without control characters, got {ref!r}")
    comp, var = ref.split(".", 1)
    if comp not in comps:
        chk.fail(key, f"unknown component '{comp}' (expected one of: {', '.join(comps)}){_nearest(comp, comps)}")
    variables = comps[comp][1]  # a _Loaded, or (anything, variables) (cosim.sweep.sweeps)
    elems = _expand(var, variables)
    if not elems:
        chk.fail(key, _unknown(var, comp, variables, getattr(comps[comp], "refused", None)))
    return comp, elems


def resolve_fmu(spec, scenario_path, fmu_dir):
    """The path of the FMU named by a component's ``fmu`` value (for a user's ``.py``
    slave file: the path of that file, relative to the scenario)."""
    if spec.endswith((".fmu", ".py")):
        p = Path(spec)
        return p if p.is_absolute() else (Path(scenario_path).parent / p)
    return Path(fmu_dir) / f"{spec}.fmu"


def _read_components(doc, exp, path, fmu_dir, chk):
    """Each ``[components.X]`` with its FMU's variables and its step, as :class:`_Loaded`."""
    comps_raw = chk.table(doc["components"], "components")
    if not comps_raw:
        chk.fail("components", "expected at least one component")
    comps = {}
    for cname, craw in comps_raw.items():
        key = f"components.{cname}"
        if not _NAME_RE.fullmatch(cname):
            chk.fail(key, f"expected a component name of letters, digits and '_', got {cname!r}")
        chk.table(craw, key)
        chk.keys(craw, _COMPONENT_KEYS, key, required=("fmu",))
        given = _edition(craw, chk, key)
        fmu_path = _locate_fmu(craw["fmu"], path, Path(fmu_dir) / "fmi3" if given == "3.0" else fmu_dir,
                               chk, f"{key}.fmu", given or "2.0")
        md = _read_model_description(fmu_path, chk, f"{key}.fmu", given)
        fmi = _file_edition(md, given, craw["fmu"])
        structural = _structural_values(craw, md, chk, key) if fmi == "3.0" else {}
        variables, refused = _read_variables(md, fmu_path, chk, f"{key}.fmu", fmi, structural)
        step = chk.number(craw.get("step", exp.base), f"{key}.step", positive=True)
        ratio = _ratio(step, exp.base, chk, f"{key}.step")
        if ratio > exp.n_steps:
            chk.fail(f"{key}.step", f"expected a step of at most the run length "
                                    f"{exp.stop - exp.start:g} s, got {step:g} s")
        if exp.n_steps % ratio:  # else the last step would end after stop
            chk.fail(f"{key}.step", f"expected a step that divides the run length "
                                    f"{exp.stop - exp.start:g} s (stop - start), got {step:g} s")
        comps[cname] = _Loaded(craw, variables, md, fmu_path, step, ratio, fmi, refused)
    return comps


def _make_components(comps, exp, chk):
    """The :class:`Component` records, parameters and input starts checked, in the
    Gauss-Seidel order."""
    components = []
    for cname, lc in comps.items():
        key = f"components.{cname}"
        params = _assign(chk.table(lc.raw.get("parameters", {}), f"{key}.parameters"), cname,
                         lc.variables, chk, f"{key}.parameters", ("parameter", "structuralParameter"),
                         lc.refused)
        inputs = _assign(chk.table(lc.raw.get("inputs", {}), f"{key}.inputs"), cname,
                         lc.variables, chk, f"{key}.inputs", ("input",), lc.refused)
        components.append(Component(cname, lc.fmu_path, lc.md.guid, lc.md.coSimulation.modelIdentifier,
                                    lc.step, lc.ratio, params, inputs, lc.variables, lc.fmi))
    if exp.order is None:
        return components
    names = [c.name for c in components]
    if sorted(exp.order) != sorted(names):
        problems = [f"'{n}' {what}" for n, what in
                    [(n, "repeated") for n in dict.fromkeys(exp.order) if exp.order.count(n) > 1]
                    + [(n, "unknown") for n in exp.order if n not in names]
                    + [(n, "missing") for n in names if n not in exp.order]]
        chk.fail("experiment.order", f"expected each component exactly once: {', '.join(names)}; "
                                     f"got {', '.join(problems)}")
    return sorted(components, key=lambda c: exp.order.index(c.name))


def _conversion(c, key, chk):
    """The ``(scale, offset)`` of a connection (``(1.0, 0.0)`` if it declares none)."""
    scale = chk.number(c.get("scale", 1.0), f"{key}.scale")
    if scale == 0.0:
        chk.fail(f"{key}.scale", "expected a nonzero number, got 0")
    return scale, chk.number(c.get("offset", 0.0), f"{key}.offset")


def _check_units(src_ref, sv, src_md, dst_ref, dv, dst_md, key, chk):
    """Both ends declare the same unit by their FMI BaseUnit (the FMU's UnitDefinitions,
    else the string parsed: :mod:`cosim.units`), or at least one declares none. The same
    dimension with another factor (``deg`` and ``rad``) is refused with the ``scale`` and
    ``offset`` to declare."""
    from .. import units
    from ..errors import UnitError

    if not sv.unit or not dv.unit or sv.unit == dv.unit:
        return
    try:
        src_base = units.of(sv.unit, units.declared(src_md), src_ref)
        dst_base = units.of(dv.unit, units.declared(dst_md), dst_ref)
    except UnitError as exc:
        chk.fail(key, str(exc))
    problem = units.connection_check(src_ref, sv.unit, src_base, dst_ref, dv.unit, dst_base)
    if problem:
        chk.fail(key, problem)


def _read_connections(doc, comps, chk):
    """The ``[[connections]]``, element by element, and the driven inputs
    ``{(component, input): (connection key, 'source.output')}``."""
    connections = []
    driven = {}
    for key, c in chk.tables(doc, "connections", _CONNECTION_KEYS, required=("from", "to")):
        src, src_elems = _split_ref(c["from"], comps, chk, f"{key}.from")
        dst, dst_elems = _split_ref(c["to"], comps, chk, f"{key}.to")
        scale, offset = _conversion(c, key, chk)
        converted = "scale" in c or "offset" in c
        if len(src_elems) != len(dst_elems):
            chk.fail(key, f"expected equal lengths, '{c['from']}' has {len(src_elems)} elements "
                          f"and '{c['to']}' has {len(dst_elems)}")
        for s, d in zip(src_elems, dst_elems):
            sv, dv = comps[src].variables[s], comps[dst].variables[d]
            if sv.causality != "output":
                chk.fail(f"{key}.from", f"expected an output, '{src}.{s}' is {sv.causality}")
            if dv.causality != "input":
                chk.fail(f"{key}.to", f"expected an input, '{dst}.{d}' is {dv.causality}")
            if sv.type != dv.type:
                chk.fail(key, f"expected both ends of one type, '{src}.{s}' is {sv.type} and "
                              f"'{dst}.{d}' is {dv.type}")
            if converted and sv.type != "Real":
                chk.fail(key, f"expected scale/offset only on a Real connection, '{src}.{s}' is {sv.type}")
            if not converted:
                _check_units(f"{src}.{s}", sv, comps[src].md, f"{dst}.{d}", dv, comps[dst].md, key, chk)
            if (dst, d) in driven:
                first, by = driven[(dst, d)]
                chk.fail(f"{key}.to", f"input '{dst}.{d}' is already driven by {by} ({first})")
            driven[(dst, d)] = (key, f"{src}.{s}")
            connections.append(Connection(src, s, dst, d, scale, offset))
    return connections, driven


def _check_inputs(components, comps, driven, chk):
    """No connected input has a start value; every unconnected one has one."""
    for comp in components:
        key = f"components.{comp.name}.inputs"
        for name in comps[comp.name].raw.get("inputs", {}):
            for e in _expand(name, comp.variables):
                if (comp.name, e) in driven:
                    where, by = driven[(comp.name, e)]
                    chk.fail(f"{key}.{name}", f"expected a start value only for an unconnected "
                                              f"input, '{comp.name}.{e}' is driven by {by} ({where})")
        for v in comp.variables.values():
            if v.causality == "input" and (comp.name, v.name) not in driven \
                    and v.name not in comp.inputs and v.start is None:
                chk.fail(key, f"input '{v.name}' is unconnected and has no start value")


def _read_events(doc, comps, driven, exp, chk):
    """The ``[[events]]``, one :class:`Event` per variable, sorted by base step."""
    events = []
    seen = {}
    for key, e in chk.tables(doc, "events", _EVENT_KEYS, required=("at", "set")):
        at = chk.number(e["at"], f"{key}.at", nonnegative=True)
        if not exp.start <= at <= exp.stop:
            chk.fail(f"{key}.at", f"expected a time within [{exp.start:g}, {exp.stop:g}] s, got {at:g}")
        step_index = math.ceil((at - exp.start) / exp.base - 1e-9)
        sets = chk.table(e["set"], f"{key}.set")
        if not sets:
            chk.fail(f"{key}.set", "expected at least one \"component.variable\" = value")
        for ref, value in sets.items():
            k = f"{key}.set.{ref}"
            comp, elems = _split_ref(ref, comps, chk, k)
            vals = value if isinstance(value, list) else [value]
            if len(vals) != len(elems):
                chk.fail(k, f"expected {len(elems)} values, got {len(vals)}")
            for el, v in zip(elems, vals):
                var = comps[comp].variables[el]
                if (comp, el) in driven:
                    chk.fail(k, f"expected an unconnected input or a tunable parameter, '{el}' is connected")
                if not (var.causality == "input" or
                        (var.causality == "parameter" and var.variability == "tunable")):
                    chk.fail(k, f"expected an input or a tunable parameter, '{el}' is "
                                f"{var.causality} ({var.variability})")
                if (comp, el, step_index) in seen:
                    chk.fail(k, f"expected one value per variable and base step, "
                                f"{seen[(comp, el, step_index)]} also sets '{comp}.{el}' at base "
                                f"step {step_index} (t = {exp.start + step_index * exp.base:g} s)")
                seen[(comp, el, step_index)] = key
                events.append(Event(at, step_index, comp, el, _typed(v, var, chk, k)))
    events.sort(key=lambda ev: ev.step)
    return events


def _read_recording(doc, comps, chk):
    """The recorded ``(component, output)`` pairs and the decimation."""
    rec = chk.table(doc.get("recording", {}), "recording")
    chk.keys(rec, _RECORDING_KEYS, "recording")
    record = []
    for i, ref in enumerate(chk.string_list(rec.get("signals", []), "recording.signals")):
        comp, elems = _split_ref(ref, comps, chk, f"recording.signals[{i}]")
        for el in elems:
            var = comps[comp].variables[el]
            if var.causality != "output" or var.type not in RECORDABLE_TYPES:
                chk.fail(f"recording.signals[{i}]", f"expected a Real, Integer, Enumeration, Boolean "
                                                    f"or String output, '{comp}.{el}' is {var.type} "
                                                    f"{var.causality}")
            if (comp, el) not in record:
                record.append((comp, el))
    decimation = chk.integer(rec.get("decimation", 1), "recording.decimation", minimum=1)
    return record, decimation


def _check_samples(spec, key, exp, decimation, chk):
    """The metric's window (from ``since`` if later) holds a recorded row: rows are
    recorded every ``decimation`` base steps and at ``stop``."""
    if "window" not in spec:
        return
    t0, t1 = (float(t) for t in spec["window"])
    t0 = max(t0, float(spec.get("since", t0)))
    every = decimation * exp.base
    k = max(0, math.ceil((t0 - exp.start) / every - 1e-9))
    if (k * decimation <= exp.n_steps and exp.start + k * every <= t1 + 1e-9) or t1 >= exp.stop - 1e-9:
        return
    chk.fail(f"{key}.window", f"expected a window holding a recorded sample (one every {every:g} s "
                              f"from {exp.start:g} s, recording.decimation = {decimation}), got "
                              f"{spec['window']}")


def _read_metrics(doc, recorded, exp, decimation, chk):
    """The ``[[metrics]]`` specs, checked by :func:`cosim.outputs.metrics.check_spec` against the run."""
    specs = []
    names = {}
    for key, m in chk.tables(doc, "metrics"):
        spec = _metrics.check_spec(m, key, recorded, chk, start=exp.start, stop=exp.stop)
        _check_samples(spec, key, exp, decimation, chk)
        if spec["name"] in names:
            chk.fail(f"{key}.name", f"expected unique metric names, '{spec['name']}' is also "
                                    f"{names[spec['name']]}.name")
        names[spec["name"]] = key
        specs.append(spec)
    return specs


def _read_figures(doc, recorded, chk):
    """The ``[[figures]]`` specs, checked by :func:`cosim.outputs.plots.check_figure`."""
    from ..outputs.plots import check_figure

    figures = []
    names = {}
    for key, f in chk.tables(doc, "figures"):
        spec = check_figure(f, key, recorded, chk)
        if spec["name"] in names:
            chk.fail(f"{key}.name", f"expected unique figure names (each is a file name), "
                                    f"'{spec['name']}' is also {names[spec['name']]}.name")
        names[spec["name"]] = key
        figures.append(spec)
    return figures


def _read_checks(doc, recorded, metric_specs, exp, decimation, chk):
    """The ``[[checks]]`` specs, checked by :func:`cosim.outputs.checks.check_spec`; unique names."""
    metrics = {m["name"]: m for m in metric_specs}
    specs = []
    names = {}
    for key, c in chk.tables(doc, "checks"):
        spec = _checks.check_spec(c, key, recorded, metrics, chk, start=exp.start, stop=exp.stop)
        if spec["kind"] != "metric":
            _check_samples(spec, key, exp, decimation, chk)
        if spec["name"] in names:
            chk.fail(f"{key}.name", f"expected unique check names, '{spec['name']}' is also "
                                    f"{names[spec['name']]}'s name (give one a 'name')")
        names[spec["name"]] = key
        specs.append(spec)
    return specs


def load_scenario(path, *, fmu_dir=None, set=None):  # noqa: A002 - the documented keyword
    """Read, check and return a :class:`Scenario`.

    Parameters
    ----------
    path : str or Path
        The TOML scenario file.
    fmu_dir : str or Path, optional
        Where FMUs named by class are found (default ``build/fmus``).
    set : dict, optional
        Overrides ``{"component.variable": value}`` of parameters and unconnected input
        starts, checked as the file's values (:func:`with_values`, errors name ``set``).

    Raises
    ------
    ScenarioError
        On the first problem, naming the file and the key.
    """
    from ..fmubuild.build import default_fmu_dir

    path = Path(path)
    chk = InputChecker(path)
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    doc = _read_document(path, chk)
    exp = _read_experiment(doc, path, chk)
    comps = _read_components(doc, exp, path, fmu_dir, chk)
    components = _make_components(comps, exp, chk)
    connections, driven = _read_connections(doc, comps, chk)
    _check_inputs(components, comps, driven, chk)
    events = _read_events(doc, comps, driven, exp, chk)
    record, decimation = _read_recording(doc, comps, chk)
    # metrics and figures take numbers: a recorded String or Binary is not one of their signals
    recorded = {f"{c}.{v}" for c, v in record if comps[c].variables[v].type not in ("String", "Binary")}
    metric_specs = _read_metrics(doc, recorded, exp, decimation, chk)
    figures = _read_figures(doc, recorded, chk)
    checks = _read_checks(doc, recorded, metric_specs, exp, decimation, chk)
    scenario = Scenario(path, exp.name, exp.description, exp.start, exp.stop, exp.base, exp.n_steps,
                        exp.coupling, tuple(components), tuple(connections), tuple(events),
                        tuple(record), decimation, tuple(metric_specs), tuple(figures), doc,
                        checks=tuple(checks))
    return with_values(scenario, set, key="set") if set else scenario


def with_values(scenario, values, *, source=None, key="parameters"):
    """A copy of ``scenario`` with parameters or input starts changed.

    The values are checked as the scenario file's are: a known component and variable
    (else the nearest names, "did you mean"), a parameter or an unconnected input, the
    variable's type and range, each variable once. The copy's :attr:`Scenario.overrides`
    holds them (``run.json`` records them).

    Parameters
    ----------
    values : dict
        ``{"component.variable": value}``; a vector name with a list sets every element,
        a vector name with a number sets every element to it.
    source : path, optional
        The file named in errors (default: the scenario file).
    key : str
        What errors name before ``component.variable``: ``set`` (``cosim.run``,
        ``load_scenario`` and the pytest plugin), ``--set`` (the CLI), a sweep's axis.

    Raises
    ------
    ScenarioError
        Unknown component or variable, wrong type or out of range, not a parameter or an
        unconnected input, or a variable given twice.
    """
    import dataclasses

    chk = InputChecker(source or scenario.path)
    if not isinstance(values, dict):
        chk.fail(key, f"expected a dict {{\"component.variable\": value}}, got {type(values).__name__}")
    comps = {c.name: _Loaded(None, c.variables, None, c.fmu_path, c.step, c.ratio, c.fmi)
             for c in scenario.components}
    driven = {(c.dst, c.dst_var): f"{c.src}.{c.src_var}" for c in scenario.connections}
    new = {c.name: (dict(c.parameters), dict(c.inputs)) for c in scenario.components}
    given = {}
    for ref, value in values.items():
        k = f"{key} {ref}" if key.startswith("--") else f"{key}.{ref}"
        comp, elems = _split_ref(ref, comps, chk, k)
        for el in elems:  # what the variable is, before how many values it takes
            _settable(comps[comp][1][el], comp, el, driven, chk, k)
        vals = value if isinstance(value, list) else [value] * len(elems)
        if len(vals) != len(elems):
            chk.fail(k, f"expected {len(elems)} values, got {len(vals)}")
        for el, v in zip(elems, vals):
            var = comps[comp][1][el]
            if (comp, el) in given:
                chk.fail(k, f"expected each variable once, '{comp}.{el}' is also set by "
                            f"'{given[(comp, el)]}'")
            given[(comp, el)] = ref
            new[comp][0 if var.causality == "parameter" else 1][el] = _typed(v, var, chk, k)
    comps_new = tuple(dataclasses.replace(c, parameters=new[c.name][0], inputs=new[c.name][1])
                      for c in scenario.components)
    return dataclasses.replace(scenario, components=comps_new, overrides={**scenario.overrides, **values})


def _settable(var, comp, el, driven, chk, key):
    """``comp.el`` is a parameter or an unconnected input, else a one-line error naming
    its causality."""
    if var.causality == "input" and (comp, el) in driven:
        chk.fail(key, f"expected a parameter or an unconnected input, '{comp}.{el}' is "
                      f"driven by {driven[(comp, el)]}")
    if var.causality not in ("parameter", "input"):
        chk.fail(key, f"expected a parameter or an input, '{comp}.{el}' is {var.causality}")
