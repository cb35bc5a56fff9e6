"""SSP 1.0 export of a scenario: ``SystemStructure.ssd`` plus the FMUs under ``resources/``.

The archive holds

* every component as an ``ssd:Component`` whose ``source`` is ``resources/<Class>.fmu``
  (a byte copy of the built FMU), with a connector for each connected, recorded or bound
  parameter variable; a Real connector carries its variable's unit (``ssc:Real unit=``),
  defined once in the document's ``ssd:Units`` with the BaseUnit (SI exponents, factor,
  offset) of the FMU's own ``UnitDefinitions`` (SSP 1.0, ``ssc:TUnit``); a unit the FMU
  declares without a definition is left off its connector (SSP 1.0 requires every unit
  named to be defined, and the FMU gives nothing to define it with);
* every parameter value and unconnected-input start of the scenario as an inline
  ``ssd:ParameterBinding`` (``ssv:ParameterSet``);
* the connections;
* the default experiment (start, stop) with the base step in the OSP annotation that
  libcosim and ecos read (``osp:FixedStepAlgorithm baseStepSize``), and the step of a
  component slower than the base step in its own OSP annotation (``osp:StepSizeHint``);
* an Enumeration variable as an Integer connector and binding (see :data:`SSP_TYPES`);
* the timed events, which SSP 1.0 cannot express, as a ``schedule`` component: the
  ``Schedule`` FMU, whose outputs carry the piecewise-constant values into the inputs the
  events set. So another tool reproduces the whole experiment, not just its first phase.

The ``.ssd`` is validated against the SSP 1.0 schema that fmpy ships. The document is
written with ElementTree; pyssp-standard and fmpy.ssp were looked at: fmpy.ssp reads but
does not write SSDs, and pyssp-standard's writer adds nothing this small, schema-checked
document needs.
"""
from __future__ import annotations

import os
import secrets
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..errors import CosimError, ScenarioError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)

