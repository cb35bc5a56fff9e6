"""pytest plugin: orchestrated runs as tests (registered through the ``pytest11`` entry point).

With the project installed, pytest loads this module in every session; it costs nothing
until a test uses :func:`cosim_run` or ``--cosim-scenarios`` collects a scenario. Only the
FMUs a scenario names are built, when it is first collected or run (so a scenario file's
collection error, a bad key in a check, comes after building its two or three FMUs at most,
at once when they are up to date); the ``cosim_fmu_dir`` fixture builds every FMU.

Fixtures
--------
``cosim_run(scenario, *, set=None, coupling=None)``
    Runs a scenario (a path or a :class:`~cosim.engine.scenario.Scenario`) in a folder of its own
    and returns a :class:`ScenarioRun` (signals, metrics, ``run.json``). ``set`` overrides
    parameters and input start values, ``{"controller.omega_o": 3.0}``
    (:func:`cosim.engine.scenario.with_values`). A faulted run raises :class:`~cosim.errors.RunFault`.
``cosim_fmu_dir``
    The folder of the project's FMUs, built once per test session: into
    ``<basetemp>/cosim-fmus``, and with pytest-xdist into the folder above the workers'
    base temps, which every worker of the session shares. :func:`cosim.fmubuild.build.build_all`
    holds a file lock on the folder and records what it built, so the first worker builds
    and the others wait, then find every FMU up to date (pytest-xdist's "session-scoped
    fixtures executed once" pattern, with the build's own lock).

Options
-------
``--cosim-scenarios DIR``
    Collect every scenario file (``*.toml``) under DIR (or the file DIR) that has
    ``[[checks]]`` (other TOML files are left alone): one test item per check
    (:mod:`cosim.outputs.checks`). The checks of one file share one run, also across
    pytest-xdist workers (:func:`_shared_run`; ``--dist loadfile`` also keeps them on one
    worker). Given without test paths, only DIR is collected.
``--cosim-keep``
    Keep each run's folder, with its figures (under pytest's base temp, kept for the last
    three sessions, or the ``--basetemp`` you give); a failure names it.
``--cosim-fmu-dir DIR``
    Build (and update) the FMUs in DIR instead of a session folder. pytest takes the rootdir
    from its arguments before it loads this plugin, so it would read DIR as a test path (and
    a DIR inside the project would make the project the rootdir: items named
    ``../../p/motor.toml::check``); the plugin determines the rootdir again without DIR
    (:func:`pytest_load_initial_conftests`). Options the wrongly found ini file added
    (``addopts``) cannot be taken back: ``--cosim-fmu-dir=DIR`` avoids that.

A check's measured values are printed with the units of the signals they come from (a
metric: the unit of its signals for ``max_abs``, ``rms`` and ``mean``, ``s`` for a settling
time or lag; none for the other kinds, whose unit the metric does not declare).
"""
from __future__ import annotations

import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from .errors import CheckFailed

#: stash keys: the session's FMU folder and ``--cosim-scenarios`` folders (on the config),
#: the run folders a test made (on its item)
_FMU_DIR = pytest.StashKey[Path]()
_DIRS = pytest.StashKey[list]()
_ITEM_RUNS = pytest.StashKey[list]()
_BUILT = pytest.StashKey[set]()


@dataclass(frozen=True)
class ScenarioRun:
    """One run made by the plugin.

    Attributes
    ----------
    result : cosim.outputs.results.RunResult
    run_info : dict
        The run's ``run.json``.
    folder : Path
        The run's folder (``signals.csv``, ``metrics.json``, ``run.json``, with
        ``--cosim-keep`` also the figures); removed after the test unless kept.
    """

    result: object
    run_info: dict
    folder: Path

    @property
    def signals(self):
        """The recorded signals: a numpy structured array with ``time`` and one field per
        ``component.variable``."""
        return self.result.signals

    @property
    def metrics(self):
        """The scenario's metrics by name."""
        return self.result.metrics

    def __getitem__(self, name):
        return self.result.signals[name]


def pytest_addoption(parser):
    group = parser.getgroup("cosim", "adrc-cosim orchestrated runs")
    group.addoption("--cosim-scenarios", action="append", default=[], metavar="DIR",
                    help="collect the [[checks]] of every scenario file under DIR (or of the "
                         "file DIR) as test items (repeatable)")
    group.addoption("--cosim-keep", action="store_true", default=False,
                    help="keep each run's folder, with its figures; a failure names it")
    group.addoption("--cosim-fmu-dir", default=None, metavar="DIR",
                    help="build and use the FMUs in DIR (default: one folder per test session)")


