"""The master's FMI features on FMUs that are not pythonfmu's: the C test FMUs of
``tests/c_fmus.py`` (Types, Counter, Terminator, Faulty, Feedthrough), named in the
scenarios by path, run through ``cosim.run`` and ``cosim run`` (``cosim.cli.main``), and
compared with ``fmpy.simulate_fmu`` of the same FMU (same start, stop and step,
``output_interval`` = step) and, where the semantics coincide, with libcosim on the
scenario exported as SSP.

What the comparisons show (the numbers are asserted below):

* Real signals: with a step that is a binary fraction (0.125 s) every time is exact and
  cosim, fmpy and libcosim agree bit for bit. With 0.1 s they differ by one ulp: the
  master calls ``fmi2DoStep(t0 + j*T, T)``, so an FMU that counts time as
  ``currentCommunicationPoint + communicationStepSize`` (Counter, Terminator) reaches
  ``fl(fl(j*T) + T)``, fmpy passes ``h = fl((j+1)*T) - t`` and reaches ``fl((j+1)*T)``,
  libcosim counts nanoseconds; e.g. Counter.t after the step from 0.5 s is 0.6 under cosim
  and 0.6000000000000001 under fmpy (the row time of both is 0.6000000000000001).
* fmpy's ``simulate_fmu`` rows follow the FMU alone; cosim's Gauss-Seidel rows of a
  source equal them, Jacobi ones are libcosim's (an output reaches the next component one
  step later).
* Terminator: fmpy ends with a row at t_end (0.55 s, its LastSuccessfulTime); cosim ends
  at the last communication point before it (0.5 s) and names the component in run.json.
* Multi-rate runs are compared with fmpy here and with libcosim on the exported SSP in
  ``test_multirate_ssp.py``.
* Types: Integer and Boolean connections agree with libcosim exactly (read with its
  integer and boolean observers: ``cosim.interop.crossrun``'s runners read Reals only); libcosim
  ignores FMI 2.0 Enumeration variables, so Enumeration connections are compared with
  fmpy (``input=``) only. A Real input that fmpy gets as ``input=`` is interpolated
  (1.7 between two rows of 1.7 is 1.6999999999999997), so the Real input stays constant.

Never ``fmpy.simulate_fmu(..., logger=...)`` (see tests/integration/test_c_fmus_build.py).
"""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from toml_text import toml_value
from c_fmus import c_fmus  # noqa: F401  (the session fixture)
from cosim.cli import main
from cosim.errors import RunFault, ScenarioError

# ---- helpers --------------------------------------------------------------------------




def scenario(tmp_path, components, connections=(), record=(), *, start=0.0, stop=1.0, base=0.1,
             coupling=None, events=(), name="any_fmu", file="scenario.toml"):
    """Write a scenario file: ``components`` {name: (fmu path, step, {key: table})},
    ``connections`` ("a.y", "b.u") pairs, ``events`` (time, {"c.v": value}) pairs."""
    lines = ["[experiment]", f"name = {toml_value(name)}", f"start = {start!r}", f"stop = {stop!r}",
             f"base_step = {base!r}"]
    if coupling:
        lines.append(f"coupling = {toml_value(coupling)}")
    for cname, (fmu, step, tables) in components.items():
        lines += [f"[components.{cname}]", f"fmu = {toml_value(str(fmu))}", f"step = {step!r}"]
        lines += [f"{k} = {toml_value(v)}" for k, v in (tables or {}).items()]
    for src, dst in connections:
        lines += ["[[connections]]", f"from = {toml_value(src)}", f"to = {toml_value(dst)}"]
    for at, sets in events:
        lines += ["[[events]]", f"at = {at!r}", f"set = {toml_value(sets)}"]
    lines += ["[recording]", f"signals = {toml_value(list(record))}"]
    path = tmp_path / file
    path.write_text("\n".join(lines) + "\n")
    return path


def fmpy_run(fmu, *, start=0.0, stop=1.0, step=0.1, **kw):
    """``fmpy.simulate_fmu`` with rows at every step (never with ``logger=``)."""
    from fmpy import simulate_fmu

    return simulate_fmu(str(fmu), start_time=start, stop_time=stop, step_size=step, output_interval=step,
                        timeout=30, **kw)


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_cli(capsys, path, out, fmu_dir, *extra):
    return cli(capsys, "run", path, "--out", out, "--fmu-dir", fmu_dir, "--no-figures", *extra)


def csv_rows(path):
    """``signals.csv`` as (header cells, rows of cell strings)."""
    lines = Path(path).read_text().splitlines()
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


def times(start, base, n):
    return [start + j * base for j in range(n)]


def libcosim_rows(scn, tmp_path, signals, fmu_dir):
    """libcosim's run of ``scn`` exported as SSP: one row per step, stamped t_1..t_n."""
    from cosim.interop.crossrun import run_libcosim
    from cosim.interop.ssp import export_ssp

    ssp = export_ssp(scn, tmp_path / "x.ssp", fmu_dir=fmu_dir)
    return run_libcosim(ssp, scn, signals)


def max_diff(a, b):
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


# ---- 1. Real signals: Counter.t -> ft1.u -> ft2.u --------------------------------------


def _chain(tmp_path, c, base, stop, coupling=None):
    return scenario(tmp_path, {"cnt": (c["Counter"], base, None), "ft1": (c["Feedthrough"], base, None),
                               "ft2": (c["Feedthrough"], base, None)},
                    [("cnt.t", "ft1.u"), ("ft1.y", "ft2.u")], ["cnt.t", "ft1.y", "ft2.y"],
                    base=base, stop=stop, coupling=coupling)


