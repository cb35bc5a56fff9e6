"""Out-of-order and bad FMI calls on every FMU: an error status and a log message, never a
crash, a hang or a traceback in the host (through fmpy's low-level FMU2Slave API)."""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)


_KEEP = []  # callbacks must outlive their instances (the library may keep the pointer)


class Host:
    """One instance of an FMU with a logger that keeps the messages."""

    def __init__(self, path, tmp):
        self.md = read_model_description(str(path), validate=False)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.cb = cb  # no fmpy logger proxy (one per process): pythonfmu sends whole messages
        _KEEP.append(self)
        d = extract(str(path), unzipdir=str(tmp / path.stem))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=d,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="x")
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        self.dll, self.c = self.fmu.dll, self.fmu.component

    def _log(self, env, name, status, category, message):
        self.messages.append((status, message.decode()))

    def init(self):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t=0.0, h=None):
        h = self.md.defaultExperiment.stepSize if h is None else h
        return self.dll.fmi2DoStep(self.c, float(t), float(h), 1)

    def set_real(self, vr, value):
        return self.dll.fmi2SetReal(self.c, (ctypes.c_uint * 1)(vr), 1, (ctypes.c_double * 1)(value))

    def get_real(self, vr):
        out = (ctypes.c_double * 1)()
        st = self.dll.fmi2GetReal(self.c, (ctypes.c_uint * 1)(vr), 1, out)
        return st, out[0]

    def close(self):
        self.fmu.fmi2FreeInstance(self.c)  # no dlclose (pythonfmu)

    def first(self, causality, type_="Real"):
        return next(v for v in self.md.modelVariables if v.causality == causality and v.type == type_)

    def errors(self):
        return [m for s, m in self.messages if s >= 2]


def _fmus(fmu_dir):
    return sorted(fmu_dir.glob("*.fmu"))


@pytest.fixture(params=["dostep_before_init", "unknown_vr", "set_output", "nan_input", "inf_input",
                        "zero_step", "negative_step", "nan_step", "fixed_parameter_after_init"])
def case(request):
    return request.param


def test_bad_calls_answer_with_an_error_status(case, fmu_dir, tmp_path):
    for path in _fmus(fmu_dir):
        host = Host(path, tmp_path)
        try:
            if case == "dostep_before_init":
                assert host.step() >= 2, path.name
                continue
            host.init()
            if case == "unknown_vr":
                host.set_real(987654, 1.0)
            elif case == "set_output":
                host.set_real(host.first("output").valueReference, 1.0)
            elif case in ("nan_input", "inf_input"):
                ins = [v for v in host.md.modelVariables if v.causality == "input" and v.type == "Real"]
                if not ins:
                    continue
                host.set_real(ins[0].valueReference, math.nan if case == "nan_input" else math.inf)
            elif case == "fixed_parameter_after_init":
                fixed = [v for v in host.md.modelVariables
                         if v.causality == "parameter" and v.variability == "fixed" and v.type == "Real"]
                if not fixed:
                    continue
                host.set_real(fixed[0].valueReference, 1.0)
            h = {"zero_step": 0.0, "negative_step": -0.01, "nan_step": math.nan}.get(case)
            status = host.step(h=h)
            assert status >= 2, (path.name, case, status)
            assert host.errors(), (path.name, case)
        finally:
            host.close()


def test_get_after_terminate_and_good_calls_still_work(fmu_dir, tmp_path):
    for path in _fmus(fmu_dir):
        host = Host(path, tmp_path)
        try:
            host.init()
            assert host.step() == 0, (path.name, host.errors())
            assert host.fmu.terminate() == 0
            st, value = host.get_real(host.first("output").valueReference)
            assert st == 0 and math.isfinite(value)
            st, value = host.get_real(987654)  # unknown: NaN and an error message, no crash
            assert math.isnan(value) and host.errors()
        finally:
            host.close()


# A refused setReal changes nothing: tests/integration/test_export_layer.py (the call itself
# returns fmi2Error and the instance is in the error state until fmi2Reset).
