"""String variables (issue 12) on the Types C test FMU: parameters, inputs, events,
connections and recording, against fmpy and libcosim.

Types' String output ``s_out = s + "#" + steps done`` is a new string at every
``fmi2GetString``, the previous one freed (``tests/integration/c_fmus/README.md``), so the
values below hold only if the master copies a String the moment it gets it.

What the tools can compare:

* fmpy's ``simulate_fmu`` does not record String outputs (it leaves them out of its
  result); the String values are read with ``fmu.getString`` in its ``step_finished``
  callback, the Integer ``s_len = strlen(s)`` from its result;
* libcosim connects and observes Strings: a String connection agrees with it exactly.
"""
from __future__ import annotations

import csv

import numpy as np
import pytest

import cosim
from c_fmus import c_fmus  # noqa: F401  (the session fixture)
from cosim.errors import ScenarioError
from test_any_fmu import libcosim_typed, run_cli, scenario

S_OUT_VR = 18  # Types.s_out


def _string_chain(tmp_path, c, coupling=None, base=0.1, stop=1.0):
    """a.s_out -> b.s; a.s = "x,y" until 0.5 s, then 'q"uote' (an event)."""
    return scenario(tmp_path, {"a": (c["Types"], base, {"inputs": {"s": "x,y"}, "parameters": {"label": "lab"}}),
                               "b": (c["Types"], base, None)},
                    [("a.s_out", "b.s")], ["a.s_out", "b.s_out", "b.s_len", "a.count"], coupling=coupling,
                    base=base, stop=stop, events=[(0.5, {"a.s": 'q"uote'})])


def _expected(coupling, n=11):
    """a.s_out and b.s_out at t_j = 0.1 j: the event sets a.s at t = 0.5 s, before a's step
    there, so a's outputs show it from t = 0.6 s (j = 6); b reads a's latest output
    (Gauss-Seidel) or the one a published at t_j (Jacobi, one step older)."""
    a = [f"{'x,y' if j < 6 else 'q' + chr(34) + 'uote'}#{j}" for j in range(n)]
    if coupling == "gauss-seidel":
        seen = a  # b's input after a's step at t_{j-1}: a.s_out(t_j)
    else:
        seen = [a[0]] + a[:-1]
    return a, [f"{seen[j]}#{j}" for j in range(n)]


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_a_string_connection_under_both_couplings(c_fmus, tmp_path, coupling, capsys):
    path = _string_chain(tmp_path, c_fmus, coupling)
    res = cosim.run(cosim.load_scenario(path), out_dir=tmp_path / "out")
    a, b = _expected(coupling)
    sig = res.signals
    assert sig.dtype["a.s_out"].kind == "U" and sig.dtype["b.s_len"] == np.int32
    assert sig["a.s_out"].tolist() == a
    assert sig["b.s_out"].tolist() == b
    # row j: b.s is the value b got before its step at t_{j-1}; from row 0 (initialisation)
    assert sig["b.s_len"].tolist()[:2] == [len(a[0])] * 2
    # signals.csv: the text, quoted as the csv module quotes it
    text = (tmp_path / "out" / "signals.csv").read_text()
    assert text.splitlines()[1] == '0.0,"x,y#0","x,y#0#0",5,10'
    assert '"q""uote#6"' in text and '"q""uote#5"' not in text
    rows = list(csv.reader(text.splitlines()))
    assert [r[1] for r in rows[1:]] == a and [r[2] for r in rows[1:]] == b
    back = cosim.read_signals(tmp_path / "out" / "signals.csv")
    assert back.dtype == sig.dtype and back.tolist() == sig.tolist()


def test_strings_through_the_cli_in_parameters_inputs_and_events(c_fmus, tmp_path, fmu_dir, capsys):
    path = _string_chain(tmp_path, c_fmus)
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert (code, err) == (0, "")
    rows = list(csv.reader((tmp_path / "out" / "signals.csv").read_text().splitlines()))
    assert rows[0][1:3] == ["a.s_out", "b.s_out"]
    assert [r[1] for r in rows[1:]] == _expected("gauss-seidel")[0]


def test_types_alone_string_output_equals_fmpys(c_fmus, tmp_path):
    from fmpy import simulate_fmu

    path = scenario(tmp_path, {"ty": (c_fmus["Types"], 0.1, {"inputs": {"s": "hello, world"}})}, [],
                    ["ty.s_out", "ty.s_len"], events=[(0.5, {"ty.s": "ab"})])
    got = cosim.run(cosim.load_scenario(path)).signals
    strings = []

    def step_finished(time, recorder):  # fmpy records no String: read it after each step
        strings.append(recorder.fmu.getString([S_OUT_VR])[0].decode())
        return True

    # (fmpy's input= takes no String: fmpy runs up to the event, from the start value)
    ref = simulate_fmu(str(c_fmus["Types"]), stop_time=0.5, step_size=0.1, output_interval=0.1, timeout=30,
                       start_values={"s": "hello, world"}, step_finished=step_finished)
    assert ref["s_len"].tolist() == got["ty.s_len"].tolist()[:6] == [12] * 6
    assert strings == got["ty.s_out"].tolist()[1:6]  # after each of fmpy's steps up to the event
    assert got["ty.s_out"].tolist() == [f"hello, world#{j}" for j in range(6)] + [f"ab#{j}" for j in range(6, 11)]


def test_a_string_connection_agrees_with_libcosim(c_fmus, tmp_path):
    from cosim.interop.ssp import export_ssp

    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.125, {"inputs": {"s": "x,y"}}),
                               "b": (c_fmus["Types"], 0.125, None)},
                    [("a.s_out", "b.s")], ["a.s_out", "b.s_out", "b.s_len"], base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    got = cosim.run(scn).signals
    lc = libcosim_typed(export_ssp(scn, tmp_path / "x.ssp", fmu_dir=tmp_path), scn.n_steps,
                        ["a.s_out", "b.s_out", "b.s_len"])
    assert len(lc) == 8
    for k, row in enumerate(lc):  # libcosim's row k: after step k, cosim's row k + 1
        assert row == list(got[k + 1].tolist()[1:]), k
    assert lc[0] == ["x,y#1", "x,y#0#1", 5]


@pytest.mark.parametrize("kind", ["mean", "rms"])
def test_a_metric_on_a_string_signal_is_refused_at_load(c_fmus, tmp_path, kind):
    path = _string_chain(tmp_path, c_fmus)
    text = path.read_text() + (f'[[metrics]]\nname = "m"\nkind = "{kind}"\nsignals = ["a.s_out"]\n'
                               'window = [0.0, 1.0]\n')
    path.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        cosim.load_scenario(path)
    assert "a.s_out" in str(exc.value) and "\n" not in str(exc.value)


def test_a_connection_from_string_to_integer_is_refused(c_fmus, tmp_path, fmu_dir, capsys):
    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.1, None), "b": (c_fmus["Types"], 0.1, None)},
                    [("a.s_out", "b.k")], ["b.k_out"])
    code, out, err = run_cli(capsys, path, tmp_path / "out", fmu_dir)
    assert code == 2 and err.count("\n") == 1 and "String" in err and "Integer" in err
    assert not (tmp_path / "out").exists()