def test_real_chain_equals_fmpys_run_of_the_source_bit_for_bit(c_fmus, tmp_path, stepping):
    scn = cosim.load_scenario(_chain(tmp_path, c_fmus, 0.125, 2.0))
    got = cosim.run(scn).signals
    ref = fmpy_run(c_fmus["Counter"], stop=2.0, step=0.125)
    assert len(got) == len(ref) == 17
    assert got["time"].tolist() == ref["time"].tolist() == [j * 0.125 for j in range(17)]
    for s in ("cnt.t", "ft1.y", "ft2.y"):  # Gauss-Seidel: the chain passes the latest output on
        assert got[s].tolist() == ref["t"].tolist(), s


def test_real_chain_with_a_step_of_0_1_differs_from_fmpy_by_one_ulp(c_fmus, tmp_path, stepping):
    scn = cosim.load_scenario(_chain(tmp_path, c_fmus, 0.1, 1.0))
    got = cosim.run(scn).signals
    ref = fmpy_run(c_fmus["Counter"], stop=1.0, step=0.1)
    assert got["time"].tolist() == ref["time"].tolist() == times(0.0, 0.1, 11)
    # the FMU reaches currentCommunicationPoint + communicationStepSize = fl(fl((j-1)*T) + T)
    reached = [0.0] + [(j - 1) * 0.1 + 0.1 for j in range(1, 11)]
    for s in ("cnt.t", "ft1.y", "ft2.y"):
        assert got[s].tolist() == reached, s
    diff = np.abs(got["cnt.t"] - ref["t"])
    assert np.all(diff <= np.spacing(ref["t"])), diff
    assert got["cnt.t"][6] == 0.6 and ref["t"][6] == 0.6000000000000001  # the one ulp, measured


@pytest.mark.parametrize("base, stop, tol", [(0.125, 2.0, 0.0), (0.1, 1.0, 1.2e-16)])
def test_real_chain_jacobi_agrees_with_libcosim(c_fmus, tmp_path, fmu_dir, base, stop, tol):
    scn = cosim.load_scenario(_chain(tmp_path, c_fmus, base, stop, coupling="jacobi"))
    got = cosim.run(scn).signals
    n = scn.n_steps
    # Jacobi: every link adds one communication step
    assert got["ft1.y"][1:].tolist() == got["cnt.t"][:-1].tolist()
    assert got["ft2.y"][2:].tolist() == got["cnt.t"][:-2].tolist()
    assert got["ft1.y"][0] == got["ft2.y"][0] == got["ft2.y"][1] == 0.0
    lc = libcosim_rows(scn, tmp_path, ["cnt.t", "ft1.y", "ft2.y"], fmu_dir)
    assert len(lc) == n
    assert lc["time"].tolist() == got["time"][1:].tolist()
    for s in ("cnt.t", "ft1.y", "ft2.y"):
        assert max_diff(lc[s], got[s][1:]) <= tol, s


def test_real_chain_through_the_cli_writes_the_exact_values(c_fmus, tmp_path, fmu_dir, capsys):
    path = _chain(tmp_path, c_fmus, 0.1, 1.0)
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert (code, err) == (0, "")
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert header == ["time [s]", "cnt.t [s]", "ft1.y", "ft2.y"]  # no unit: none (issue 21)
    ref = cosim.run(cosim.load_scenario(path)).signals
    assert [[float(v) for v in r] for r in rows] == [list(r) for r in ref.tolist()]
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["completed"] is True and info["steps_done"] == 10 and "ended_by" not in info


# ---- 2. Initialisation in dependency order; a feed-through ring is refused -------------


@pytest.mark.parametrize("declared", [("src", "a", "b"), ("b", "a", "src")], ids=["in-order", "reversed"])
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_a_feedthrough_chain_starts_from_the_sources_initial_output(c_fmus, tmp_path, declared, coupling,
                                                                    stepping):
    fmus = {"src": c_fmus["Counter"], "a": c_fmus["Feedthrough"], "b": c_fmus["Feedthrough"]}
    cons = [("src.t", "a.u"), ("a.y", "b.u")]
    if declared[0] == "b":
        cons.reverse()  # the connections in the wrong order too
    path = scenario(tmp_path, {n: (fmus[n], 0.1, None) for n in declared}, cons,
                    ["src.t", "a.y", "b.y"], start=1.0, stop=2.0, coupling=coupling)
    got = cosim.run(cosim.load_scenario(path)).signals
    # Counter.t starts at the start time 1.0: the whole chain has it at t = 0 (not 0.0)
    assert got[0].tolist() == (1.0, 1.0, 1.0, 1.0)
    src = got["src.t"].tolist()
    assert src == [1.0] + [1.0 + (j - 1) * 0.1 + 0.1 for j in range(1, 11)]
    ref = fmpy_run(c_fmus["Counter"], start=1.0, stop=2.0, step=0.1)
    assert ref["t"][0] == 1.0 and max_diff(src, ref["t"]) <= 2.3e-16
    lag_a, lag_b = {("gauss-seidel", "src"): (0, 0), ("gauss-seidel", "b"): (1, 2),
                    ("jacobi", "src"): (1, 2), ("jacobi", "b"): (1, 2)}[(coupling, declared[0])]
    # Gauss-Seidel in declaration order b, a, src: each reads its source before it stepped
    assert got["a.y"].tolist() == [1.0] * lag_a + src[:len(src) - lag_a]
    assert got["b.y"].tolist() == [1.0] * lag_b + src[:len(src) - lag_b]


