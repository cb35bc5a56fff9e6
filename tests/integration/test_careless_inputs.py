"""What a careless user typed, found by a probe: each case is accepted as meant or refused
with one line ``cosim: error: FILE: KEY: expected ...`` (exit code 2), no traceback,
nothing written. Through ``cosim.cli.main`` in this process where the CLI shows it."""
from __future__ import annotations

import json
import os
import stat
import warnings
import zipfile

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.engine.scenario import MAX_TOML_DEPTH, InputChecker, _is_path_name, parse_toml, read_input_file
from conftest import AUV_CONNECTIONS

BASE = """
[experiment]
start = 0.0
stop = 0.1
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"

[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS + """
[recording]
signals = ["plant.xi_true", "controller.tau"]
"""

#: one component and no connections (every input of the AUV plant has a start value)
LONE = """
[experiment]
stop = 0.1
base_step = 0.01

[components.plant]
fmu = "AuvPlant"

[recording]
signals = ["plant.xi_true"]
"""

SWEEP = """
[sweep]
name = "sw"
metrics = ["peak"]

[sweep.series]
one = "{scenario}"

[[parameters]]
target = "controller.omega_o"
values = [1.0, 2.0]
"""

PEAK = '\n[[metrics]]\nname = "peak"\nkind = "max_abs"\nsignals = ["plant.xi_true[1]"]\nwindow = [0.0, 0.1]\n'


def cli(args, capsys):
    """``cosim ARGS`` in this process: (exit code, stdout, stderr lines)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def refused_by_cli(verb_args, path, key, capsys):
    """Run ``cosim VERB_ARGS``: exit code 2, one line naming ``path`` and ``key``; the line."""
    code, _, err = cli(verb_args, capsys)
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith(f"cosim: error: {path}: {key}: "), err[0]
    assert "Traceback" not in err[0]
    return err[0]


