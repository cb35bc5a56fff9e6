"""An FMU state restored into a fresh instance continues as the saved instance would have
(issue 22: fmusim restores a saved state into a new instance).

The C hosts ``c_host/state_host2.c`` (FMI 2.0) and ``c_host/state_host3.c`` (FMI 3.0), see
``c_host/state_host.h``, run each FMU from a start time of 0.0105 s with inputs that change
every step, in four processes:

* ``continue``: N_BEFORE steps, then N_AFTER steps, every output printed exactly (C's ``%a``);
* ``restore``: the same N_BEFORE steps, the FMU state got, the instance terminated and freed, a
  new instance (never initialised) given the state, then the N_AFTER steps;
* ``save`` then ``load``: the state serialised into a file by one process and deserialised
  into a fresh instance by another.

The printed lines (outputs, FMI 2.0's lastSuccessfulTime, FMI 3.0's time) must be the same
byte for byte. LinearADRC runs at a communication step of 2.5 Ts, so the number of controller
samples in a step depends on the start time the slave keeps (its sample clock t0 + k Ts, t0 =
10.5 Ts): without the start time in the FMU state the restored run differs (checked on a build
whose slave kit left it out). Before this change the fresh instance stayed Instantiated: FMI 2.0 refused
``fmi2GetReal: not allowed in state 'instantiated'``, FMI 3.0's slave logged ``doStep before
initialisation`` and returned Discard (the hosts then exit 3).

The ctypes tests hold what the layers do where the lifecycle state and the call meet: the
instance takes the lifecycle state of the FMU state (a state of Instantiated makes a stepped
instance Instantiated again); FMI 2.0 refuses fmi2SetFMUstate in the error state as before,
FMI 3.0 allows it there (FMI 3.0: "it is possible to restore a previously retrieved FMU state by
calling fmi3SetFMUState") and the instance steps again; bytes that are not a serialised state
are refused with a message.
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

import pytest

from cosim.fmubuild.build import FMI3_FOLDER, build_all

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent))  # tests/: the c_host helper

OK, ERROR = 0, 3
START_TIME = 0.0105
STEPS_BEFORE, STEPS_AFTER = 7, 6

#: FMUs whose state is saved, with their communication step (None: the default experiment's): a
#: controller on its own sample clock (t0 + k Ts, Ts = 1 ms) and a nonlinear plant integrating
#: internally from its start time
FMUS = {"LinearADRC": 0.0025, "AgvPlant": None}


@pytest.fixture(scope="module")
def fmi3_dir(fmu_dir):
    """The session's FMU folder with the FMI 3.0 editions built into its ``fmi3/``."""
    build_all(fmu_dir, editions=("3.0",))
    return fmu_dir / FMI3_FOLDER


@pytest.fixture(scope="module")
def state_hosts(tmp_path_factory):
    from c_host import compile_state_host

    d = tmp_path_factory.mktemp("state_hosts")
    return {fmi: compile_state_host(fmi, d / f"state_host{fmi[0]}") for fmi in ("2.0", "3.0")}


def _fmu(fmi, name, fmu_dir, fmi3_dir):
    return (fmu_dir if fmi == "2.0" else fmi3_dir) / f"{name}.fmu"


@pytest.mark.parametrize("name", FMUS)
@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_a_state_restored_into_a_fresh_instance_continues_bit_for_bit(fmi, name, state_hosts, fmu_dir, fmi3_dir,
                                                                       tmp_path):
    from c_host import run_state_host, state_arguments

    host = state_hosts[fmi]
    args = state_arguments(_fmu(fmi, name, fmu_dir, fmi3_dir), tmp_path / "fmu", START_TIME, STEPS_BEFORE,
                           STEPS_AFTER, step=FMUS[name])
    state_file = tmp_path / "state.bin"
    runs = {mode: run_state_host(host, mode, args, state_file=state_file if mode in ("save", "load") else None)
            for mode in ("continue", "restore", "save", "load")}
    for mode, proc in runs.items():
        assert proc.returncode == 0, f"{mode}: {proc.stderr[-2000:]}"
    continued = runs["continue"].stdout.splitlines()
    assert len(continued) == STEPS_AFTER + 1
    assert len(set(line.split(" ", 2)[2] for line in continued)) == len(continued)  # the outputs move every step
    assert runs["restore"].stdout.splitlines() == continued
    assert runs["load"].stdout.splitlines() == continued
    assert state_file.stat().st_size > 9  # the layer's head and the slave's bytes