SCHEDULE_NAME = "schedule"
SCHEDULE_CLASS = "Schedule"
_N_REAL, _N_BOOL, _N_INT, _N_EVENTS = 4, 4, 4, 16


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _fmt(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def schedule_plan(scenario):
    """How the scenario's events map onto Schedule channels.

    Returns
    -------
    (parameters, connections)
        ``parameters`` of the schedule component and ``(channel_output, component,
        variable)`` connections; both empty when the scenario has no events.

    Raises
    ------
    ScenarioError
        The events do not fit the Schedule FMU (at most 16 event values on at most 4 Real,
        4 Boolean and 4 Integer/Enumeration inputs) or set a parameter or a String input: bad input
        for the export (exit code 2), naming the scenario file and ``events``.
    """
    def refuse(expected):
        raise ScenarioError(scenario.path, "events", expected)

    if not scenario.events:
        return {}, []
    scheduled = {(ev.component, ev.variable): scenario.component(ev.component).variables[ev.variable].type
                 for ev in scenario.events}
    channels = {}  # (comp, var) -> output name
    params = {}
    n_real = n_bool = n_int = 0
    for ev in scenario.events:
        key = (ev.component, ev.variable)
        var = scenario.component(ev.component).variables[ev.variable]
        if var.causality != "input":
            refuse(f"expected events on inputs only for export-ssp (the Schedule component drives "
                   f"inputs), '{ev.component}.{ev.variable}' is a parameter")
        if key in channels:
            continue
        comp = scenario.component(ev.component)
        start = comp.inputs.get(ev.variable, var.start)
        if var.type == "Boolean":
            n_bool += 1
            if n_bool > _N_BOOL:
                refuse(f"expected events on at most {_N_BOOL} Boolean inputs for export-ssp (the "
                       f"Schedule component's limit), got {list(scheduled.values()).count('Boolean')}")
            channels[key] = (f"b[{n_bool}]", 4 + n_bool)
            params[f"b0[{n_bool}]"] = start if isinstance(start, bool) else str(start).lower() == "true"
        elif var.type == "Real":
            n_real += 1
            if n_real > _N_REAL:
                refuse(f"expected events on at most {_N_REAL} Real inputs for export-ssp (the "
                       f"Schedule component's limit), got {list(scheduled.values()).count('Real')}")
            channels[key] = (f"r[{n_real}]", n_real)
            params[f"r0[{n_real}]"] = float(start)
        elif var.type in ("Integer", "Enumeration"):
            n_int += 1
            if n_int > _N_INT:
                refuse(f"expected events on at most {_N_INT} Integer or Enumeration inputs for export-ssp "
                       f"(the Schedule component's limit), got "
                       f"{sum(t in ('Integer', 'Enumeration') for t in scheduled.values())}")
            channels[key] = (f"i[{n_int}]", 8 + n_int)
            params[f"i0[{n_int}]"] = int(start)
        else:
            refuse(f"expected events on Real, Boolean, Integer or Enumeration inputs for export-ssp (the "
                   f"Schedule component's outputs), '{ev.component}.{ev.variable}' is {var.type}")
    if len(scenario.events) > _N_EVENTS:
        refuse(f"expected at most {_N_EVENTS} event values for export-ssp (the Schedule "
               f"component's limit; each variable an event sets counts once), got "
               f"{len(scenario.events)}")
    for i, ev in enumerate(scenario.events, 1):
        _, ch = channels[(ev.component, ev.variable)]
        params[f"ev_time[{i}]"] = scenario.time_at(ev.step)
        params[f"ev_channel[{i}]"] = ch
        params[f"ev_value[{i}]"] = float(ev.value)
    conns = [(out, c, v) for (c, v), (out, _) in channels.items()]
    return params, conns


#: the SSP 1.0 type a variable of each FMI 2.0 type is written as, in connectors and
#: parameter bindings. An Enumeration as an Integer: FMI 2.0 sets and reads it with the
#: Integer functions, SSP 1.0 allows an ``ssc:Integer`` connector and ``ssv:Integer`` value
#: for it (``ssc:Enumeration`` needs a system-level ``Enumerations`` definition and
#: ``ssv:Enumeration`` an item *name*), and libcosim (0.10) panics on ``ssc:Enumeration``
#: ("Don't know how to handle Enumeration type!") and has no String path for it.
SSP_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}


def _type_element(var, units):
    """The connector's type; a Real with a defined unit names it (``units``: name -> BaseUnit)."""
    attrs = {"unit": var.unit} if var.type == "Real" and var.unit and var.unit in units else {}
    return ET.Element(_q("ssc", SSP_TYPES[var.type]), attrs)


_BASE_EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _unit_definitions(fmu_paths):
    """``{unit name: fmpy BaseUnit or None}`` from the ``UnitDefinitions`` of the FMUs.

    Raises
    ------
    CosimError
        Two FMUs define one unit name with different BaseUnits (naming both).
    """
    from fmpy import read_model_description

    units, where = {}, {}
    for path in fmu_paths:
        for unit in read_model_description(str(path), validate=False).unitDefinitions:
            key = _base_key(unit.baseUnit)
            if unit.name in units and _base_key(units[unit.name]) != key:
                raise CosimError(f"unit '{unit.name}' has different BaseUnits in {where[unit.name]} and {path}")
            units.setdefault(unit.name, unit.baseUnit)
            where.setdefault(unit.name, path)
    return units


def _base_key(base):
    if base is None:
        return None
    return tuple(getattr(base, k) for k in _BASE_EXPONENTS) + (base.factor, base.offset)


def _units_element(used, units):
    """``ssd:Units``: one ``ssc:Unit`` per unit name in ``used`` (a unit without a BaseUnit,
    such as ``1``, is dimensionless: every exponent 0)."""
    el = ET.Element(_q("ssd", "Units"))
    for name in sorted(used):
        unit = ET.SubElement(el, _q("ssc", "Unit"), {"name": name})
        base, attrs = units[name], {}
        if base is not None:
            attrs = {k: str(getattr(base, k)) for k in _BASE_EXPONENTS if getattr(base, k)}
            if base.factor != 1.0:
                attrs["factor"] = _fmt(float(base.factor))
            if base.offset != 0.0:
                attrs["offset"] = _fmt(float(base.offset))
        ET.SubElement(unit, _q("ssc", "BaseUnit"), attrs)
    return el