def run_refused(path, key, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    line = refused_by_cli(["run", path, "--out", out, "--fmu-dir", fmu_dir], path, key, capsys)
    assert not out.exists()
    return line.split(f"{path}: {key}: ", 1)[1]


def run_ok(path, fmu_dir, tmp_path, capsys, *extra):
    out = tmp_path / "out"
    code, _, err = cli(["run", path, "--out", out, "--fmu-dir", fmu_dir, *extra], capsys)
    assert code == 0, err
    return out


# --------------------------------------------------------------------------- B2: byte-order mark

def test_a_scenario_with_a_byte_order_mark_runs(fmu_dir, tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (BASE + PEAK).encode())
    out = run_ok(path, fmu_dir, tmp_path, capsys, "--no-figures")
    assert json.loads((out / "metrics.json").read_text())["peak"] > 0
    assert read_input_file(path, InputChecker(path))[:1] == b"\n"  # the mark is stripped


def test_a_sweep_file_with_a_byte_order_mark_loads(fmu_dir, tmp_path):
    from cosim.sweep.sweeps import load_sweep

    scenario = tmp_path / "scn.toml"
    scenario.write_bytes(b"\xef\xbb\xbf" + (BASE + PEAK).encode())
    sw = tmp_path / "sw.toml"
    sw.write_bytes(b"\xef\xbb\xbf" + SWEEP.format(scenario=scenario).encode())
    sweep = load_sweep(sw, fmu_dir=fmu_dir)
    assert sweep.name == "sw" and sweep.metrics == ("peak",)


def test_a_byte_order_mark_alone_is_only_stripped_at_the_start(tmp_path):
    path = tmp_path / "mid.toml"
    path.write_bytes(b'x = "a"\n\xef\xbb\xbfy = 1\n')
    chk = InputChecker(path)
    with pytest.raises(ScenarioError) as info:
        parse_toml(read_input_file(path, chk), chk)
    assert info.value.expected.startswith("malformed TOML: ")


# --------------------------------------------------------------------------- B3: step and run length
# (a step that does not divide the run: test_scenario_validation.py, step_not_dividing_the_run)

def test_a_step_that_divides_the_run_loads(fmu_dir, write_scenario):
    text = BASE.replace("stop = 0.1", "stop = 1.0").replace('fmu = "AuvPlant"', 'fmu = "AuvPlant"\nstep = 0.05')
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    assert scn.component("plant").ratio == 5 and scn.n_steps == 100


# --------------------------------------------------------------------------- B6: metric specs

X1, X2 = '"plant.xi_true[1]"', '"plant.xi_true[2]"'

#: kind -> the keys of a valid spec besides name, kind and signals
KINDS = {
    "max_abs": "",
    "rms": "",
    "mean": "",
    "peak_to_peak": "",
    "saturation_fraction": "limit = 1.0",
    "settling_time": "reference = 0.0\ntolerance = 0.1\nsince = 0.0",
    "error_rms": f"reference = [{X2}]",
    "error_convergence_time": f"reference = [{X2}]\nsince = 0.0",
    "cpe": f"reference = [{X1}, {X2}]\nrectangle = [0.0, 0.0, 1.0, 1.0]",
    "polar_error": f"reference = [{X1}, {X2}]\ncentre = [0.0, 0.0]",
}


def metric(kind, signals, extra=None, window="[0.0, 0.1]"):
    extra = KINDS.get(kind, "") if extra is None else extra
    return f'\n[[metrics]]\nname = "m"\nkind = "{kind}"\n{signals}\n{extra}\nwindow = {window}\n'


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_metric_without_signals_is_refused_at_load(kind, fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(BASE + metric(kind, "signals = []"))
    assert run_refused(path, "metrics[0].signals", fmu_dir, tmp_path, capsys) == "expected at least one signal"


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_of_the_table_loads_and_computes(kind, fmu_dir, write_scenario, tmp_path, capsys):
    """The valid specs the refusals above start from run and give a value."""
    signals = f"signals = [{X1}, {X2}]" if kind in ("cpe", "polar_error") else f"signals = [{X1}]"
    out = run_ok(write_scenario(BASE + metric(kind, signals)), fmu_dir, tmp_path, capsys, "--no-figures")
    assert "m" in json.loads((out / "metrics.json").read_text())


@pytest.mark.parametrize("kind, extra, key, message", [
    ("settling_time", "reference = []\ntolerance = 0.1\nsince = 0.0", "metrics[0].reference",
     "expected at least one signal"),
    ("settling_time", f"reference = [{X1}, {X2}]\ntolerance = 0.1\nsince = 0.0", "metrics[0].reference",
     "expected one reference per signal (1), got 2"),
    ("settling_time", "reference = 0.0\ntolerance = 0.0\nsince = 0.0", "metrics[0].tolerance",
     "expected a positive number, got 0.0"),
    ("error_rms", "reference = []", "metrics[0].reference", "expected at least one signal"),
    ("cpe", "reference = []\nrectangle = [0.0, 0.0, 1.0, 1.0]", "metrics[0].reference",
     "expected at least one signal"),
])
def test_other_metric_specs_that_failed_after_the_run_are_refused(kind, extra, key, message, fmu_dir,
                                                                  write_scenario, tmp_path, capsys):
    signals = f"signals = [{X1}, {X2}]" if kind == "cpe" else f"signals = [{X1}]"
    path = write_scenario(BASE + metric(kind, signals, extra))
    assert run_refused(path, key, fmu_dir, tmp_path, capsys) == message


LAG = 'signal = "plant.xi_true[1]"\n{reference}\nmax_lag = 0.05'


@pytest.mark.parametrize("reference, message", [
    ("reference = 0.0", "expected a string, got float 0.0"),
    (f"reference = [{X2}]", "expected a string, got list ['plant.xi_true[2]']"),
    ('reference = "plant.xi_true"',
     "expected a recorded scalar signal, 'plant.xi_true' is a vector: name its elements, e.g. 'plant.xi_true[1]'"),
])
def test_a_lag_reference_must_be_one_recorded_signal(reference, message, fmu_dir, write_scenario, tmp_path,
                                                     capsys):
    path = write_scenario(BASE + metric("lag", LAG.format(reference=reference), ""))
    assert run_refused(path, "metrics[0].reference", fmu_dir, tmp_path, capsys) == message


# --------------------------------------------------------------------------- B7: vectors in metrics

def test_vector_names_in_metric_signal_lists_expand_to_their_elements(fmu_dir, write_scenario, tmp_path, capsys):
    """As in [recording] and [[figures]]: 'plant.xi_true' is plant.xi_true[1], [2], [3]."""
    metrics = "".join(
        f'\n[[metrics]]\nname = "{name}"\nkind = "{kind}"\nsignals = {signals}\nwindow = [0.0, 0.1]\n{extra}'
        for name, kind, signals, extra in [
            ("peak_vector", "max_abs", '["plant.xi_true"]', ""),
            ("rms_vector", "rms", '["plant.xi_true"]', ""),
            ("mixed", "max_abs", '["controller.tau[1]", "plant.xi_true"]', ""),
            ("settle_vector", "settling_time", '["plant.xi_true"]',
             'reference = ["plant.xi_true"]\ntolerance = 0.1\nsince = 0.0\n'),
        ] + [(f"peak_{i}", "max_abs", f'["plant.xi_true[{i}]"]', "") for i in (1, 2, 3)]
        + [(f"rms_{i}", "rms", f'["plant.xi_true[{i}]"]', "") for i in (1, 2, 3)]
        + [("peak_tau", "max_abs", '["controller.tau[1]"]', "")])
    path = write_scenario(BASE + metrics)
    scn = cosim.load_scenario(path, fmu_dir=fmu_dir)
    assert scn.metrics[0]["signals"] == ["plant.xi_true[1]", "plant.xi_true[2]", "plant.xi_true[3]"]
    out = run_ok(path, fmu_dir, tmp_path, capsys, "--no-figures")
    m = json.loads((out / "metrics.json").read_text())
    assert m["peak_vector"] == max(m["peak_1"], m["peak_2"], m["peak_3"]) > 0
    assert m["rms_vector"] == [m["rms_1"], m["rms_2"], m["rms_3"]]
    assert m["mixed"] == max(m["peak_tau"], m["peak_vector"])
    assert m["settle_vector"] == 0.0  # each element against itself


def test_a_partly_recorded_vector_stands_for_its_recorded_elements(fmu_dir, write_scenario):
    text = BASE.replace('signals = ["plant.xi_true", "controller.tau"]',
                        'signals = ["plant.xi_true[3]", "plant.xi_true[1]"]')
    scn = cosim.load_scenario(write_scenario(text + metric("max_abs", 'signals = ["plant.xi_true"]')),
                              fmu_dir=fmu_dir)
    assert scn.metrics[0]["signals"] == ["plant.xi_true[1]", "plant.xi_true[3]"]


def test_a_vector_where_one_signal_is_taken_is_refused(fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(BASE + metric("lag", 'signal = "plant.xi_true"\nreference = "plant.xi_true[2]"\n'
                                               "max_lag = 0.05", ""))
    assert run_refused(path, "metrics[0].signal", fmu_dir, tmp_path, capsys) == (
        "expected a recorded scalar signal, 'plant.xi_true' is a vector: name its elements, e.g. 'plant.xi_true[1]'")


def test_an_unrecorded_vector_is_still_not_recorded(fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(BASE + metric("max_abs", 'signals = ["plant.omega_true"]'))
    assert run_refused(path, "metrics[0].signals", fmu_dir, tmp_path, capsys) == (
        "expected a recorded signal, 'plant.omega_true' is not recorded")


# --------------------------------------------------------------------------- B8: deep nesting

DEEP = {
    "arrays": "x = " + "[" * 20000 + "]" * 20000 + "\n",
    "inline_tables": "x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n",
    "dotted_key": "x" + ".a" * 20000 + " = 1\n",
    "table_header": "[x" + ".a" * 20000 + "]\n",
    "just_too_deep": "x = " + "[" * MAX_TOML_DEPTH + "]" * MAX_TOML_DEPTH + "\n",
}


@pytest.mark.parametrize("case", sorted(DEEP))
def test_a_scenario_nested_too_deeply_is_one_line(case, fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(DEEP[case] + BASE)
    out = tmp_path / "out"
    code, _, err = cli(["run", path, "--out", out, "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and err == [f"cosim: error: {path}: malformed TOML: nested too deeply"], err[:3]
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(DEEP))
def test_parse_toml_refuses_a_sweep_nested_too_deeply(case, tmp_path):
    """``parse_toml`` is what a sweep file is read with too."""
    path = tmp_path / "sw.toml"
    path.write_text(DEEP[case] + SWEEP.format(scenario="x.toml"))
    chk = InputChecker(path)
    with pytest.raises(ScenarioError) as info:
        parse_toml(read_input_file(path, chk, "sweep"), chk)
    assert str(info.value) == f"{path}: malformed TOML: nested too deeply"


def test_parse_toml_reads_what_is_nested_as_deep_as_allowed(tmp_path):
    depth = MAX_TOML_DEPTH - 1  # the document itself is one level
    doc = parse_toml(("x = " + "[" * depth + "]" * depth).encode(), InputChecker(tmp_path / "f.toml"))
    for _ in range(depth):
        (doc,) = doc.values() if isinstance(doc, dict) else doc
    assert doc == []


def test_parse_toml_errors_are_one_line(tmp_path):
    chk = InputChecker(tmp_path / "f.toml")
    for raw, start in [(b"x = = 1", "malformed TOML: "), (b"x = \xff", "malformed TOML: "),
                       (b"x = " + b"9" * 5000, "malformed TOML: ")]:
        with pytest.raises(ScenarioError) as info:
            parse_toml(raw, chk)
        assert info.value.expected.startswith(start) and "\n" not in str(info.value)
    assert parse_toml(b"\xef\xbb\xbfx = 1", chk) == {"x": 1}


# --------------------------------------------------------------------------- B21: names and newlines

@pytest.mark.parametrize("name", ["sw\n", "sw\r\n", "a\nb", "\nsw"])
def test_a_file_name_with_a_line_break_is_refused(name, tmp_path):
    assert not _is_path_name(name)
    with pytest.raises(ScenarioError):
        InputChecker(tmp_path / "f.toml").path_name(name, "sweep.name")


def test_name_patterns_match_the_whole_text():
    from cosim.engine import scenario

    assert scenario._NAME_RE.fullmatch("plant") and not scenario._NAME_RE.fullmatch("plant\n")
    assert _is_path_name("sw") and _is_path_name("a" * 100) and not _is_path_name("a" * 100 + "\n")


def test_a_sweep_name_with_a_trailing_newline_is_refused(fmu_dir, tmp_path):
    from cosim.sweep.sweeps import load_sweep

    scenario = tmp_path / "scn.toml"
    scenario.write_text(BASE + PEAK)
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP.format(scenario=scenario).replace('name = "sw"', 'name = "sw\\n"'))
    with pytest.raises(ScenarioError) as info:
        load_sweep(sw, fmu_dir=fmu_dir)
    assert info.value.key == "sweep.name" and info.value.expected.startswith("expected a file name")


def test_an_fmu_class_with_a_trailing_newline_is_refused(fmu_dir, tmp_path):
    from cosim.engine.scenario import _locate_fmu

    chk = InputChecker(tmp_path / "f.toml")
    with pytest.raises(ScenarioError) as info:
        _locate_fmu("AuvPlant\n", tmp_path / "f.toml", fmu_dir, chk, "components.plant.fmu")
    assert "expected an FMU class name" in info.value.expected


# --------------------------------------------------------------------------- export-ssp

def export(path, out, fmu_dir, capsys):
    return cli(["export-ssp", path, "--out", out, "--fmu-dir", fmu_dir], capsys)


def test_export_without_connections_omits_the_element_and_is_schema_valid(fmu_dir, write_scenario, tmp_path,
                                                                          capsys):
    from cosim.interop.ssp import validate_ssd

    path = write_scenario(LONE)
    out = tmp_path / "lone.ssp"
    code, stdout, err = export(path, out, fmu_dir, capsys)
    assert code == 0, err
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd")
    assert b"Connections" not in ssd
    assert validate_ssd(ssd) == []


def test_export_with_connections_keeps_them(fmu_dir, write_scenario, tmp_path, capsys):
    out = tmp_path / "base.ssp"
    assert export(write_scenario(BASE), out, fmu_dir, capsys)[0] == 0
    with zipfile.ZipFile(out) as z:
        assert z.read("SystemStructure.ssd").count(b"<ssd:Connection ") == 9


def test_export_to_an_unwritable_place_names_the_out_path(fmu_dir, write_scenario, capsys):
    path = write_scenario(LONE)
    code, _, err = export(path, "/proc/x.ssp", fmu_dir, capsys)
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("cosim: error: /proc/x.ssp: "), err[0]
    assert ".tmp" not in err[0] and "Traceback" not in err[0]


def events(n):
    """``n`` events at 0.01, 0.02, ... s switching the LESO on and off."""
    return "".join(f'\n[[events]]\nat = {0.01 * (i + 1):.2f}\nset = {{ "controller.leso_on" = {str(i % 2 == 0).lower()} }}\n'
                   for i in range(n))


def test_export_with_more_events_than_the_schedule_holds_is_bad_input(fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(BASE.replace("stop = 0.1", "stop = 0.2") + events(17))
    out = tmp_path / "many.ssp"
    line = refused_by_cli(["export-ssp", path, "--out", out, "--fmu-dir", fmu_dir], path, "events", capsys)
    assert line.endswith(": events: expected at most 16 event values for export-ssp (the Schedule "
                         "component's limit; each variable an event sets counts once), got 17"), line
    assert not out.exists() and os.listdir(tmp_path) == ["scenario.toml"]
    ok = tmp_path / "sixteen.ssp"
    path.write_text(BASE.replace("stop = 0.1", "stop = 0.2") + events(16))
    assert export(path, ok, fmu_dir, capsys)[0] == 0 and ok.is_file()


def test_export_with_events_on_more_inputs_than_the_schedule_has_is_bad_input(fmu_dir, write_scenario, tmp_path,
                                                                            capsys):
    refs = ["plant.tau[1]", "plant.tau[2]", "plant.tau[3]", "plant.d_ext[1]", "plant.d_ext[2]"]
    path = write_scenario(LONE + "".join(f'\n[[events]]\nat = 0.05\nset = {{ "{r}" = 1.0 }}\n' for r in refs))
    out = tmp_path / "five.ssp"
    line = refused_by_cli(["export-ssp", path, "--out", out, "--fmu-dir", fmu_dir], path, "events", capsys)
    assert line.endswith(": events: expected events on at most 4 Real inputs for export-ssp (the Schedule "
                         "component's limit), got 5"), line
    assert not out.exists()


def test_export_of_a_multi_rate_scenario_names_the_slow_step(fmu_dir, write_scenario, tmp_path, capsys):
    # (issue 12: exported with libcosim's per-component osp:StepSizeHint, see test_multirate_ssp.py)
    import zipfile

    from cosim.cli import main

    path = write_scenario(BASE.replace('fmu = "AuvPlant"', 'fmu = "AuvPlant"\nstep = 0.02'))
    out = tmp_path / "multi.ssp"
    assert main(["export-ssp", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 0
    capsys.readouterr()
    ssd = zipfile.ZipFile(out).read("SystemStructure.ssd").decode()
    assert ssd.count("<osp:StepSizeHint") == 1 and 'value="0.02"' in ssd


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_the_archive_gets_the_mode_of_a_new_file(umask, mode, fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(LONE)
    out = tmp_path / "lone.ssp"
    old = os.umask(umask)
    try:
        assert export(path, out, fmu_dir, capsys)[0] == 0
        assert stat.S_IMODE(out.stat().st_mode) == mode
        assert export(path, out, fmu_dir, capsys)[0] == 0  # replacing its own archive
        assert stat.S_IMODE(out.stat().st_mode) == mode
    finally:
        os.umask(old)
    assert sorted(os.listdir(tmp_path)) == ["lone.ssp", "scenario.toml"]  # no temporary left


# --------------------------------------------------------------------------- B30: plot warnings

def careless_figure():
    t = np.linspace(0.0, 1.0, 11)
    long = "c" * 5000 + ".y"
    data = np.zeros(t.shape, dtype=[("time", float), (long, float), ("plant.x", float)])
    data["time"], data[long], data["plant.x"] = t, np.sin(t), np.cos(t)
    spec = {"name": "f", "title": "attitude \U0001F600", "marks": [0.5],
            "panels": [{"signals": [long, "plant.x"], "labels": [long, "\U0001F680 rocket"],
                        "ylabel": "\U0001F4A5"}]}
    return data, spec


def test_drawing_prints_no_matplotlib_warnings_and_draws_the_same(tmp_path):
    from cosim.outputs import plots

    data, spec = careless_figure()
    with warnings.catch_warnings(record=True) as loud:
        warnings.simplefilter("always")
        plots._plot_figure(plots._mpl(), data, spec, tmp_path / "loud.png")
    assert loud, "the careless figure no longer makes matplotlib warn: the test proves nothing"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plots.plot_figure(data, spec, tmp_path / "quiet.png")
        plots.overlay([("\U0001F600" + "s" * 5000, data["time"], data["plant.x"])], tmp_path / "o.png",
                      title="\U0001F600", ylabel="y")
    assert [str(w.message) for w in caught] == []
    assert (tmp_path / "quiet.png").read_bytes() == (tmp_path / "loud.png").read_bytes()
    assert (tmp_path / "o.png").stat().st_size > 0
    # the filters are restored after drawing
    with warnings.catch_warnings(record=True) as after:
        warnings.simplefilter("always")
        warnings.warn("still shown", UserWarning)
    assert len(after) == 1


def test_a_run_with_careless_figure_text_warns_nothing(fmu_dir, write_scenario, tmp_path, capsys):
    long = "p" * 5000
    text = (BASE.replace("[components.plant]", f"[components.{long}]").replace('"plant.', f'"{long}.')
            + f'\n[[figures]]\nname = "f"\ntitle = "\U0001F600"\n[[figures.panels]]\n'
              f'signals = ["{long}.xi_true"]\nlabels = ["\U0001F680", "b", "c"]\n')
    path = write_scenario(text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = run_ok(path, fmu_dir, tmp_path, capsys)
    assert [str(w.message) for w in caught] == []
    assert (out / "f.png").is_file()
