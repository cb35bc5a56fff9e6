"""The closing table of issue 12: each FMI feature, the C test FMU and the test that cover
it, and the largest difference of ``cosim run`` from ``fmpy.simulate_fmu`` and from libcosim
(on the exported SSP), measured here by running the same comparisons as the tests.

A difference is ``max |cosim - other|`` over every compared row and signal (numbers), or
the count of differing rows (Strings, integers compared exactly); ``n/a`` says why a tool
cannot compare. Run: ``python benchmarks/fmi_features_table.py``. Not a test: it prints.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "integration")]

import cosim  # noqa: E402
from c_fmus import build_c_fmus  # noqa: E402
from cosim.interop.ssp import export_ssp  # noqa: E402
from test_any_fmu import fmpy_run, libcosim_typed, scenario  # noqa: E402

TESTS = "tests/integration/"


def _max(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b))) if len(a) else 0.0


def _libcosim(scn, tmp, signals):
    """libcosim's rows after steps 1..n: ``{signal: list}``."""
    rows = libcosim_typed(export_ssp(scn, tmp / "x.ssp", fmu_dir=tmp), scn.n_steps, signals)
    return {s: [r[k] for r in rows] for k, s in enumerate(signals)}


def _chain(c, tmp, base, stop, coupling):
    return cosim.load_scenario(scenario(tmp, {"cnt": (c["Counter"], base, None), "ft1": (c["Feedthrough"], base, None),
                                              "ft2": (c["Feedthrough"], base, None)},
                                        [("cnt.t", "ft1.u"), ("ft1.y", "ft2.u")], ["cnt.t", "ft1.y", "ft2.y"],
                                        base=base, stop=stop, coupling=coupling))


def real_chain(c, tmp, base):
    """Counter.t -> Feedthrough -> Feedthrough; fmpy: the source alone (Gauss-Seidel
    passes it on unchanged); libcosim: Jacobi."""
    stop = 2.0 if base == 0.125 else 1.0
    got = cosim.run(_chain(c, tmp, base, stop, None)).signals
    ref = fmpy_run(c["Counter"], stop=stop, step=base)
    d_fmpy = max(_max(got[s], ref["t"]) for s in ("cnt.t", "ft1.y", "ft2.y"))
    scn = _chain(c, tmp, base, stop, "jacobi")
    jac = cosim.run(scn).signals
    lc = _libcosim(scn, tmp, ["cnt.t", "ft1.y", "ft2.y"])
    return d_fmpy, max(_max(lc[s], jac[s][1:]) for s in lc)