def _step_annotation(comp_el, step):
    """The component's own communication step, as libcosim reads it (``ssp_parser.cpp``:
    ``ssd:Annotations/ssc:Annotation[@type="com.opensimulationplatform"]/osp:StepSizeHint
    @value``; its decimation factor is ``step // baseStepSize``)."""
    anns = ET.SubElement(comp_el, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    ET.SubElement(ann, _q("osp", "StepSizeHint"), {"value": _fmt(float(step))})


def _component_element(name, fmu_name, connectors, parameters, units):
    comp = ET.Element(_q("ssd", "Component"), {
        "name": name, "type": "application/x-fmu-sharedlibrary", "source": f"resources/{fmu_name}"})
    cons = ET.SubElement(comp, _q("ssd", "Connectors")) if connectors else None  # never empty
    for vname, kind, var in connectors:
        c = ET.SubElement(cons, _q("ssd", "Connector"), {"name": vname, "kind": kind})
        c.append(_type_element(var, units))
    if parameters:
        pbs = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        pb = ET.SubElement(pbs, _q("ssd", "ParameterBinding"))
        pv = ET.SubElement(pb, _q("ssd", "ParameterValues"))
        ps = ET.SubElement(pv, _q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
        plist = ET.SubElement(ps, _q("ssv", "Parameters"))
        for pname, (var, value) in parameters.items():
            p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": pname})
            ET.SubElement(p, _q("ssv", SSP_TYPES[var.type]), {"value": _fmt(value)})
    return comp


def build_ssd(scenario, schedule_fmu=None):
    """The ``SystemStructure.ssd`` tree of ``scenario``; returns (root, fmu sources)."""
    sched_params, sched_conns = schedule_plan(scenario)
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.name, "generationTool": GENERATION_TOOL})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": scenario.name})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    sources = {}
    connectors = {c.name: {} for c in scenario.components}
    units = _unit_definitions(sorted({c.fmu_path for c in scenario.components}))

    def need(comp, vname, kind):
        connectors[comp][vname] = kind

    for con in scenario.connections:
        need(con.src, con.src_var, "output")
        need(con.dst, con.dst_var, "input")
    for out, comp, var in sched_conns:
        need(comp, var, "input")
    for comp, var in scenario.record:  # recorded outputs, so any tool can log them
        need(comp, var, "output")
    for c in scenario.components:
        params = {}
        for vname, value in {**c.parameters, **c.inputs}.items():
            if vname in connectors[c.name] and connectors[c.name][vname] == "input":
                continue  # a scheduled input: its start comes from the schedule
            var = c.variables[vname]
            if var.causality == "parameter":
                need(c.name, vname, "parameter")
            # an unconnected input gets its start from the binding alone: declared as an
            # input connector, masters that drive every input connector (fmpy.ssp) would
            # overwrite it with their initial connector value 0 at each step
            params[vname] = (var, value)
        cons = [(v, k, c.variables[v]) for v, k in connectors[c.name].items()]
        fmu_name = c.fmu_path.name
        sources[fmu_name] = c.fmu_path
        comp_el = _component_element(c.name, fmu_name, cons, params, units)
        if c.ratio != 1:  # a multi-rate component: its own step (the others step at the base step)
            _step_annotation(comp_el, c.step)
        elements.append(comp_el)
    if sched_params:
        if schedule_fmu is None or not Path(schedule_fmu).is_file():
            raise CosimError(f"{scenario.path}: events need the {SCHEDULE_CLASS} FMU (cosim build)")
        from ..engine.modeldesc import read_model_description

        md = read_model_description(str(schedule_fmu), validate=False)
        svars = {v.name: v for v in md.modelVariables}
        cons = [(out, "output", svars[out]) for out, _, _ in sched_conns]
        cons += [(p, "parameter", svars[p]) for p in sched_params]
        params = {p: (svars[p], v) for p, v in sched_params.items()}
        sources[Path(schedule_fmu).name] = Path(schedule_fmu)
        elements.append(_component_element(SCHEDULE_NAME, Path(schedule_fmu).name, cons, params, {}))
    if scenario.connections or sched_conns:  # optional in SSP 1.0, but never empty
        _connections_element(system, scenario, sched_conns)
    used = {t.get("unit") for t in root.iter(_q("ssc", "Real")) if t.get("unit")}
    if used:  # optional in SSP 1.0, but never empty
        root.append(_units_element(used, units))
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                        {"startTime": _fmt(scenario.start), "stopTime": _fmt(scenario.stop)})
    anns = ET.SubElement(exp, _q("ssd", "Annotations"))
    ann = ET.SubElement(anns, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": _fmt(scenario.base_step)})
    return root, sources


def _connections_element(system, scenario, sched_conns):
    """The ``ssd:Connections`` of the system: the scenario's and the schedule's."""
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for con in scenario.connections:
        element = ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": con.src, "startConnector": con.src_var,
            "endElement": con.dst, "endConnector": con.dst_var})
        if (con.scale, con.offset) != (1.0, 0.0):  # the scenario's unit conversion, as SSP 1.0 writes it
            ET.SubElement(element, _q("ssc", "LinearTransformation"),
                          {"factor": _fmt(con.scale), "offset": _fmt(con.offset)})
    for out, comp, var in sched_conns:
        ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": SCHEDULE_NAME, "startConnector": out, "endElement": comp, "endConnector": var})