def test_the_initial_chain_agrees_with_libcosim(c_fmus, tmp_path, fmu_dir):
    path = scenario(tmp_path, {"b": (c_fmus["Feedthrough"], 0.125, None), "a": (c_fmus["Feedthrough"], 0.125, None),
                               "src": (c_fmus["Counter"], 0.125, None)},
                    [("a.y", "b.u"), ("src.t", "a.u")], ["src.t", "a.y", "b.y"], start=1.0, stop=2.0,
                    base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    lc = libcosim_rows(scn, tmp_path, ["src.t", "a.y", "b.y"], fmu_dir)
    # b.y after the first step is a.y's initial output, i.e. Counter's start time 1.0
    assert lc["b.y"][0] == got["b.y"][1] == 1.0
    for s in ("src.t", "a.y", "b.y"):
        assert max_diff(lc[s], got[s][1:]) == 0.0, s


def _ring(tmp_path, c):
    return scenario(tmp_path, {"a": (c["Feedthrough"], 0.1, None), "b": (c["Feedthrough"], 0.1, None)},
                    [("a.y", "b.u"), ("b.y", "a.u")], ["a.y", "b.y"])


def test_a_feedthrough_ring_is_refused_at_run_start(c_fmus, tmp_path):
    scn = cosim.load_scenario(_ring(tmp_path, c_fmus))  # the files are fine: loads
    with pytest.raises(ScenarioError) as exc:
        cosim.run(scn)
    msg = str(exc.value)
    assert "\n" not in msg
    assert exc.value.key == "connections"
    assert "loop of direct feed-through" in msg and "a.y -> b.y -> a.y" in msg


def test_a_feedthrough_ring_is_bad_input_for_the_cli(c_fmus, tmp_path, fmu_dir, capsys):
    path = _ring(tmp_path, c_fmus)
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"cosim: error: {path}: connections: ")
    assert "loop of direct feed-through" in err and "a.y -> b.y -> a.y" in err
    assert not (tmp_path / "out").exists()  # refused before the output folder is opened


# ---- 3. Terminator: the FMU ends the simulation itself --------------------------------


def _terminator(tmp_path, c, stop=1.0, t_end=0.55, extra=None):
    comps = {"term": (c["Terminator"], 0.1, {"parameters": {"t_end": t_end}})}
    cons, rec = [], ["term.x"]
    if extra:
        comps["ft"] = (c["Feedthrough"], extra, None)
        cons, rec = [("term.x", "ft.u")], ["term.x", "ft.y"]
        comps["term"] = (c["Terminator"], 0.2, {"parameters": {"t_end": t_end}})
    return scenario(tmp_path, comps, cons, rec, stop=stop)


def test_terminator_ends_the_cli_run_normally(c_fmus, tmp_path, fmu_dir, capsys, stepping):
    code, out, err = run_cli(capsys, _terminator(tmp_path, c_fmus), tmp_path / "out", fmu_dir)
    assert (code, err) == (0, "")
    assert "5 steps" in out
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["completed"] is True and info["error"] is None
    assert info["steps_done"] == 5 and info["end_time"] == 0.5
    assert info["ended_by"].startswith("term ended the simulation at t = 0.55 s")
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert header == ["time [s]", "term.x [s]"]
    want = times(0.0, 0.1, 6)  # the last communication point before t_end = 0.55
    assert [float(r[0]) for r in rows] == want
    assert [float(r[1]) for r in rows] == [0.0] + [(j - 1) * 0.1 + 0.1 for j in range(1, 6)]
    assert json.loads((tmp_path / "out" / "metrics.json").read_text()) == {}
    # fmpy ends with a row at t_end itself (the FMU's LastSuccessfulTime): one row more
    ref = fmpy_run(c_fmus["Terminator"], stop=1.0, step=0.1)
    assert ref["time"].tolist() == want + [0.55] and ref["x"][-1] == 0.55
    assert [float(r[1]) for r in rows] == ref["x"][:6].tolist()


def test_terminator_twice_in_one_process_through_the_api(c_fmus, tmp_path, stepping):
    scn = cosim.load_scenario(_terminator(tmp_path, c_fmus))
    first = cosim.run(scn)
    second = cosim.run(scn)  # the instance went back to the pool after fmi2Terminated
    for res in (first, second):
        assert res.completed and res.error is None and res.steps_done == 5
        assert res.signals["time"].tolist() == times(0.0, 0.1, 6)
    assert second.signals.tolist() == first.signals.tolist()


def test_terminator_t_end_on_a_communication_point_and_after_stop(c_fmus, tmp_path):
    at = cosim.run(cosim.load_scenario(_terminator(tmp_path, c_fmus, t_end=0.5)))
    assert at.completed and at.signals["time"].tolist() == times(0.0, 0.1, 6)
    assert at.signals["term.x"][-1] == 0.5
    after = cosim.run(cosim.load_scenario(_terminator(tmp_path, c_fmus, t_end=1.5)), out_dir=tmp_path / "o")
    assert after.completed and len(after.signals) == 11
    assert "ended_by" not in json.loads((tmp_path / "o" / "run.json").read_text())


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_terminator_at_a_slower_rate_ends_the_run_at_its_step(c_fmus, tmp_path, coupling):
    # Terminator at 0.2 s: its step from 0.4 s would end at 0.6 > 0.55, so the run ends at
    # t = 0.4 s although the Feedthrough (0.1 s) could go on
    path = _terminator(tmp_path, c_fmus, extra=0.1)
    res = cosim.run(cosim.load_scenario(path), coupling=coupling, out_dir=tmp_path / "o")
    assert res.completed and res.steps_done == 4
    assert res.signals["time"].tolist() == times(0.0, 0.1, 5)
    x = [0.0, 0.0, 0.2, 0.2, 0.4]
    assert res.signals["term.x"].tolist() == x
    info = json.loads((tmp_path / "o" / "run.json").read_text())
    assert info["end_time"] == 0.4 and info["ended_by"].startswith("term ")


# ---- 4. Faulty: the six fail kinds ----------------------------------------------------