def typed_connections(c, tmp):
    """Integer and Boolean connections Counter -> Types -> Types (Jacobi) against libcosim;
    fmpy: Types alone with the same inputs as ``input=`` (all its outputs, exact)."""
    path = scenario(tmp, {"cnt": (c["Counter"], 0.125, {"parameters": {"start_n": 3}}),
                          "a": (c["Types"], 0.125, None), "b": (c["Types"], 0.125, None)},
                    [("cnt.n", "a.k"), ("cnt.even", "a.b"), ("a.k_out", "b.k"), ("a.b_out", "b.b")],
                    ["cnt.n", "cnt.even", "a.k_out", "a.b_out", "b.k_out", "b.b_out", "b.y"],
                    base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    lc = _libcosim(scn, tmp, list(got.dtype.names[1:]))
    return types_alone(c, tmp)[0], max(_max(lc[s], got[s][1:]) for s in lc)


BEFORE, AFTER = {"k": 5, "b": True, "m": 1}, {"k": -4, "b": False, "m": 2}
TYPES_OUT = ["y", "count", "k_out", "b_out", "s_len", "m_out", "toggle", "y_int"]


def types_alone(c, tmp):
    """Types with Integer, Boolean and Enumeration inputs changed by an event; fmpy gets
    them as ``input=``. libcosim ignores FMI 2.0 Enumerations (not loadable)."""
    path = scenario(tmp, {"ty": (c["Types"], 0.1, {"inputs": {**BEFORE, "u": 0.8}})}, [],
                    [f"ty.{v}" for v in TYPES_OUT], events=[(0.5, {f"ty.{k}": v for k, v in AFTER.items()})])
    got = cosim.run(cosim.load_scenario(path)).signals
    inp = np.array([(0.0, *BEFORE.values()), (0.5, *BEFORE.values()), (0.5, *AFTER.values()),
                    (1.0, *AFTER.values())], dtype=[("time", "f8"), ("k", "i4"), ("b", "?"), ("m", "i4")])
    ref = fmpy_run(c["Types"], input=inp, start_values={"u": 0.8})
    return max(_max(got[f"ty.{v}"], ref[v]) for v in TYPES_OUT), "n/a: ignores Enumeration"


def strings(c, tmp):
    """String output and input: fmpy (no String in its results: read with getString after
    each step) and libcosim (a String connection, Jacobi): differing rows."""
    from fmpy import simulate_fmu

    path = scenario(tmp, {"ty": (c["Types"], 0.1, {"inputs": {"s": "hello, world"}})}, [], ["ty.s_out"])
    got = cosim.run(cosim.load_scenario(path)).signals["ty.s_out"].tolist()
    seen = []
    simulate_fmu(str(c["Types"]), stop_time=1.0, step_size=0.1, output_interval=0.1, timeout=30,
                 start_values={"s": "hello, world"},
                 step_finished=lambda t, rec: seen.append(rec.fmu.getString([18])[0].decode()) or True)
    d_fmpy = sum(a != b for a, b in zip(got[1:], seen)) + abs(len(got) - 1 - len(seen))
    path = scenario(tmp, {"a": (c["Types"], 0.125, {"inputs": {"s": "x,y"}}), "b": (c["Types"], 0.125, None)},
                    [("a.s_out", "b.s")], ["a.s_out", "b.s_out", "b.s_len"], base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    jac = cosim.run(scn).signals
    lc = _libcosim(scn, tmp, ["a.s_out", "b.s_out", "b.s_len"])
    d_lc = sum(any(lc[s][k] != jac[s][k + 1] for s in lc) for k in range(scn.n_steps))
    return f"{d_fmpy} rows", f"{d_lc} rows"


def initialisation(c, tmp):
    """A Feedthrough chain declared in reverse, started at t = 1 s."""
    path = scenario(tmp, {"b": (c["Feedthrough"], 0.125, None), "a": (c["Feedthrough"], 0.125, None),
                          "src": (c["Counter"], 0.125, None)},
                    [("a.y", "b.u"), ("src.t", "a.u")], ["src.t", "a.y", "b.y"], start=1.0, stop=2.0,
                    base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    ref = fmpy_run(c["Counter"], start=1.0, stop=2.0, step=0.125)
    lc = _libcosim(scn, tmp, ["src.t", "a.y", "b.y"])
    return _max(got["src.t"], ref["t"]), max(_max(lc[s], got[s][1:]) for s in lc)


def terminator(c, tmp):
    """Discard + fmi2Terminated at 0.55 s: cosim's rows to 0.5 s against fmpy's (libcosim
    reports the step from 0.5 s as failed: ``execution.step()`` is false)."""
    path = scenario(tmp, {"term": (c["Terminator"], 0.1, {"parameters": {"t_end": 0.55}})}, [], ["term.x"])
    got = cosim.run(cosim.load_scenario(path)).signals
    ref = fmpy_run(c["Terminator"], stop=1.0, step=0.1)
    return _max(got["term.x"], ref["x"][:len(got)]), "n/a: libcosim's step fails (step() false)"


def faulty(c, tmp):
    """Faulty with a Warning at 0.5 s (kind 5): the whole run against fmpy and libcosim."""
    path = scenario(tmp, {"f": (c["Faulty"], 0.1, {"parameters": {"fail_kind": 5}, "inputs": {"u": 0.75}})}, [],
                    ["f.y"])
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    ref = fmpy_run(c["Faulty"], start_values={"fail_kind": 5, "u": 0.75})
    lc = _libcosim(scn, tmp, ["f.y"])
    return _max(got["f.y"], ref["y"]), _max(lc["f.y"], got["f.y"][1:])


def multi_rate(c, tmp, counter_step, ft_step):
    """Counter -> Feedthrough at their own steps (base 0.125 s); fmpy: Counter alone at its
    step, against cosim's rows at its communication points; libcosim: Jacobi, every row."""
    path = scenario(tmp, {"cnt": (c["Counter"], counter_step, None), "ft": (c["Feedthrough"], ft_step, None)},
                    [("cnt.t", "ft.u")], ["cnt.t", "cnt.n", "ft.y"], base=0.125, stop=3.0, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    r = round(counter_step / 0.125)
    ref = fmpy_run(c["Counter"], stop=3.0, step=counter_step)
    lc = _libcosim(scn, tmp, ["cnt.t", "cnt.n", "ft.y"])
    return _max(got["cnt.t"][::r], ref["t"]), max(_max(lc[s], got[s][1:]) for s in lc)


ROWS = [
    ("Real connections, step 0.125 s", "Counter, Feedthrough", "test_any_fmu.py::test_real_chain_*",
     lambda c, t: real_chain(c, t, 0.125)),
    ("Real connections, step 0.1 s", "Counter, Feedthrough", "test_any_fmu.py::test_real_chain_*",
     lambda c, t: real_chain(c, t, 0.1)),
    ("Integer/Boolean connections", "Counter, Types", "test_any_fmu.py::test_integer_and_boolean_*",
     typed_connections),
    ("Integer/Boolean/Enumeration inputs, events", "Types", "test_any_fmu.py::test_types_alone_*", types_alone),
    ("String input/output/connection", "Types", "test_any_fmu_strings.py", strings),
    ("Initialisation in dependency order", "Counter, Feedthrough", "test_any_fmu.py::test_the_initial_chain_*",
     initialisation),
    ("Discard + Terminated = normal end", "Terminator", "test_any_fmu.py::test_terminator_*", terminator),
    ("Warning accepted (Faulty kind 5)", "Faulty", "test_any_fmu.py::test_faulty_*", faulty),
    ("Multi-rate 0.25 s -> 0.125 s", "Counter, Feedthrough", "test_multirate_ssp.py",
     lambda c, t: multi_rate(c, t, 0.25, 0.125)),
    ("Multi-rate 0.125 s -> 0.375 s", "Counter, Feedthrough", "test_multirate_ssp.py",
     lambda c, t: multi_rate(c, t, 0.125, 0.375)),
    ("Multi-rate 0.25 s -> 0.375 s (no divisor)", "Counter, Feedthrough", "test_multirate_ssp.py",
     lambda c, t: multi_rate(c, t, 0.25, 0.375)),
]


def _cell(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def main():
    with tempfile.TemporaryDirectory(prefix="fmi_table_") as tmp:
        tmp = Path(tmp)
        c = build_c_fmus(tmp / "fmus")
        print("| FMI feature | test FMU | test | max diff fmpy | max diff libcosim |")
        print("|---|---|---|---|---|")
        for k, (feature, fmus, test, fn) in enumerate(ROWS):
            work = tmp / str(k)
            work.mkdir()
            d_fmpy, d_lc = fn(c, work)
            print(f"| {feature} | {fmus} | {TESTS}{test} | {_cell(d_fmpy)} | {_cell(d_lc)} |", flush=True)
    print("Units on declared types: Types' header [m], [m/s] (test_any_fmu.py::test_units_come_from_the_declared_"
          "types): no numeric difference to measure.")


if __name__ == "__main__":
    main()