def validate_ssd(path_or_bytes):
    """Validate an ``.ssd`` against the SSP 1.0 schema shipped with fmpy; returns problems."""
    from fmpy.ssp import ssd as _ssd
    from lxml import etree

    schema_file = Path(_ssd.__file__).parent / "schema" / "SystemStructureDescription.xsd"
    schema = etree.XMLSchema(file=str(schema_file))
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    doc = etree.fromstring(data)
    if schema.validate(doc):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


#: ``generationTool`` of the exported ``.ssd``: marks an archive cosim may replace
GENERATION_TOOL = "adrc-cosim"


def _written_by_cosim(path):
    """True when ``path`` is an SSP archive that :func:`export_ssp` wrote."""
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("SystemStructure.ssd")[:2000]
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    return f'generationTool="{GENERATION_TOOL}"'.encode() in head


def _check_ssp_target(out):
    """The ``--out`` path, or a one-line refusal: a folder (existing, or named with a trailing
    ``/``: ``Path`` would drop it and write a file of the folder's name), a symbolic link (a
    replace would put a file in the link's place), a file cosim did not write."""
    from ..outputs.outdir import OutputConflict, OutputError, check_path

    text = os.fspath(out)
    out = check_path(out, "--out")
    if out.is_dir() or text.endswith(("/", os.sep)):
        raise OutputError(f"{text}: expected the path of an .ssp file, this is a folder "
                          f"(write e.g. --out {out / 'system.ssp'})")
    if out.is_symlink():
        raise OutputConflict(f"{out}: is a symbolic link (to {os.readlink(out)}); cosim export-ssp never "
                             "replaces a link: give the path of a file")
    if out.exists() and not _written_by_cosim(out):
        raise OutputConflict(f"{out}: exists and was not written by cosim export-ssp; choose another "
                             "--out or move the file away (cosim never overwrites a file it did not write)")
    return out