# --- where the lifecycle state and the call meet (ctypes) -------------------------------------

def _state(h, get):
    s = ctypes.c_void_p()
    assert h.call(get, ctypes.byref(s)) == OK, h.messages
    return s


def test_fmi2_state_of_instantiated_makes_a_stepped_instance_instantiated(fmu_dir, tmp_path):
    from test_export_layer import Host

    h = Host(fmu_dir / "LinearADRC.fmu", tmp_path)
    try:
        assert h.instantiate()
        s = _state(h, "fmi2GetFMUstate")
        h.init()
        assert h.step() == OK
        assert h.call("fmi2SetFMUstate", s) == OK
        assert h.step() == ERROR
        assert "fmi2DoStep: not allowed in state 'instantiated'" in h.errors()[-1]
    finally:
        h.free()


def test_fmi2_state_is_refused_in_the_error_state_and_set_after_a_reset(fmu_dir, tmp_path):
    from test_export_layer import Host

    h = Host(fmu_dir / "LinearADRC.fmu", tmp_path)
    try:
        assert h.instantiate()
        h.init()
        vr = {v.name: v.valueReference for v in h.md.modelVariables}
        assert h.set_real(vr["r"], 1.0) == OK and h.step() == OK
        s = _state(h, "fmi2GetFMUstate")
        expected = h.step(t=0.001), h.get("Real", vr["u"])
        assert h.set_real(987654, 1.0) == ERROR  # an unknown value reference: the error state
        assert h.call("fmi2SetFMUstate", s) == ERROR
        assert h.errors()[-1].startswith("fmi2SetFMUstate: not allowed in state 'error'")
        assert h.call("fmi2Reset") == OK
        assert h.call("fmi2SetFMUstate", s) == OK  # instantiated, then step complete from the state
        assert (h.step(t=0.001), h.get("Real", vr["u"])) == expected and expected[1][1] != 0.0
    finally:
        h.free()


def test_fmi3_state_set_in_the_error_state_brings_step_mode_back(fmi3_dir, tmp_path):
    from test_fmi3_export_layer import Host3

    h = Host3(fmi3_dir / "LinearADRC.fmu", tmp_path)
    try:
        h.init(start=START_TIME)
        assert h.step(START_TIME)[0] == OK
        s = _state(h, "fmi3GetFMUState")
        h.set("Float64", h.vr("r"), 1.0)
        expected = h.step(START_TIME + h.h), h.get("Float64", h.vr("u"))
        assert h.set("Float64", 987654, 1.0) == ERROR  # the error state
        assert h.step(START_TIME + h.h)[0] == ERROR
        assert h.call("fmi3SetFMUState", s) == OK
        h.set("Float64", h.vr("r"), 1.0)
        assert (h.step(START_TIME + h.h), h.get("Float64", h.vr("u"))) == expected
        assert expected[1][1] != [0.0]
        assert h.call("fmi3FreeFMUState", ctypes.byref(s)) == OK
    finally:
        h.free()


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_bytes_that_are_not_a_serialised_state_are_refused(fmi, fmu_dir, fmi3_dir, tmp_path):
    from test_export_layer import Host
    from test_fmi3_export_layer import Host3

    fmu = _fmu(fmi, "LinearADRC", fmu_dir, fmi3_dir)
    h = Host(fmu, tmp_path) if fmi == "2.0" else Host3(fmu, tmp_path)
    call, serialize = (("fmi2DeSerializeFMUstate", "fmi2SerializeFMUstate") if fmi == "2.0"
                       else ("fmi3DeserializeFMUState", "fmi3SerializeFMUState"))
    try:
        if fmi == "2.0":
            assert h.instantiate()
        junk = ctypes.create_string_buffer(b'{"vars": {}, "m', 16)  # the slave's JSON, no head of the layer
        s = ctypes.c_void_p()
        assert h.call(call, junk, ctypes.c_size_t(16), ctypes.byref(s)) == ERROR
        assert h.errors()[-1] == f"{call}: expected the bytes of {serialize} and a state pointer"
    finally:
        h.free()
