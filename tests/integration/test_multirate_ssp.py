"""export-ssp of multi-rate systems and of Enumeration variables, and the issue-12
requirement: a multi-rate scenario run with ``--coupling jacobi`` equals libcosim on the
exported SSP, row for row.

A component slower than the base step gets its step as libcosim reads it (libcosim's
``ssp_parser.cpp``: ``ssd:Component/ssd:Annotations/ssc:Annotation[@type=
"com.opensimulationplatform"]/osp:StepSizeHint/@value``; ``fixed_step_algorithm`` steps
it every ``step / baseStepSize`` base steps).

Where libcosim's semantics differ from cosim's (measured below): libcosim passes an
output to an input only at the communication points the two components share, i.e.
every ``lcm(r_src, r_dst)`` base steps (``fixed_step_algorithm.cpp``:
``transfer_variables``: ``stepCounter % lcm(sdf, tdf) == 0``); cosim's Jacobi passes the
source's output published at t_j (its last communication point <= t_j) whenever the
destination steps. The two agree when one step divides the other (lcm = the larger),
and differ otherwise: Counter at 0.25 s driving a Feedthrough at 0.375 s (base 0.125 s,
lcm 0.75 s): at 0.75 s the Feedthrough shows 0.25 under cosim (the input it got at
0.375 s, Counter's output at 0.25 s) and 0.0 under libcosim (the input it got at 0 s).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import pytest

import cosim
from c_fmus import c_fmus  # noqa: F401  (the session fixture)
from cosim.interop.ssp import NS, export_ssp
from test_any_fmu import libcosim_typed, scenario

BASE, STOP = 0.125, 3.0
SIGNALS = ["cnt.t", "cnt.n", "ft.y"]


def _counter_to_feedthrough(tmp_path, c, counter_step, ft_step):
    return scenario(tmp_path, {"cnt": (c["Counter"], counter_step, None), "ft": (c["Feedthrough"], ft_step, None)},
                    [("cnt.t", "ft.u")], SIGNALS, base=BASE, stop=STOP, coupling="jacobi")


def _both(tmp_path, c, counter_step, ft_step):
    """cosim's Jacobi rows 1..n and libcosim's rows after steps 1..n (the same times)."""
    scn = cosim.load_scenario(_counter_to_feedthrough(tmp_path, c, counter_step, ft_step))
    got = cosim.run(scn).signals
    lc = libcosim_typed(export_ssp(scn, tmp_path / "x.ssp", fmu_dir=tmp_path), scn.n_steps, SIGNALS)
    return [list(row.tolist()[1:]) for row in got[1:]], lc, got["time"][1:].tolist()


@pytest.mark.parametrize("counter_step, ft_step", [(0.25, 0.125), (0.125, 0.25), (0.5, 0.125), (0.125, 0.375),
                                                   (0.25, 0.25)])
def test_multi_rate_jacobi_equals_libcosim_row_for_row(c_fmus, tmp_path, counter_step, ft_step):
    ours, lc, _ = _both(tmp_path, c_fmus, counter_step, ft_step)
    assert len(lc) == len(ours) == round(STOP / BASE)
    assert lc == ours  # every row, every column, exactly
    # row k + 1 (t = (k + 1) T) holds Counter.t at its last communication point <= t
    r = round(counter_step / BASE)
    assert [row[0] for row in ours] == [(k + 1) // r * r * BASE for k in range(len(ours))]


def _began(t, ft_step):
    """When the Feedthrough's step that produced its output shown at ``t`` began (the step
    ending at its last communication point <= t), or None before its first step ended."""
    k = math.floor(t / ft_step + 1e-9)
    return (k - 1) * ft_step if k >= 1 else None


def _lcm_rule(times, ft_step, counter_step, counter_at):
    """ft.y at each row when an output passes only every lcm of the two steps: the input
    of the Feedthrough's step is Counter's output at the last shared point <= its start."""
    lcm = BASE * math.lcm(round(ft_step / BASE), round(counter_step / BASE))
    out = []
    for t in times:
        began = _began(t, ft_step)
        out.append(0.0 if began is None else counter_at(math.floor(began / lcm + 1e-9) * lcm))
    return out


@pytest.mark.parametrize("counter_step, ft_step", [(0.25, 0.375), (0.375, 0.25)])
def test_steps_that_do_not_divide_each_other_differ_from_libcosim_as_its_lcm_rule_says(
        c_fmus, tmp_path, counter_step, ft_step):
    ours, lc, times = _both(tmp_path, c_fmus, counter_step, ft_step)
    assert [row[:2] for row in lc] == [row[:2] for row in ours]  # Counter itself: the same rows

    def counter_at(t):  # Counter.t at its last communication point <= t
        return math.floor(t / counter_step + 1e-9) * counter_step

    assert [row[2] for row in lc] == _lcm_rule(times, ft_step, counter_step, counter_at)
    # cosim: the input the Feedthrough got when its step began is Counter's output
    # published then (its last communication point <= that time)
    want = [0.0 if _began(t, ft_step) is None else counter_at(_began(t, ft_step)) for t in times]
    assert [row[2] for row in ours] == want
    differ = [k for k in range(len(lc)) if lc[k] != ours[k]]
    assert differ  # they do differ, at the rows the two rules tell apart
    if (counter_step, ft_step) == (0.25, 0.375):
        k = times.index(0.75)
        assert (ours[k][2], lc[k][2]) == (0.25, 0.0)


def _ssd(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("SystemStructure.ssd"))


def test_the_export_gives_a_slow_component_its_step_size_hint(c_fmus, tmp_path):
    scn = cosim.load_scenario(_counter_to_feedthrough(tmp_path, c_fmus, 0.375, 0.125))
    root = _ssd(export_ssp(scn, tmp_path / "x.ssp", fmu_dir=tmp_path))
    hints = {}
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        h = comp.find(f"ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint", NS)
        hints[comp.get("name")] = None if h is None else h.get("value")
    assert hints == {"cnt": "0.375", "ft": None}  # the base-step component needs none
    alg = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert alg.get("baseStepSize") == "0.125"


def test_enumerations_are_exported_as_integers(c_fmus, tmp_path):
    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.125, {"inputs": {"m": 1}, "parameters": {"mode_p": 3}}),
                               "b": (c_fmus["Types"], 0.125, None)},
                    [("a.m_out", "b.m")], ["b.m_out"], base=0.125, coupling="jacobi")
    root = _ssd(export_ssp(cosim.load_scenario(path), tmp_path / "x.ssp", fmu_dir=tmp_path))
    types = {}
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        for con in comp.iter(f"{{{NS['ssd']}}}Connector"):
            types[(comp.get("name"), con.get("name"))] = [e.tag.split("}")[1] for e in con]
        for p in comp.iter(f"{{{NS['ssv']}}}Parameter"):
            types[(comp.get("name"), p.get("name"))] = [(e.tag.split("}")[1], e.get("value")) for e in p]
    assert types[("a", "m_out")] == types[("b", "m")] == types[("b", "m_out")] == ["Integer"]
    assert types[("a", "mode_p")] == [("Integer", "3")] and types[("a", "m")] == [("Integer", "1")]


def test_libcosim_cannot_load_an_enumeration_connection(c_fmus, tmp_path):
    # libcosim (libcosimpy 0.0.6) ignores every FMI 2.0 Enumeration variable ("FMI 2.0
    # Enumeration variable type not supported, variable with name m_out will be ignored"),
    # so the connection names a variable it does not have, whatever SSP type is written
    path = scenario(tmp_path, {"a": (c_fmus["Types"], 0.125, None), "b": (c_fmus["Types"], 0.125, None)},
                    [("a.m_out", "b.m")], ["b.m_out"], base=0.125, coupling="jacobi")
    scn = cosim.load_scenario(path)
    with pytest.raises(AssertionError, match="returncode"):
        libcosim_typed(export_ssp(scn, tmp_path / "x.ssp", fmu_dir=tmp_path), scn.n_steps, ["b.k_out"])