FAULTS = {  # kind: (status text, time of the fault, extra words)
    1: ("fmi2DoStep returned Discard", 0.5, ()),
    2: ("fmi2DoStep returned Error", 0.5, ()),
    3: ("fmi2DoStep returned Fatal", 0.5, ()),
    4: ("non-finite value nan", 0.6, ("f.y",)),
    6: ("fmi2DoStep returned Pending", 0.5, ("asynchronous", "not support")),
}


def _faulty(tmp_path, c, kind):
    return scenario(tmp_path, {"src": (c["Counter"], 0.1, None),
                               "f": (c["Faulty"], 0.1, {"parameters": {"fail_kind": kind, "fail_at": 0.5}})},
                    [("src.t", "f.u")], ["src.t", "f.y"], name=f"faulty{kind}")


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_faulty_is_a_fault_for_the_cli(c_fmus, tmp_path, fmu_dir, capsys, kind, stepping):
    status, at, words = FAULTS[kind]
    code, out, err = run_cli(capsys, _faulty(tmp_path, c_fmus, kind), tmp_path / "out", fmu_dir)
    assert code == 1 and out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"cosim: error: run stopped at t = {at:g} s (step 5): f")
    assert status in err and all(w in err for w in words)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["completed"] is False and info["steps_done"] == 5 and "ended_by" not in info
    assert info["error"] == err[len("cosim: error: "):].rstrip("\n")
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert header == ["time [s]", "src.t [s]", "f.y"]
    want = times(0.0, 0.1, 6)  # the rows before the fault: 0 .. 0.5 s
    assert [float(r[0]) for r in rows] == want
    assert [float(r[2]) for r in rows] == [float(r[1]) for r in rows]  # y = u = Counter.t
    assert not (tmp_path / "out" / "metrics.json").exists()


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_faulty_raises_runfault_with_the_rows_so_far(c_fmus, tmp_path, kind, stepping):
    status, at, _ = FAULTS[kind]
    scn = cosim.load_scenario(_faulty(tmp_path, c_fmus, kind))
    with pytest.raises(RunFault) as exc:
        cosim.run(scn)
    e = exc.value
    assert (e.component, e.time, e.step) == ("f", at, 5)
    assert e.variable == ("y" if kind == 4 else None)
    assert status in str(e) and "\n" not in str(e)
    assert not e.result.completed and e.result.error == str(e)
    assert e.result.signals["time"].tolist() == times(0.0, 0.1, 6)
    assert e.result.signals["f.y"].tolist() == e.result.signals["src.t"].tolist()
    # the fault does not spoil the next run in the process
    ok = cosim.run(cosim.load_scenario(_faulty(tmp_path, c_fmus, 0)))
    assert ok.completed and len(ok.signals) == 11


def test_faulty_warning_runs_to_the_end(c_fmus, tmp_path, fmu_dir, capsys, stepping):
    code, out, err = run_cli(capsys, _faulty(tmp_path, c_fmus, 5), tmp_path / "out", fmu_dir)
    assert (code, err) == (0, "")
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["completed"] is True and info["steps_done"] == 10 and info["error"] is None
    assert list(info["fmu_warnings"]) == ["f"] and len(info["fmu_warnings"]["f"]) == 1  # the warning, kept
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert [float(r[0]) for r in rows] == times(0.0, 0.1, 11)
    assert [float(r[2]) for r in rows] == [float(r[1]) for r in rows]


@pytest.mark.parametrize("kind", [0, 4, 5])
def test_faulty_rows_before_the_fault_equal_fmpys(c_fmus, tmp_path, kind):
    # alone, with u = 0.75: fmpy records a NaN (kind 4) and ignores a Warning (kind 5)
    path = scenario(tmp_path, {"f": (c_fmus["Faulty"], 0.1, {"parameters": {"fail_kind": kind},
                                                                 "inputs": {"u": 0.75}})}, [], ["f.y"])
    ref = fmpy_run(c_fmus["Faulty"], start_values={"fail_kind": kind, "u": 0.75})
    assert ref["time"].tolist() == times(0.0, 0.1, 11)
    scn = cosim.load_scenario(path)
    if kind == 4:
        assert ref["y"][:6].tolist() == [0.75] * 6 and np.isnan(ref["y"][6:]).all()
        with pytest.raises(RunFault) as exc:
            cosim.run(scn)
        got = exc.value.result.signals
        assert got["time"].tolist() == ref["time"][:6].tolist() and got["f.y"].tolist() == ref["y"][:6].tolist()
    else:
        got = cosim.run(scn).signals
        assert got["time"].tolist() == ref["time"].tolist() and got["f.y"].tolist() == ref["y"].tolist()


@pytest.mark.parametrize("kind, fmpy_status", [(1, 3), (2, 3), (3, 4), (6, 5)])
def test_fmpy_raises_where_cosim_reports_a_fault(c_fmus, kind, fmpy_status):
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as exc:  # fmpy retries a Discard: Error (stepFailed)
        fmpy_run(c_fmus["Faulty"], start_values={"fail_kind": kind})
    assert exc.value.status == fmpy_status


# ---- 5. Multi-rate: Counter at 0.02 s, Feedthrough at 0.01 s ---------------------------


