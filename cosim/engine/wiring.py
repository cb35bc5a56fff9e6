"""The exchange buffer of a run and how every component is connected to it.

``buf[0]`` is the time; then each component's outputs that anybody reads (a connection or
the recording), in one block per component: its Real outputs, then the others. A
destination whose inputs all come from one source (without a unit conversion) gets them
as a contiguous run in that source's block, so its ``set_real`` reads straight from the
buffer; other inputs are copied slot by slot. A connection's declared conversion is
``input = scale * output + offset``.
"""
from __future__ import annotations

import ctypes


def conversion(con):
    """A connection's declared unit conversion ``(scale, offset)``."""
    return (float(getattr(con, "scale", 1.0)), float(getattr(con, "offset", 0.0)))


def wire(instances, scenario, jacobi=False, strings=None):
    """Lay out one exchange buffer and connect every instance to it.

    Returns the buffer and the buffer columns of the recorded signals (time first). String
    values are indices in ``strings`` (:class:`~cosim.engine.exchange.StringTable`); with
    ``jacobi`` a component slower than the base step reads into a pending block that it
    publishes when its step has ended.
    """
    by_name = {i.name: i for i in instances}
    for inst in instances:
        inst.strings = strings
    needed = {i.name: [] for i in instances}
    runs = {}  # destination -> (source, start index in the source's list)

    def real(comp, var):
        return by_name[comp].comp.variables[var].type == "Real"

    for inst in instances:
        cons = [con for con in scenario.connections if con.dst == inst.name]
        srcs = {con.src for con in cons}
        if len(srcs) == 1 and not any(conversion(con) != (1.0, 0.0) for con in cons) \
                and all(real(con.src, con.src_var) for con in cons):
            src = srcs.pop()
            want = [con.src_var for con in cons]
            have = needed[src]
            start = next((k for k in range(len(have) - len(want) + 1) if have[k:k + len(want)] == want), None)
            if start is None:
                start = len(have)
                have.extend(want)  # a variable may then be read twice: FMI allows it
            runs[inst.name] = (src, start)
    for con in scenario.connections:
        if con.src_var not in needed[con.src]:
            needed[con.src].append(con.src_var)
    for c, v in scenario.record:
        if v not in needed[c]:
            needed[c].append(v)
    for name, have in needed.items():  # each block: the Real outputs, then the others
        have.sort(key=lambda v, name=name: not real(name, v))  # stable: runs stay contiguous
    for dst, (src, _) in list(runs.items()):
        want = [con.src_var for con in scenario.connections if con.dst == dst]
        have = needed[src]
        runs[dst] = (src, next(k for k in range(len(have) - len(want) + 1) if have[k:k + len(want)] == want))
    buf = (ctypes.c_double * (1 + sum(len(v) for v in needed.values())))()
    offset = 1
    for inst in instances:
        inst.set_outputs(needed[inst.name], buf, offset, pending=jacobi and inst.ratio > 1)
        offset += inst.n_block
    for inst in instances:
        cons = [con for con in scenario.connections if con.dst == inst.name]
        if inst.name in runs:
            src, start = runs[inst.name]
            slots = [by_name[src].out_off + start + k for k in range(len(cons))]
        else:
            slots = [by_name[con.src].out_off + needed[con.src].index(con.src_var) for con in cons]
        inst.set_inputs([con.dst_var for con in cons], slots, buf, [conversion(con) for con in cons])
    rec_cols = [0] + [by_name[c].out_off + needed[c].index(v) for c, v in scenario.record]
    return buf, rec_cols


def multirate_plan(instances):
    """(publishers, holders) of the components slower than the base step: under Jacobi
    their pending outputs are published when their step has ended; under Gauss-Seidel
    their outputs are held at each communication point for the rows recorded in mid-step.
    Both empty in a single-rate run."""
    publishers = tuple((i.ratio, i.publish) for i in instances if i.ratio > 1 and i.n_block and i.pending)
    holders = tuple((i.ratio, i.hold, ctypes.addressof(i.held), 8 * i.out_off, 8 * i.n_block)
                    for i in instances if i.ratio > 1 and i.n_block and not i.pending)
    return publishers, holders