def _scenario_dirs(config):
    """The ``--cosim-scenarios`` folders (or files), absolute; a missing one is a usage error."""
    dirs = []
    for given in config.getoption("cosim_scenarios"):
        folder = Path(given).expanduser().resolve()
        if not folder.exists():
            raise pytest.UsageError(f"--cosim-scenarios: expected a folder or a scenario file, "
                                    f"{given!r} does not exist")
        dirs.append(folder)
    return dirs


def pytest_configure(config):
    """Add the ``--cosim-scenarios`` folders to what is collected (instead of the default
    test paths when no test path was given)."""
    dirs = config.stash[_DIRS] = _scenario_dirs(config)
    if not dirs:
        return
    given = [str(d) for d in dirs]
    if config.args_source != pytest.Config.ArgsSource.ARGS:
        config.args = given
    else:
        config.args = list(config.args) + [d for d in given if d not in config.args]


def _fmu_folder(config):
    """The session's FMU folder (see the module docstring), not built."""
    given = config.getoption("cosim_fmu_dir")
    if given:
        return Path(given).expanduser().resolve()
    base = config._tmp_path_factory.getbasetemp()
    if hasattr(config, "workerinput"):  # a pytest-xdist worker
        base = base.parent  # shared by the workers of this session
    return base / "cosim-fmus"


def fmus_of(path):
    """``{(class, edition)}`` of the project FMUs a scenario file names by class
    (``fmu = "LinearADRC"``, ``fmi = "3.0"``), or None when the file cannot be read (its
    loading then says why)."""
    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError, ValueError):
        return None
    comps = doc.get("components")
    if not isinstance(comps, dict):
        return None
    return {(c["fmu"], str(c.get("fmi", "2.0"))) for c in comps.values()
            if isinstance(c, dict) and isinstance(c.get("fmu"), str) and c["fmu"].isidentifier()}


def session_fmu_dir(config, fmus=None):
    """The session's FMU folder with ``fmus`` (``{(class, edition)}``; None: every FMU) built,
    each at most once per session."""
    from .fmubuild.build import build_all

    folder = _fmu_folder(config)
    built = config.stash.setdefault(_BUILT, set())
    if ("*", "2.0") in built:
        return folder
    if fmus is None:
        build_all(folder)
        built.add(("*", "2.0"))
    for edition in sorted({e for _, e in fmus or ()}):
        wanted = {c for c, e in fmus if e == edition and (c, e) not in built}
        if wanted:
            build_all(folder, editions=(edition,), only=wanted)
            built.update((c, edition) for c in wanted)
    config.stash[_FMU_DIR] = folder
    return folder


def _fmu_dir_for(config, scenario_path):
    """The FMU folder with what ``scenario_path`` needs built (every FMU if that is unknown)."""
    fmus = fmus_of(scenario_path)
    return session_fmu_dir(config, fmus if fmus is not None else None)


@pytest.hookimpl(tryfirst=True)
def pytest_load_initial_conftests(early_config, parser, args):
    """The rootdir and ini file again, without ``--cosim-fmu-dir``'s value among the test
    paths (see the module docstring)."""
    ns = early_config.known_args_namespace
    given = getattr(ns, "cosim_fmu_dir", None)
    if not given or getattr(ns, "rootdir", None):
        return
    try:
        from _pytest.config.findpaths import determine_setup

        setup = determine_setup(inifile=ns.inifilename, override_ini=ns.override_ini, args=ns.file_or_dir,
                                rootdir_cmd_arg=None, invocation_dir=early_config.invocation_params.dir)
    except (ImportError, TypeError):  # another pytest's internals: leave its rootdir
        return
    rootpath, inipath, inicfg = setup[:3]
    if rootpath == early_config.rootpath:
        return
    wrong_ini = early_config.inipath
    early_config._rootpath, early_config._inipath, early_config._inicfg = rootpath, inipath, inicfg
    early_config._inicache.clear()
    early_config._parser.extra_info.update(rootdir=str(rootpath), inifile=str(inipath))
    if wrong_ini is not None and ns.confcutdir == str(wrong_ini.parent):
        ns.confcutdir = str(inipath.parent if inipath is not None else rootpath)


def _run_folder(config, name):
    """A new folder for one run, under the session's base temp."""
    return config._tmp_path_factory.mktemp(f"cosim-run-{name}", numbered=True)