def _multi_rate(tmp_path, c, counter_step=0.02, ft_step=0.01, stop=0.2):
    return scenario(tmp_path, {"cnt": (c["Counter"], counter_step, None), "ft": (c["Feedthrough"], ft_step, None)},
                    [("cnt.t", "ft.u")], ["cnt.t", "ft.y"], base=0.01, stop=stop)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_multi_rate_rows_hold_the_slow_components_last_communication_point(c_fmus, tmp_path, coupling,
                                                                           stepping):
    scn = cosim.load_scenario(_multi_rate(tmp_path, c_fmus))
    got = cosim.run(scn, coupling=coupling).signals
    n = 21
    assert got["time"].tolist() == times(0.0, 0.01, n)
    cnt = got["cnt.t"].tolist()
    ref = fmpy_run(c_fmus["Counter"], stop=0.2, step=0.02)  # Counter alone at its own step
    assert len(ref) == 11
    assert max_diff(cnt[::2], ref["t"]) <= 3.5e-17  # measured 0 or one ulp (see module doc)
    for j in range(n):
        k = j - j % 2  # the even base step at or before t_j: Counter's last communication point
        assert cnt[j] == cnt[k], j
        assert math.isclose(cnt[j], k * 0.01, rel_tol=0, abs_tol=1e-15), j
    ft = got["ft.y"].tolist()
    if coupling == "gauss-seidel":
        # the Feedthrough reads Counter's latest output: after Counter's step at an even
        # j that is t_{j+2}, so its row at odd j holds the next even point
        want = [cnt[0]] + [cnt[j + (j % 2)] for j in range(1, n)]
    else:
        # Jacobi: it reads what Counter publishes at t_j, so row j holds cnt at t_{j-1}
        want = [cnt[0]] + [cnt[j - 1] for j in range(1, n)]
    assert ft == want


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_multi_rate_a_slow_consumer_holds_its_outputs(c_fmus, tmp_path, coupling, stepping):
    # the other way round: Counter at 0.01 s drives a Feedthrough at 0.02 s
    scn = cosim.load_scenario(_multi_rate(tmp_path, c_fmus, counter_step=0.01, ft_step=0.02))
    got = cosim.run(scn, coupling=coupling).signals
    cnt, ft = got["cnt.t"].tolist(), got["ft.y"].tolist()
    ref = fmpy_run(c_fmus["Counter"], stop=0.2, step=0.01)
    assert max_diff(cnt, ref["t"]) <= 3.5e-17
    # the Feedthrough steps at even j; GS: it reads cnt after Counter's step at j (t_{j+1}),
    # Jacobi: cnt published at t_j; its rows hold that from j + 2 to j + 3
    lag = 1 if coupling == "gauss-seidel" else 0
    want = [cnt[0], cnt[0]] + [cnt[(j - 2 - j % 2) + lag] for j in range(2, 21)]
    assert ft == want


# ---- 6. Types: Integer, Boolean, Enumeration, String ------------------------------------

TYPES_OUT = ["y", "count", "k_out", "b_out", "s_len", "m_out", "toggle", "y_int"]
#: Types alone: inputs until 0.5 s and from 0.5 s (an event), as fmpy gets them as input
BEFORE = {"k": 5, "b": True, "m": 1}
AFTER = {"k": -4, "b": False, "m": 2}


def _types_alone(tmp_path, c, **tables):
    return scenario(tmp_path, {"ty": (c["Types"], 0.1, {"inputs": {**BEFORE, "u": 0.8}, **tables})}, [],
                    [f"ty.{v}" for v in TYPES_OUT], events=[(0.5, {f"ty.{k}": v for k, v in AFTER.items()})])


def test_types_alone_equal_fmpy_with_their_dtypes(c_fmus, tmp_path, stepping):
    got = cosim.run(cosim.load_scenario(_types_alone(tmp_path, c_fmus))).signals
    inp = np.array([(0.0, *BEFORE.values()), (0.5, *BEFORE.values()), (0.5, *AFTER.values()),
                    (1.0, *AFTER.values())],
                   dtype=[("time", "f8"), ("k", "i4"), ("b", "?"), ("m", "i4")])
    # (u constant: fmpy interpolates a Real input linearly, 1.7 between two rows of 1.7 is
    # 1.6999999999999997 at 0.9 s); String s: its start "abc" (fmpy warns it has no input)
    ref = fmpy_run(c_fmus["Types"], input=inp, start_values={"u": 0.8})
    assert got["time"].tolist() == ref["time"].tolist()
    for v in TYPES_OUT:
        assert got.dtype[f"ty.{v}"] == ref.dtype[v], v  # f8, int32, bool as fmpy's
        assert got[f"ty.{v}"].tolist() == ref[v].tolist(), v
    assert got["ty.k_out"].tolist() == [6] * 6 + [-3] * 5  # the event's values from t = 0.6 s
    assert got["ty.m_out"].tolist() == [1] * 6 + [2] * 5
    assert got["ty.b_out"].tolist() == [False] * 6 + [True] * 5
    assert got["ty.count"].tolist() == list(range(10, 21))
    assert got["ty.toggle"].tolist() == [j % 2 == 1 for j in range(11)]


def test_types_parameters_strings_and_events_through_the_cli(c_fmus, tmp_path, fmu_dir, capsys):
    path = scenario(tmp_path, {"ty": (c_fmus["Types"], 0.1, {
        "parameters": {"offset_i": 7, "flag_p": False, "label": "hi", "mode_p": 1, "gain": 3.0},
        "inputs": {"k": 5, "b": True, "m": 3, "s": "hello", "u": 0.5}})},
        [], [f"ty.{v}" for v in TYPES_OUT],
        events=[(0.5, {"ty.offset_i": 100, "ty.mode_p": 3, "ty.s": "ab", "ty.m": 1, "ty.b": False})])
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert (code, err) == (0, "")
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert header == ["time [s]", "ty.y [m/s]"] + [f"ty.{v}" for v in TYPES_OUT[1:]]
    assert len(rows) == 11
    for j, r in enumerate(rows):
        after = j >= 6
        want = ["1.5", str(j + (100 if after else 7)), "6", "1" if after else "0", "2" if after else "5",
                "1" if after else "3", "1" if j % 2 else "0", "1"]
        assert r[1:] == want, (j, r)
    res = cosim.run(cosim.load_scenario(path))
    assert [[float(v) for v in r] for r in rows] == [[float(v) for v in r] for r in res.signals.tolist()]
    assert res.signals.dtype["ty.count"] == np.int32 and res.signals.dtype["ty.b_out"] == np.bool_
    assert res.signals.dtype["ty.m_out"] == np.int32
    assert res.units["ty.y"] == "m/s"


