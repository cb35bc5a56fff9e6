r"""The one model-description reader of ``cosim``, for FMI 2.0 and FMI 3.0 alike.

Every place that needs an FMU's ``modelDescription.xml`` (the scenario's variables, the
master's dependencies, the SSP export, the papers' checks) reads it through
:func:`read_model_description`: fmpy's reader (``validate=False``: our own checks name
the file and the key) with one parse per FMU file content and process. What the master
and the scenario derive from it is here too:

* :data:`FMI3_TYPES` maps an FMI 3.0 variable type onto the type names the master uses
  (``Float64`` -> ``Real``, ``Int32`` -> ``Integer``, ``Boolean``, ``String``,
  ``Enumeration``);
* :func:`elements` turns an FMI 3.0 array of fixed shape into its elements ``a[1]``,
  ``a[2]``, ... (row-major ``m[1,1]``, ``m[1,2]``, ...), each a scenario variable of its
  own with ``element = (index, size)``: for the values :math:`v` of one call on the whole
  array and its element :math:`x_k` of 0-based row-major index :math:`i_k`,
  :math:`x_k = v_{i_k}`;
* :func:`fmu_facts`: per FMU, ``{output: inputs it depends on directly}`` (the
  ModelStructure; an output without ``dependencies`` depends on every input) and whether
  PythonFMU generated it.
"""
from __future__ import annotations

from pathlib import Path

#: FMI 3.0 variable types the master exchanges (scalars and arrays of known size; Binary
#: scalars only), as the master's type names (the FMI 2.0 names where FMI 2.0 has the type)
FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Enumeration", "Boolean": "Boolean",
              "String": "String", "Float32": "Float32", "Int8": "Int8", "UInt8": "UInt8", "Int16": "Int16",
              "UInt16": "UInt16", "UInt32": "UInt32", "Int64": "Int64", "UInt64": "UInt64", "Binary": "Binary"}

_PARSED = {}  # (resolved path, mtime_ns, size) -> fmpy ModelDescription
_FACTS = {}  # the same key -> fmu_facts


def _content_key(fmu_path):
    st = Path(fmu_path).stat()
    return (str(Path(fmu_path).resolve()), st.st_mtime_ns, st.st_size)


def read_model_description(fmu_path, validate=False):
    """The fmpy ``ModelDescription`` of the FMU (or extracted folder, or XML file) at
    ``fmu_path``, parsed once per content (path, modification time, size) in a process.

    Parameters
    ----------
    fmu_path : path
        An ``.fmu`` file, an extracted FMU folder or a ``modelDescription.xml``.
    validate : bool
        Let fmpy validate the XML against the schema (not cached: it may raise).

    Raises
    ------
    Exception
        Whatever fmpy raises for an unreadable file (callers turn it into one line).
    """
    from fmpy import read_model_description as fmpy_read

    if validate:
        return fmpy_read(str(fmu_path), validate=True)
    key = _content_key(fmu_path)
    if key not in _PARSED:
        _PARSED[key] = fmpy_read(str(fmu_path), validate=False)
    return _PARSED[key]


def fmi_edition(md):
    """``"2.0"`` or ``"3.0"``: the FMI edition a model description declares."""
    return "3.0" if str(md.fmiVersion).startswith("3") else "2.0"


def elements(v, starts=None):
    """``[(name, start, element)]`` of an fmpy FMI 3.0 model variable: a scalar as itself
    (``element = ()``), an array of fixed shape as its elements ``name[i]`` / ``name[i,j]``
    (row-major, 1-based) with ``element = (0-based index, size)`` and the start values its
    ``start`` lists (or ``starts``: a String array's, :func:`string_array_starts`); None for
    an array whose size is a structural parameter."""
    dims = getattr(v, "dimensions", None) or []
    if not dims:
        return [(v.name, v.start, ())]
    if any(d.start is None for d in dims):
        return None
    shape = [int(d.start) for d in dims]
    size = 1
    for n in shape:
        size *= n
    if starts is None:
        starts = str(v.start).split() if v.start is not None else []
    starts = starts if len(starts) == size else [None] * size
    out = []
    for k in range(size):
        idx, rest = [], k
        for n in reversed(shape):
            idx.append(rest % n + 1)
            rest //= n
        out.append((f"{v.name}[{','.join(map(str, reversed(idx)))}]", starts[k], (k, size)))
    return out


def string_array_starts(fmu_path):
    """``{name: [start of each element]}`` of the String arrays of an FMI 3.0 FMU, from the
    ``<Start value=...>`` elements of its modelDescription.xml (fmpy keeps the first only;
    a String may hold spaces, so the values are not one list in an attribute)."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {v.get("name"): [s.get("value") for s in v.findall("Start")]
            for v in root.iter("String") if v.find("Dimension") is not None}


def element_dependencies(md, deps):
    """``deps`` (output -> inputs it depends on directly, by variable name) with every array
    named by its elements, as the scenario names them (:func:`elements`)."""
    names = {v.name: [n for n, _, _ in (elements(v) or [(v.name, None, ())])] for v in md.modelVariables}
    return {e: tuple(x for u in ins for x in names.get(u, [u])) for out, ins in deps.items()
            for e in names.get(out, [out])}


def fmu_facts(fmu_path):
    """What the master needs from an FMU's modelDescription beyond the scenario's variables,
    read once per FMU file content:

    ``dependencies``
        ``{output: tuple of inputs it depends on directly}`` (ModelStructure; an output
        without a ``dependencies`` attribute depends on every input, as FMI 2.0 says), an
        FMI 3.0 array named by its elements;
    ``pythonfmu``
        True for an FMU generated by PythonFMU, whose ``fmi2GetBooleanStatus(fmi2Terminated)``
        is true after every failed step: its Discard is always a fault.
    """
    key = _content_key(fmu_path)
    if key not in _FACTS:
        md = read_model_description(fmu_path)
        inputs = tuple(v.name for v in md.modelVariables if v.causality == "input")
        deps = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:
                deps[unknown.variable.name] = inputs
            else:
                deps[unknown.variable.name] = tuple(d.name for d in unknown.dependencies if d.causality == "input")
        if fmi_edition(md) == "3.0":  # arrays by their elements, as the scenario names them
            deps = element_dependencies(md, deps)
        _FACTS[key] = {"dependencies": deps,
                       "pythonfmu": (md.generationTool or "").startswith("PythonFMU")}
    return _FACTS[key]