def _run(config, scenario, *, coupling=None, made=None):
    """Run ``scenario`` into a new folder (appended to the list ``made``, before the run);
    a :class:`ScenarioRun`."""
    import json

    from .engine.run import run

    folder = _run_folder(config, scenario.name)
    if made is not None:
        made.append(folder)
    result = run(scenario, out_dir=folder, coupling=coupling, figures=config.getoption("cosim_keep"))
    run_info = json.loads((folder / "run.json").read_text())
    return ScenarioRun(result, run_info, folder)


def _read_run(scenario, folder):
    """The :class:`ScenarioRun` another worker wrote into ``folder`` (``signals.csv`` holds
    each value's ``repr``, so the signals and metrics read back are the run's own bits)."""
    import json

    from .outputs.results import RunResult, read_signals

    info = json.loads((folder / "run.json").read_text())
    metrics_file = folder / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.is_file() else {}
    result = RunResult(scenario, info["coupling"], read_signals(folder / "signals.csv"), {},
                       info["completed"], info["steps_done"], info["wall_time_s"], error=info["error"],
                       metrics=metrics, out_dir=folder, ended_by=info.get("ended_by"))
    return ScenarioRun(result, info, folder)


def _shared_run(config, scenario):
    """With pytest-xdist: the run of a scenario file, made once for all the workers of the
    session. The first worker to lock ``<shared>/cosim-runs/<name>-<hash>.lock`` runs it into
    the folder beside the lock; the others wait for the lock and read the folder. The folder
    stays (in the session's base temp) for any worker that comes later."""
    import fcntl
    import hashlib

    from .errors import RunFault
    from .engine.run import run

    digest = hashlib.sha256(str(scenario.path.resolve()).encode()).hexdigest()[:16]
    runs = config._tmp_path_factory.getbasetemp().parent / "cosim-runs"
    runs.mkdir(exist_ok=True)
    folder = runs / f"{scenario.name}-{digest}"
    with open(runs / f"{folder.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / "run.json").is_file():
            try:
                run(scenario, out_dir=folder, figures=config.getoption("cosim_keep"))
            except RunFault:
                pass  # recorded in run.json, read below
        return _read_run(scenario, folder)


def _discard(config, folder):
    """Remove a run's folder unless ``--cosim-keep``."""
    if not config.getoption("cosim_keep"):
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="session")
def cosim_fmu_dir(pytestconfig):
    """The project's FMUs, built once per test session (shared by pytest-xdist workers)."""
    return session_fmu_dir(pytestconfig)


@pytest.fixture
def cosim_run(request, pytestconfig):
    """Run a scenario in a folder of its own; returns a :class:`ScenarioRun`.

    ``cosim_run(scenario, *, set=None, coupling=None)``: ``scenario`` is a path or a
    :class:`~cosim.engine.scenario.Scenario`; ``set`` overrides parameters and input start values
    by ``"component.variable"``; ``coupling`` overrides the scenario's coupling.
    """
    from .engine.scenario import load_scenario, with_values

    runs = request.node.stash.setdefault(_ITEM_RUNS, [])

    def _cosim_run(scenario, *, set=None, coupling=None):  # noqa: A002 - the documented keyword
        if not hasattr(scenario, "components"):
            scenario = load_scenario(scenario, fmu_dir=_fmu_dir_for(pytestconfig, scenario))
        if set:
            scenario = with_values(scenario, set, key="set")
        return _run(pytestconfig, scenario, coupling=coupling, made=runs)

    yield _cosim_run
    for folder in runs:
        _discard(pytestconfig, folder)


@pytest.hookimpl(hookwrapper=True)  # the old style: pytest 7 with pluggy < 1.2 has no wrapper=True
def pytest_runtest_makereport(item, call):
    """With ``--cosim-keep``, a failed test's report names the run folders it made."""
    outcome = yield
    report = outcome.get_result()
    runs = item.stash.get(_ITEM_RUNS, None)
    if report.failed and runs and item.config.getoption("cosim_keep"):
        report.sections.append(("cosim runs kept", "\n".join(str(f) for f in runs)))


def _has_checks(path):
    """Whether the TOML file has ``[[checks]]`` (a file that is not TOML: True, so that
    its collection reports why)."""
    try:
        return "checks" in tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError, ValueError):
        return True


def pytest_collect_file(file_path, parent):
    dirs = parent.config.stash.get(_DIRS, [])
    if file_path.suffix != ".toml" or not dirs:
        return None
    resolved = file_path.resolve()
    if not any(resolved.is_relative_to(d) for d in dirs) or not _has_checks(resolved):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)