def _typed_chain(tmp_path, c, base=0.1, coupling=None, start_n=0, declared=("cnt", "a", "b"), events=True):
    fmus = {"cnt": (c["Counter"], base, {"parameters": {"start_n": start_n}}),
            "a": (c["Types"], base, {"inputs": {"m": 1}}), "b": (c["Types"], base, None)}
    return scenario(tmp_path, {n: fmus[n] for n in declared},
                    [("cnt.n", "a.k"), ("cnt.even", "a.b"), ("a.k_out", "b.k"), ("a.b_out", "b.b"),
                     ("a.m_out", "b.m")],
                    ["cnt.n", "cnt.even", "a.k_out", "a.b_out", "b.k_out", "b.b_out", "a.m_out", "b.m_out"],
                    base=base, coupling=coupling, events=[(0.5, {"a.m": 2})] if events else ())


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_integer_boolean_and_enumeration_connections(c_fmus, tmp_path, coupling, stepping):
    got = cosim.run(cosim.load_scenario(_typed_chain(tmp_path, c_fmus, coupling=coupling))).signals
    n = list(range(11))
    assert got["cnt.n"].tolist() == n and got["cnt.even"].tolist() == [j % 2 == 0 for j in n]
    lag = 0 if coupling == "gauss-seidel" else 1  # per link

    def back(col, j):
        return got[col][max(j - lag, 0)]

    for j in n:
        assert got["a.k_out"][j] == back("cnt.n", j) + 1, j
        assert got["b.k_out"][j] == back("a.k_out", j) + 1, j
        assert got["a.b_out"][j] == (not back("cnt.even", j)), j
        assert got["b.b_out"][j] == (not back("a.b_out", j)), j
        assert got["a.m_out"][j] == (1 if j <= 5 else 2), j  # the event at 0.5 s: Enumeration as integer
        assert got["b.m_out"][j] == back("a.m_out", j), j
    if coupling == "gauss-seidel":
        assert got["b.k_out"].tolist() == [j + 2 for j in n]
    else:
        assert got["b.k_out"].tolist() == [2, 2] + [j for j in n[2:]]
        assert got["b.m_out"].tolist() == [1] * 7 + [2] * 4


def test_typed_initialisation_follows_the_dependencies(c_fmus, tmp_path, stepping):
    path = _typed_chain(tmp_path, c_fmus, start_n=41, declared=("b", "a", "cnt"))
    got = cosim.run(cosim.load_scenario(path), coupling="jacobi").signals
    # Counter.n starts at start_n = 41: a.k_out = 42 and b.k_out = 43 at t = 0
    assert got[0].tolist() == (0.0, 41, False, 42, True, 43, False, 1, 1)


_LIBCOSIM_TYPED = r"""
import json, sys
from libcosimpy.CosimEnums import CosimVariableType as T
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ssp, n, signals = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(",")
ex = CosimExecution.from_ssp_file(ssp)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
index = {i.name.decode(): i.index for i in ex.slave_infos()}
plan = []
for name in signals:
    comp, var = name.split(".", 1)
    v = {v.name.decode(): v for v in ex.slave_variables(index[comp])}[var]
    plan.append((index[comp], v.reference, T(v.type)))
get = {T.REAL: obs.last_real_values, T.INTEGER: obs.last_integer_values, T.BOOLEAN: obs.last_boolean_values,
       T.STRING: lambda s, r: [v.decode() for v in obs.last_string_values(s, r)]}
rows = []
for k in range(n):
    assert ex.step()
    rows.append([get[t](s, [r])[0] for s, r, t in plan])
sys.stdout.write(json.dumps(rows))
sys.stdout.flush()
"""


