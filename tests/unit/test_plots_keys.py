"""The ``[[figures]]`` keys of issue 23 (line styles, markers, limits, reference lines,
legend, x-y panels, equal axes): each is checked at load with one line naming the key, and
drawing uses it (read back from matplotlib's objects, not from pixels)."""
import numpy as np
import pytest

from cosim.outputs import plots
from cosim.errors import ScenarioError
from cosim.engine.scenario import InputChecker

RECORDED = {"plant.x", "plant.y", "plant.v[1]", "plant.v[2]"}


def _spec(figure=None, panel=None):
    panel_table = {"signals": ["plant.x", "plant.y"], **(panel or {})}
    return {"name": "f", "panels": [panel_table], **(figure or {})}


def _check(spec):
    return plots.check_figure(spec, "figures[0]", RECORDED, InputChecker("s.toml"))


#: case -> (figure keys, panel keys, key named in the message, text in the message)
BAD = {
    "style_unknown": (None, {"styles": ["-", "wavy"]}, "figures[0].panels[0].styles", "got 'wavy'"),
    "styles_not_list": (None, {"styles": "--"}, "figures[0].panels[0].styles", "expected a list of strings"),
    "marker_unknown": (None, {"markers": ["Q"]}, "figures[0].panels[0].markers", "got 'Q'"),
    "ylim_one_number": (None, {"ylim": [1.0]}, "figures[0].panels[0].ylim", "expected [low, high]"),
    "ylim_decreasing": (None, {"ylim": [1.0, -1.0]}, "figures[0].panels[0].ylim", "expected low < high"),
    "xlim_string": (None, {"xlim": ["a", 1.0]}, "figures[0].panels[0].xlim", "expected a number"),
    "figure_xlim_nan": ({"xlim": [0.0, float("nan")]}, None, "figures[0].xlim", "expected a finite number"),
    "legend_unknown": (None, {"legend": "top"}, "figures[0].panels[0].legend", "got 'top'"),
    "legend_number": (None, {"legend": 3}, "figures[0].panels[0].legend", "expected a string"),
    "equal_string": (None, {"equal": "yes"}, "figures[0].panels[0].equal", "expected true or false"),
    "x_not_recorded": (None, {"x": "plant.z"}, "figures[0].panels[0].x", "'plant.z' is not recorded"),
    "x_list_not_recorded": (None, {"x": ["plant.x", "plant.v"]}, "figures[0].panels[0].x",
                            "'plant.v' is not recorded"),
    "lines_not_array": (None, {"lines": {"y": 1.0}}, "figures[0].panels[0].lines", "expected an array"),
    "line_no_label": (None, {"lines": [{"y": 1.0}]}, "figures[0].panels[0].lines[0].label",
                      "missing required key"),
    "line_both_axes": (None, {"lines": [{"x": 1.0, "y": 1.0, "label": "a"}]},
                       "figures[0].panels[0].lines[0]", "got x and y"),
    "line_neither": (None, {"lines": [{"label": "a"}]}, "figures[0].panels[0].lines[0]", "got neither"),
    "line_value_string": (None, {"lines": [{"y": "12", "label": "a"}]},
                          "figures[0].panels[0].lines[0].y", "expected a number"),
    "line_unknown_key": (None, {"lines": [{"y": 1.0, "label": "a", "color": "r"}]},
                         "figures[0].panels[0].lines[0].color", "unknown key"),
    "mark_labels_too_many": ({"marks": [30.0], "mark_labels": ["a", "b"]}, None,
                             "figures[0].mark_labels", "expected one label per mark (1), got 2"),
    "mark_labels_numbers": ({"marks": [30.0], "mark_labels": [1]}, None,
                            "figures[0].mark_labels", "expected a list of strings"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_figure_key_is_refused_in_one_line_naming_it(case):
    figure, panel, key, text = BAD[case]
    with pytest.raises(ScenarioError) as err:
        _check(_spec(figure, panel))
    message = str(err.value)
    assert "\n" not in message
    assert key in message and text in message, message


def test_every_new_key_together_is_accepted():
    spec = _spec({"marks": [0.5], "mark_labels": ["switch"], "xlim": [0.0, 1.0]},
                 {"styles": ["-", "--"], "markers": ["o", ""], "ylim": [-2.0, 2.0],
                  "legend": "outside", "equal": False,
                  "lines": [{"y": 1.5, "label": "limit"}, {"x": 0.25, "label": "event"}]})
    assert _check(spec) == spec


def _data():
    t = np.linspace(0.0, 1.0, 201)
    data = np.zeros(t.shape, dtype=[("time", float), ("plant.x", float), ("plant.y", float),
                                    ("plant.v[1]", float), ("plant.v[2]", float)])
    data["time"], data["plant.x"], data["plant.y"] = t, np.sin(t), np.sin(t)
    data["plant.v[1]"], data["plant.v[2]"] = np.cos(t), 2 * np.cos(t)
    return data


@pytest.fixture
def drawn():
    figures = []

    def _draw(spec):
        fig = plots.draw_figure(_data(), _check(spec))
        figures.append(fig)
        return fig.axes

    yield _draw
    for fig in figures:
        plots._mpl().close(fig)


def test_styles_and_markers_reach_the_lines(drawn):
    (ax,) = drawn(_spec(panel={"styles": ["-", "--"], "markers": ["", "o"]}))
    first, second = ax.get_lines()[:2]
    assert (first.get_linestyle(), first.get_marker()) == ("-", "None")
    assert (second.get_linestyle(), second.get_marker()) == ("--", "o")


def test_limits_are_the_axes_limits(drawn):
    (ax,) = drawn(_spec({"xlim": [0.2, 0.8]}, {"ylim": [-3.0, 4.0]}))
    assert ax.get_xlim() == pytest.approx((0.2, 0.8))
    assert ax.get_ylim() == pytest.approx((-3.0, 4.0))


def test_a_panel_xlim_zooms_that_panel_only(drawn):
    spec = _spec(panel={"xlim": [0.0, 0.1]})
    spec["panels"].append({"signals": ["plant.x"]})
    zoomed, whole = drawn(spec)
    assert zoomed.get_xlim() == pytest.approx((0.0, 0.1))
    assert whole.get_xlim()[1] >= 1.0


def test_reference_lines_and_marks_are_drawn_with_their_labels(drawn):
    (ax,) = drawn(_spec({"marks": [0.5], "mark_labels": ["LESO on"]},
                        {"lines": [{"y": 12.0, "label": "+12 V limit"}, {"x": 0.3, "label": "event"}]}))
    by_label = {line.get_label(): line for line in ax.get_lines()}
    assert list(by_label["+12 V limit"].get_ydata()) == [12.0, 12.0]
    assert list(by_label["event"].get_xdata()) == [0.3, 0.3]
    assert list(by_label["LESO on"].get_xdata()) == [0.5, 0.5]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"+12 V limit", "event", "LESO on"} <= set(legend)


def test_an_unlabelled_mark_stays_out_of_the_legend(drawn):
    (ax,) = drawn(_spec({"marks": [0.5]}))
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["plant.x", "plant.y"]


@pytest.mark.parametrize("where, outside", [("outside", True), ("upper left", False)])
def test_legend_location(drawn, where, outside):
    (ax,) = drawn(_spec(panel={"legend": where}))
    fig = ax.figure
    fig.canvas.draw()
    box = ax.get_legend().get_window_extent()
    assert (box.x0 >= ax.get_window_extent().x1) == outside


def test_no_legend(drawn):
    (ax,) = drawn(_spec(panel={"legend": "none"}))
    assert ax.get_legend() is None


def test_an_xy_panel_plots_against_its_signals_with_equal_axes(drawn):
    (ax,) = drawn(_spec(panel={"signals": ["plant.v[2]", "plant.y"], "x": ["plant.v[1]", "plant.x"],
                               "equal": True}))
    data = _data()
    first, second = ax.get_lines()[:2]
    assert np.array_equal(first.get_xdata(), data["plant.v[1]"])
    assert np.array_equal(second.get_xdata(), data["plant.x"])
    assert ax.get_aspect() == 1.0


def test_the_saved_figure_is_the_drawn_one(tmp_path):
    spec = _check(_spec(panel={"styles": ["-", ":"], "lines": [{"y": 0.5, "label": "half"}]}))
    plots.plot_figure(_data(), spec, tmp_path / "a.png")
    with plots.quiet_drawing():
        plots._plot_figure(plots._mpl(), _data(), spec, tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_overlay_options_reach_the_axes(tmp_path, monkeypatch):
    saved = []
    plt = plots._mpl()
    monkeypatch.setattr(plt, "close", saved.append)
    t = np.linspace(0.0, 1.0, 11)
    plots.overlay([("a", t, t), ("b", t, t, {"linestyle": "--", "marker": "o"})], tmp_path / "o.png",
                  title="o", ylabel="y [m]", marks=(0.5,),
                  options={"mark_labels": ["switch"], "lines": [("y", 0.9, "limit")],
                           "ylim": (-1.0, 2.0), "equal": True, "legend": "outside"})
    (ax,) = saved[0].axes
    by_label = {line.get_label(): line for line in ax.get_lines()}
    assert by_label["b"].get_linestyle() == "--" and by_label["b"].get_marker() == "o"
    assert list(by_label["limit"].get_ydata()) == [0.9, 0.9]
    assert list(by_label["switch"].get_xdata()) == [0.5, 0.5]
    assert ax.get_aspect() == 1.0
    assert (tmp_path / "o.png").stat().st_size > 0


def test_two_marks_do_not_look_alike(drawn):
    (ax,) = drawn(_spec({"marks": [0.2, 0.6], "mark_labels": ["start", "end"]}))
    by_label = {line.get_label(): line for line in ax.get_lines()}
    assert by_label["start"].get_linestyle() != by_label["end"].get_linestyle()
