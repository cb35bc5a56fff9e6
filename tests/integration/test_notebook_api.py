"""The API for notebooks: RunResult.to_pandas(), a short repr, dir(cosim), __version__ and
``cosim --version``; a metric without a value says why."""
from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata

import numpy as np
import pytest

import cosim
from cosim.cli import main

LOOP = """
[experiment]
name = "motor"
stop = 0.2
base_step = 0.001

[components.controller]
fmu = "LinearADRC"
parameters = {{ order = {order}, b0 = {b0}, omega_c = 40.0, k_eso = 5.0, Ts = 0.001, u_min = -24.0, u_max = 24.0 }}
inputs = {{ r = 200.0 }}

[components.plant]
fmu = "DCMotor"

[[connections]]
from = "plant.omega"
to = "controller.y"
[[connections]]
from = "controller.u"
to = "plant.V"

[recording]
signals = ["plant.omega", "plant.i", "controller.u"]

[[metrics]]
name = "settling_s"
kind = "settling_time"
signals = ["plant.omega"]
reference = 200.0
tolerance = 0.02
relative = true
since = 0.0
window = [0.0, 0.2]
"""


@pytest.fixture(scope="module")
def result(fmu_dir, tmp_path_factory):
    path = tmp_path_factory.mktemp("nb") / "motor.toml"
    path.write_text(LOOP.format(order=1, b0=1250.0))
    return cosim.run(path, fmu_dir=fmu_dir)


def test_to_pandas(result):
    pd = pytest.importorskip("pandas")
    df = result.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert df.index.name == "time"
    np.testing.assert_array_equal(df.index.to_numpy(), result["time"])
    assert list(df.columns) == ["plant.omega", "plant.i", "controller.u"]
    np.testing.assert_array_equal(df["plant.omega"].to_numpy(), result["plant.omega"])
    assert df.attrs["units"] == {"plant.omega": "rad/s", "plant.i": "A", "controller.u": ""}


def test_to_pandas_without_pandas_says_how_to_install(result, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(ImportError) as info:
        result.to_pandas()
    assert str(info.value) == ("RunResult.to_pandas() needs pandas: pip install 'adrc-cosim[pandas]' "
                               "(or pip install pandas)")


def test_the_repr_is_one_short_line(result):
    text = repr(result)
    assert "\n" not in text and len(text) < 200
    assert text == (f"<RunResult 'motor': completed, 200 steps in {result.wall_time:.2f} s, "
                    f"201 rows x 3 signals, 1 metrics>")


def test_dir_lists_the_lazy_public_names():
    names = dir(cosim)
    for name in ("run", "load_scenario", "RunResult", "build_all", "validate_all", "read_signals",
                 "reproduce", "__version__"):
        assert name in names


def test_version():
    assert cosim.__version__ == metadata.version("adrc-cosim")
    out = subprocess.run([sys.executable, "-m", "cosim", "--version"], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == f"cosim (adrc-cosim) {cosim.__version__}"


@pytest.mark.parametrize("order, b0", [(2, 1250.0), (1, 12500.0)])
def test_a_null_metric_is_one_line_with_its_reason(order, b0, fmu_dir, tmp_path, capsys):
    """LinearADRC of order 2 on the first-order motor, and a 10x error in b0: settling_s is
    null, and cosim run says why in one line (and run.json under metric_errors)."""
    path = tmp_path / "motor.toml"
    path.write_text(LOOP.format(order=order, b0=b0))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir), "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert json.loads((out / "metrics.json").read_text())["settling_s"] is None
    line, = [ln for ln in lines if "settling_s" in ln]
    assert line.startswith("  settling_s = null: plant.omega never settles within the band 200 +- 2 % "
                           "of |200| before the window's end 0.2 s: it is ")
    reason = json.loads((out / "run.json").read_text())["metric_errors"]["settling_s"]
    assert line == f"  settling_s = null: {reason}"


def test_a_metric_with_a_value_has_no_reason(result):
    assert result.metrics["settling_s"] is not None and result.metric_reasons == {}