def libcosim_typed(ssp, n, signals):
    """libcosim's values of Real, Integer, Boolean and String signals after each of ``n``
    steps (a child process, as cosim.interop.crossrun does; its runners read Real values only)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _LIBCOSIM_TYPED, str(ssp), str(n), ",".join(signals)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def test_integer_and_boolean_connections_agree_with_libcosim(c_fmus, tmp_path, fmu_dir):
    from cosim.interop.ssp import export_ssp

    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.125, {"parameters": {"start_n": 3}}),
                               "a": (c_fmus["Types"], 0.125, None), "b": (c_fmus["Types"], 0.125, None)},
                    [("cnt.n", "a.k"), ("cnt.even", "a.b"), ("a.k_out", "b.k"), ("a.b_out", "b.b")],
                    ["cnt.n", "cnt.even", "a.k_out", "a.b_out", "b.k_out", "b.b_out", "b.y"],
                    base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    signals = list(got.dtype.names[1:])
    lc = libcosim_typed(export_ssp(scn, tmp_path / "x.ssp", fmu_dir=fmu_dir), scn.n_steps, signals)
    assert len(lc) == 8
    for k, row in enumerate(lc):  # libcosim's row k: after step k, cosim's row k + 1
        assert row == list(got[k + 1].tolist()[1:]), k
    assert lc[0][:5] == [4, True, 4, True, 5]  # n after one step; a read n = 3, odd (Jacobi)


def test_a_ring_through_an_output_without_feedthrough_runs(c_fmus, tmp_path, stepping):
    # b.count depends on no input, so a.k_out -> b.k, b.count -> a.k is no algebraic loop
    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.1, None), "b": (c_fmus["Types"], 0.1, None)},
                    [("a.k_out", "b.k"), ("b.count", "a.k")], ["a.k_out", "b.k_out", "b.count"])
    got = cosim.run(cosim.load_scenario(path)).signals
    # initialisation: b.count = offset_i = 10 -> a.k -> a.k_out = 11 -> b.k -> b.k_out = 12
    assert got[0].tolist() == (0.0, 11, 12, 10)
    assert got["b.count"].tolist() == list(range(10, 21))
    assert got["a.k_out"].tolist() == [11] + [c + 1 for c in got["b.count"][:-1].tolist()]
    assert got["b.k_out"].tolist() == [k + 1 for k in got["a.k_out"].tolist()]


def test_an_integer_feedthrough_ring_is_refused(c_fmus, tmp_path):
    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.1, None), "b": (c_fmus["Types"], 0.1, None)},
                    [("a.k_out", "b.k"), ("b.k_out", "a.k")], ["a.k_out"])
    with pytest.raises(ScenarioError) as exc:
        cosim.run(cosim.load_scenario(path))
    assert "loop of direct feed-through" in str(exc.value) and "a.k_out -> b.k_out -> a.k_out" in str(exc.value)


@pytest.mark.parametrize("src, dst, types", [
    ("cnt.t", "a.k", ("Real", "Integer")),
    ("a.count", "ft.u", ("Integer", "Real")),
    ("cnt.even", "a.k", ("Boolean", "Integer")),
    ("cnt.n", "a.b", ("Integer", "Boolean")),
    ("cnt.n", "a.m", ("Integer", "Enumeration")),
    ("a.m_out", "b.k", ("Enumeration", "Integer")),
    ("a.b_out", "ft.u", ("Boolean", "Real")),
])
def test_a_connection_between_types_is_refused_at_load(c_fmus, tmp_path, src, dst, types):
    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.1, None), "a": (c_fmus["Types"], 0.1, None),
                               "b": (c_fmus["Types"], 0.1, None), "ft": (c_fmus["Feedthrough"], 0.1, None)},
                    [(src, dst)], [])
    with pytest.raises(ScenarioError) as exc:
        cosim.load_scenario(path)
    msg = str(exc.value)
    assert "\n" not in msg and exc.value.key == "connections[0]"
    assert f"'{src}' is {types[0]}" in msg and f"'{dst}' is {types[1]}" in msg


def test_a_real_to_integer_connection_is_bad_input_for_the_cli(c_fmus, tmp_path, fmu_dir, capsys):
    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.1, None), "a": (c_fmus["Types"], 0.1, None)},
                    [("cnt.t", "a.k")], ["a.k_out"])
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"cosim: error: {path}: connections[0]: ") and "Real" in err and "Integer" in err
    assert not (tmp_path / "out").exists()


def test_scale_on_an_integer_connection_is_refused(c_fmus, tmp_path):
    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.1, None), "a": (c_fmus["Types"], 0.1, None)},
                    [("cnt.n", "a.k")], [])
    path.write_text(path.read_text().replace('to = "a.k"', 'to = "a.k"\nscale = 2.0'))
    with pytest.raises(ScenarioError, match=r"scale/offset only on a Real connection"):
        cosim.load_scenario(path)


def test_units_come_from_the_declared_types(c_fmus, tmp_path):
    comps = {"a": (c_fmus["Types"], 0.1, None), "b": (c_fmus["Types"], 0.1, None)}
    path = scenario(tmp_path, comps, [("a.y", "b.u")], ["a.y", "b.y"])
    with pytest.raises(ScenarioError) as exc:  # m/s into m without a conversion
        cosim.load_scenario(path)
    assert "m/s" in str(exc.value) and "\n" not in str(exc.value)
    path.write_text(path.read_text().replace('to = "b.u"', 'to = "b.u"\nscale = 0.5'))
    scn = cosim.load_scenario(path)
    assert scn.component("b").variables["u"].unit == "m" and scn.component("a").variables["y"].unit == "m/s"
    res = cosim.run(scn, out_dir=tmp_path / "out")
    assert res.units == {"time": "s", "a.y": "m/s", "b.y": "m/s"}
    header, rows = csv_rows(tmp_path / "out" / "signals.csv")
    assert header == ["time [s]", "a.y [m/s]", "b.y [m/s]"]
    assert rows[0][1:] == ["2.5", "2.5"]  # a.y = 2 * 1.25; b.u = 0.5 * 2.5; b.y = 2 * 1.25


@pytest.mark.parametrize("tables", [{"inputs": {"m": 7}}, {"parameters": {"mode_p": 0}}])
def test_an_enumeration_value_outside_its_items_is_refused_in_one_line(c_fmus, tmp_path, tables):
    path = scenario(tmp_path, {"ty": (c_fmus["Types"], 0.1, tables)}, [], ["ty.m_out"])
    name, value = next(iter(next(iter(tables.values())).items()))
    with pytest.raises(ScenarioError) as exc:  # at load, from the declared type's items
        cosim.load_scenario(path)
    msg = str(exc.value)
    assert "\n" not in msg and name in msg and str(value) in msg
    assert "expected one of the items of Enumeration variable" in msg and "(1 off, 2 slow, 3 fast)" in msg


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_multi_rate_typed_signals(c_fmus, tmp_path, coupling, stepping):
    # Counter at 0.02 s drives a Types at 0.01 s, which drives a Types at 0.02 s
    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.02, None), "fast": (c_fmus["Types"], 0.01, None),
                               "slow": (c_fmus["Types"], 0.02, None)},
                    [("cnt.n", "fast.k"), ("cnt.even", "fast.b"), ("fast.k_out", "slow.k")],
                    ["cnt.n", "cnt.even", "fast.k_out", "fast.b_out", "fast.count", "slow.k_out", "slow.count"],
                    base=0.01, stop=0.2)
    got = cosim.run(cosim.load_scenario(path), coupling=coupling).signals
    r = range(21)
    assert got["cnt.n"].tolist() == [j // 2 for j in r]  # held between its communication points
    assert got["cnt.even"].tolist() == [(j // 2) % 2 == 0 for j in r]
    assert got["fast.count"].tolist() == [10 + j for j in r]
    assert got["slow.count"].tolist() == [10 + j // 2 for j in r]
    n = got["cnt.n"].tolist()
    if coupling == "gauss-seidel":
        fast_in = [n[0]] + [n[j + (j % 2)] for j in r[1:]]  # the latest n, as for Reals
    else:
        fast_in = [n[0]] + [n[j - 1] for j in r[1:]]
    assert got["fast.k_out"].tolist() == [k + 1 for k in fast_in]
    assert got["fast.b_out"].tolist() == [not (k % 2 == 0) for k in fast_in]
    k = got["fast.k_out"].tolist()
    lag = 1 if coupling == "gauss-seidel" else 0
    assert got["slow.k_out"].tolist() == [k[0] + 1] * 2 + [k[(j - 2 - j % 2) + lag] + 1 for j in r[2:]]


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_real_with_a_conversion_and_typed_inputs_from_one_source(c_fmus, tmp_path, coupling, stepping):
    # b gets a Real (scaled) and Integer, Boolean, Enumeration inputs from a: no contiguous run
    path = scenario(tmp_path, {"cnt": (c_fmus["Counter"], 0.125, None), "a": (c_fmus["Types"], 0.125, None),
                               "b": (c_fmus["Types"], 0.125, None)},
                    [("cnt.t", "a.u"), ("cnt.n", "a.k"), ("cnt.even", "a.b"), ("a.k_out", "b.k"), ("a.y", "b.u"),
                     ("a.b_out", "b.b"), ("a.m_out", "b.m")],
                    ["cnt.t", "cnt.n", "a.y", "a.k_out", "b.y", "b.k_out", "b.b_out", "b.m_out"], base=0.125)
    text = path.read_text().replace('to = "a.u"', 'to = "a.u"\nscale = 1.0')
    path.write_text(text.replace('to = "b.u"', 'to = "b.u"\nscale = 0.5'))
    got = cosim.run(cosim.load_scenario(path), coupling=coupling).signals
    lag = 0 if coupling == "gauss-seidel" else 1
    t = [j * 0.125 for j in range(9)]
    assert got["cnt.t"].tolist() == t and got["cnt.n"].tolist() == list(range(9))
    a_in = [t[max(j - lag, 0)] for j in range(9)]
    assert got["a.y"].tolist() == [2 * u for u in a_in]  # gain 2
    assert got["b.y"].tolist() == [2 * 0.5 * got["a.y"][max(j - lag, 0)] for j in range(9)]
    assert got["b.k_out"].tolist() == [got["a.k_out"][max(j - lag, 0)] + 1 for j in range(9)]
    assert got["b.b_out"].tolist() == [got["cnt.n"][max(j - 2 * lag, 0)] % 2 == 0 for j in range(9)]
    assert got["b.m_out"].tolist() == [3] * 9  # a's m start (fast) passed on


def _metric(tmp_path, c, start_n, kind, window):
    path = scenario(tmp_path, {"cnt": (c["Counter"], 0.1, {"parameters": {"start_n": start_n}})}, [], ["cnt.n"])
    path.write_text(path.read_text() + f'[[metrics]]\nname = "m"\nkind = "{kind}"\nsignals = ["cnt.n"]\n'
                                       f"window = {window!r}\n")
    return cosim.run(cosim.load_scenario(path)).metrics["m"]


# Wrong today: the metrics square and take |.| of an Integer column in its int32 dtype, so
# rms of n = 100000..100010 is 37564.15 (n**2 wraps around) and max_abs of n = -2**31 is
# 2147483647 (abs(-2**31) wraps to -2**31); metrics.compute should work in float64.
def test_rms_of_an_integer_signal_does_not_overflow(c_fmus, tmp_path):
    want = math.sqrt(sum(float(n) ** 2 for n in range(100000, 100011)) / 11)
    assert math.isclose(_metric(tmp_path, c_fmus, 100000, "rms", [0.0, 1.0]), want, rel_tol=1e-12)


def test_max_abs_of_the_smallest_integer(c_fmus, tmp_path):
    assert _metric(tmp_path, c_fmus, -2 ** 31, "max_abs", [0.0, 0.1]) == 2.0 ** 31


def test_mean_and_rms_of_small_integers_and_booleans(c_fmus, tmp_path):
    assert _metric(tmp_path, c_fmus, 5, "mean", [0.0, 1.0]) == 10.0
    assert math.isclose(_metric(tmp_path, c_fmus, 5, "rms", [0.0, 1.0]),
                        math.sqrt(sum(n * n for n in range(5, 16)) / 11), rel_tol=1e-12)


def test_integer_events_export_through_the_schedule_and_agree_with_libcosim(c_fmus, tmp_path, fmu_dir):
    """An event on an Integer input becomes a Schedule Integer channel in the SSP; libcosim then
    runs the same rows as cosim (Jacobi)."""
    from cosim.interop.ssp import export_ssp

    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.125, {"inputs": {"k": 2}})}, (),
                    ["a.k_out", "a.y"], base=0.125, coupling="jacobi", events=[(0.5, {"a.k": 7}), (0.75, {"a.k": -3})])
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    ssp = export_ssp(scn, tmp_path / "x.ssp", fmu_dir=fmu_dir)
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert 'startConnector="i[1]"' in ssd
    lc = libcosim_typed(ssp, scn.n_steps, ["a.k_out", "a.y"])
    for k, row in enumerate(lc):
        assert row == list(got[k + 1].tolist()[1:]), k
    assert sorted({row[0] for row in lc}) == [-2, 3, 8]  # k_out = k + 1: all three values arrived
