"""Initialisation Mode: the order in which connected values are passed, and the phase itself.

Every instance gets its experiment, Initialisation Mode and start values; then each
connected input is set from its source's initial output, in the order of the FMUs'
ModelStructure dependencies (a direct feed-through chain is resolved from its start; a
loop of direct feed-through is refused naming it, :func:`initialisation_order`); then
every instance leaves Initialisation Mode and its outputs are read.
"""
from __future__ import annotations

from ..errors import ScenarioError
from .faults import call_failed, check_finite, guard, typed_status
from .modeldesc import fmu_facts
from .wiring import conversion


def initialisation_order(scenario):
    """The connections in the order their values are passed in Initialisation Mode.

    A connection ``s.y -> d.u`` comes after every connection into an input of ``s`` that
    ``y`` depends on directly (its ModelStructure ``dependencies``).

    Raises
    ------
    ScenarioError
        A loop of direct feed-through (an algebraic loop), named connection by connection.
    """
    deps = {c.name: fmu_facts(c.fmu_path)["dependencies"] for c in scenario.components}
    into = {}  # (component, input) -> connection
    for con in scenario.connections:
        into[(con.dst, con.dst_var)] = con
    before = {}
    for con in scenario.connections:
        needs = deps[con.src].get(con.src_var, ())
        before[con] = [into[(con.src, u)] for u in needs if (con.src, u) in into]
    order, state = [], {}

    def visit(con, path):
        if state.get(con) == "done":
            return
        if state.get(con) == "active":
            loop = path[path.index(con):] + [con]
            chain = " -> ".join(f"{c.src}.{c.src_var}" for c in loop)
            raise ScenarioError(scenario.path, "connections",
                                f"expected no loop of direct feed-through, got {chain} (each output "
                                "depends directly on the input the next one drives; outputs whose FMU "
                                "declares no dependencies depend on every input)")
        state[con] = "active"
        for c in before[con]:
            visit(c, path + [con])
        state[con] = "done"
        order.append(con)

    for con in scenario.connections:
        visit(con, [])
    return order


def initialise(instances, scenario, order, logger):
    """Initialisation Mode for every instance: experiment, start values, then the connected
    inputs in dependency ``order`` (:func:`initialisation_order`), so that an input of a
    direct feed-through chain sees its source's initial output; then the outputs."""
    t0 = scenario.start
    by_name = {i.name: i for i in instances}
    for inst in instances:
        guard(inst, "setupExperiment", lambda: inst.setup_experiment(t0, scenario.stop), t0, logger)
        guard(inst, "enterInitializationMode", inst.enter_initialisation, t0, logger)
        for name, value in {**inst.comp.parameters, **inst.comp.inputs}.items():
            guard(inst, f"set {name}", lambda n=name, v=value: inst.set_value(inst.comp.variables[n], v),
                  t0, logger, variable=name)
    for con in order:
        src, dst = by_name[con.src], by_name[con.dst]
        value = guard(src, f"get {con.src_var}", lambda: src.get_value(src.comp.variables[con.src_var]),
                      t0, logger, variable=con.src_var)
        scale, offset = conversion(con)
        if (scale, offset) != (1.0, 0.0):
            value = scale * value + offset
        guard(dst, f"set {con.dst_var}", lambda: dst.set_value(dst.comp.variables[con.dst_var], value),
              t0, logger, variable=con.dst_var)
    for inst in instances:
        guard(inst, "exitInitializationMode", inst.exit_initialisation, t0, logger)
        read_outputs(inst, t0, 0, logger)


def read_outputs(inst, t, j, logger):
    """Read every output the instance exchanges into the buffer (after initialisation)."""
    if inst.typed is not None and inst.typed.reads:
        typed_status(inst, inst.typed.read(), t, j, logger)
    st = inst.get_real(inst.c, inst.out_vrs, inst.n_out_arg, inst.out_vals)
    if st > 1:
        call_failed(inst, "get_real", st, t, j, logger)
    s = sum(inst.out_view)
    if s - s != 0.0:
        check_finite(inst, t, j)