def _has_flock():
    try:
        import fcntl  # noqa: F401 - POSIX only
    except ImportError:  # pragma: no cover - Windows: each worker runs the scenario itself
        return False
    return True


#: metric kinds whose value is in the unit of their signals, and those in seconds
_SIGNAL_UNIT_METRICS = frozenset({"max_abs", "rms", "mean"})
_SECONDS_METRICS = frozenset({"settling_time", "lag"})


def unit_of(scenario, signal):
    """The unit of ``component.variable`` in ``scenario`` to print after a value (None: none,
    unknown, or ``1``, a dimensionless value, printed bare)."""
    comp, _, var = signal.partition(".")
    try:
        unit = scenario.component(comp).variables[var].unit
    except (KeyError, ValueError, AttributeError):
        return None
    return unit if unit and unit != "1" else None


def _metric_unit(scenario, name):
    spec = next((m for m in scenario.metrics if m.get("name") == name), None)
    if spec is None:
        return None
    if spec.get("kind") in _SECONDS_METRICS:
        return "s"
    units = {unit_of(scenario, s) for s in spec.get("signals", ())}
    return units.pop() if spec.get("kind") in _SIGNAL_UNIT_METRICS and len(units) == 1 else None


def with_units(measured, spec, scenario):
    """``measured`` (a check outcome's text) with each value followed by its unit: a signal
    bound's ``min 0.01 (sig at t = ...)`` becomes ``min 0.01 N.m (sig ...)``; a metric
    check's ``name = value`` gets the metric's unit (:func:`_metric_unit`)."""
    import re

    if spec.get("kind") == "metric":
        unit = _metric_unit(scenario, spec["metric"])
        return f"{measured} {unit}" if unit and not measured.endswith("None") else measured

    def tagged(match):
        unit = unit_of(scenario, match.group(3))
        return f"{match.group(1)} {match.group(2)}{' ' + unit if unit else ''} ({match.group(3)}"

    return re.sub(r"\b(min|max) (\S+) \((\S+)", tagged, measured)


class ScenarioFile(pytest.File):
    """A scenario file: one :class:`CheckItem` per ``[[checks]]`` table; they share one run."""

    def collect(self):
        from .engine.scenario import load_scenario

        self.scenario = load_scenario(self.path, fmu_dir=_fmu_dir_for(self.config, self.path))
        self._run = None
        for spec in self.scenario.checks:
            yield CheckItem.from_parent(self, name=spec["name"], spec=spec)

    def scenario_run(self):
        """The run of this file's scenario, made for its first item (a faulted run too);
        with pytest-xdist shared by the workers (:func:`_shared_run`)."""
        if self._run is None:
            if hasattr(self.config, "workerinput") and _has_flock():
                self._run = _shared_run(self.config, self.scenario)
            else:
                self._run = self._own_run()
        return self._run

    def _own_run(self):
        from .errors import RunFault

        try:
            return _run(self.config, self.scenario, made=self.stash.setdefault(_ITEM_RUNS, []))
        except RunFault as exc:
            return ScenarioRun(exc.result, {}, exc.result.out_dir)

    def teardown(self):  # a shared run's folder is not in the list: other workers read it
        for folder in self.stash.get(_ITEM_RUNS, []):
            _discard(self.config, folder)

    def repr_failure(self, excinfo):
        from .errors import CosimError

        if isinstance(excinfo.value, CosimError):
            return str(excinfo.value)
        return super().repr_failure(excinfo)


class CheckItem(pytest.Item):
    """One ``[[checks]]`` table of a scenario, evaluated on the scenario's run."""

    def __init__(self, *, spec, **kwargs):
        super().__init__(**kwargs)
        self.spec = spec

    def runtest(self):
        from .outputs.checks import evaluate

        done = self.parent.scenario_run()
        outcome = evaluate(self.spec, done.result)
        if not outcome.passed:
            lines = [f"check {self.name!r} ({self.spec['kind']} check) does not hold",
                     f"  measured: {with_units(outcome.measured, self.spec, self.parent.scenario)}",
                     f"  bound:    {outcome.bound}",
                     f"  window:   {outcome.window}",
                     f"  scenario: {self.path}"]
            if self.config.getoption("cosim_keep"):
                lines.append(f"  run kept in: {done.folder}")
            raise CheckFailed("\n".join(lines))

    def repr_failure(self, excinfo):
        from .errors import CosimError

        if isinstance(excinfo.value, (CheckFailed, CosimError)):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, 0, f"{self.path.name}: check {self.name}"
