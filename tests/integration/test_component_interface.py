"""The edition-neutral component (:mod:`cosim.engine.component`) with its two adapters.

The same scenario (the DC motor loop of ``scenarios/blocks``: a LinearADRC and a DCMotor,
an event at 0.05 s) is driven through the engine's own pieces, in its FMI 2.0 and its FMI
3.0 edition, without the run loop: instantiate by edition, wire, initialise, step with the
Python Gauss–Seidel stepper, save every FMU state through the interface, step on, restore,
step again: both passes give the same bits, and the first 60 rows equal ``cosim.run``'s.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

import cosim
from cosim.fmubuild.build import build_all
from cosim.engine.exchange import StringTable, doubles
from cosim.engine.initialise import initialisation_order, initialise
from cosim.engine.logger import shared_logger
from cosim.engine.loop import Clock, EventQueue
from cosim.engine.options import RunOptions
from cosim.engine.pool import FmuFolders, instantiate
from cosim.engine.steppers import GaussSeidel
from cosim.engine.wiring import wire

from conftest import SCENARIOS

_HEADER = re.compile(r"(?m)^(\[components\.[A-Za-z0-9_]+\][ \t]*)$")


@pytest.fixture(scope="module")
def both_editions(fmu_dir):
    build_all(fmu_dir, editions=("3.0",))
    return fmu_dir


def _scenario(write_scenario, fmu_dir, edition):
    text = (SCENARIOS / "blocks" / "dc_motor_speed.toml").read_text()
    if edition == "3.0":
        text = _HEADER.sub(lambda m: m.group(1) + '\nfmi = "3.0"', text)
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    return dataclasses.replace(scn, stop=scn.start + 100 * scn.base_step, n_steps=100, metrics=(), figures=())


def _rows(buf, stepper, events, clock, first, last):
    view, out = doubles(buf), []
    for j in range(first, last):
        t = clock.time(j)
        clock.t_arg.value = t
        if events.next == j:
            events.apply(j, t)
        view[0] = t
        out.append(list(view))
        stepper.step(j, t)
    return np.array(out)


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
def test_a_restored_state_continues_bit_for_bit_through_either_adapter(both_editions, write_scenario, edition):
    scn = _scenario(write_scenario, both_editions, edition)
    logger, folders = shared_logger(), FmuFolders()
    instances = [instantiate(c, folders.extract(c.fmu_path), logger) for c in scn.components]
    assert {i.edition for i in instances} == {edition}
    try:
        buf, rec_cols = wire(instances, scn, strings=StringTable())
        initialise(instances, scn, initialisation_order(scn), logger)
        clock, events = Clock(scn), EventQueue(scn.events, instances, logger)
        stepper = GaussSeidel(instances, buf, clock.t_arg, logger)
        head = _rows(buf, stepper, events, clock, 0, 40)
        states = [i.get_state() for i in instances]
        saved_buf, saved_event = bytes(buf), (events.i, events.next)
        first = _rows(buf, stepper, events, clock, 40, 60)
        for inst, state in zip(instances, states):
            inst.set_state(state)
        buf[:] = np.frombuffer(saved_buf)  # the exchange buffer is the master's, not the FMUs'
        events.i, events.next = saved_event
        again = _rows(buf, stepper, events, clock, 40, 60)
        for inst, state in zip(instances, states):
            inst.free_state(state)
        assert np.abs(first - head[-1]).max() > 0  # the loop moved on (the event at 0.05 s)
        assert first.tobytes() == again.tobytes()
        whole = np.vstack([head, first])[:, rec_cols]
        ref = cosim.run(scn, options=RunOptions(native=False)).signals
        for k, name in enumerate(ref.dtype.names):
            assert np.array_equal(whole[:, k], ref[name][:60]), name
    finally:
        for inst in instances:
            inst.free()