def export_ssp(scenario, out, *, fmu_dir=None):
    """Write ``scenario`` as an SSP 1.0 archive at ``out`` (written atomically).

    An existing ``out`` is replaced only when it is an archive this function wrote.

    Returns
    -------
    Path

    Raises
    ------
    OutputConflict
        ``out`` is a file cosim did not write, or a symbolic link.
    OutputError
        ``out`` is a folder (or ends in ``/``), or it cannot be written (one line naming the path).
    """
    from ..fmubuild.build import default_fmu_dir
    from ..outputs.outdir import OutputError, describe_os_error

    out = _check_ssp_target(out)

    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    root, sources = build_ssd(scenario, fmu_dir / f"{SCHEDULE_CLASS}.fmu")
    ET.indent(root, space="  ")
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
    problems = validate_ssd(xml)
    if problems:
        raise CosimError(f"{scenario.path}: the exported SystemStructure.ssd is not schema-valid: {problems[0]}")
    tmp = None
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp, f = _create_temporary(out)
        with f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", xml)
            for name, path in sorted(sources.items()):
                z.write(path, f"resources/{name}")
        os.replace(tmp, out)
    except OSError as exc:
        if tmp is not None and exc.filename is not None and os.fspath(exc.filename) == os.fspath(tmp):
            exc.filename = None  # the temporary file is ours: name the --out path
        raise OutputError(describe_os_error(exc, out)) from None
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
    return out


def _create_temporary(out):
    """A new hidden file next to ``out``, open for writing: ``(path, file)``.

    Created with mode ``0o666`` (the umask applies, as to any new file): the archive gets
    the permissions a file written in place would, not ``mkstemp``'s ``0o600``.
    """
    for _ in range(100):
        tmp = out.parent / f".{out.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        except FileExistsError:
            continue
        except OSError as exc:  # without the temporary name: the caller names ``out``
            raise OSError(exc.errno, exc.strerror) from None
        return tmp, os.fdopen(fd, "wb")
    raise OSError(f"no free temporary file name in {out.parent}")


def parameter_set(scenario, *, schedule_fmu=None):
    """``{"component.variable": value}`` of every binding of the export: the scenario's
    parameters and unconnected-input starts and the Schedule component's event table."""
    out = {}
    for c in scenario.components:
        for k, v in {**c.parameters, **c.inputs}.items():
            out[f"{c.name}.{k}"] = v
    sched, _ = schedule_plan(scenario)
    for k, v in sched.items():
        out[f"{SCHEDULE_NAME}.{k}"] = v
    return out


def fmpy_parameter_set(scenario):
    """The bindings of :func:`parameter_set` as the ``parameter_set`` argument of
    ``fmpy.ssp.simulation.simulate_ssp`` (an ``fmpy.ssp.ssd.ParameterSet``).

    fmpy 0.3's ``simulate_ssp`` ignores the ``.ssd``'s ParameterBindings: without this every
    parameter keeps its FMU default and the Schedule component holds no events (issue 21: every
    column 0). docs/ssp_handoff.md shows the call.
    """
    from fmpy.ssp.ssd import Parameter, ParameterSet

    return ParameterSet(name=scenario.name, parameters=[Parameter(name=k, value=v)
                                                        for k, v in parameter_set(scenario).items()])


def fmpy_prefix_clashes(scenario):
    """``(a, b)`` for components whose name ``a`` begins the name ``b``: fmpy 0.3's
    ``simulate_ssp`` hands a parameter of ``b`` to ``a`` too (it matches a parameter to a
    component by ``name.startswith(component)``, without the dot), and then fails on a
    variable ``a`` does not have (``KeyError``)."""
    names = sorted(c.name for c in scenario.components)
    return [(a, b) for a in names for b in names if a != b and b.startswith(a)]


def fmpy_note(scenario):
    """The one line ``cosim export-ssp`` prints when fmpy's ``simulate_ssp`` would ignore the
    archive's bindings (always, when it has any), or None; it also names the components whose
    names fmpy's ``parameter_set`` confuses (:func:`fmpy_prefix_clashes`)."""
    bindings = parameter_set(scenario)
    if not bindings:
        return None
    events = f", {len(scenario.events)} of them the Schedule's events" if scenario.events else ""
    clashes = fmpy_prefix_clashes(scenario)
    clash = (f"; fmpy also gives a parameter of '{clashes[0][1]}' to '{clashes[0][0]}' (it matches "
             f"component names by prefix): rename one of them for fmpy") if clashes else ""
    return (f"note: fmpy's simulate_ssp ignores the {len(bindings)} parameter bindings of this archive{events}; "
            f"pass parameter_set=cosim.interop.ssp.fmpy_parameter_set(scenario) (see docs/ssp_handoff.md){clash}")
