"""Every exception class of ``cosim`` (the packages bundled into FMUs keep their own: an
FMU never imports ``cosim``), and :func:`describe_os_error`, the one-line text of an
``OSError``.

Every error a user can cause by input is a :class:`CosimError`; the CLI prints its
one-line message and exits with :attr:`CosimError.exit_code`, never a traceback. Bad input
subclasses ``ValueError`` (exit code 2). The ``KeyboardInterrupt`` subclasses say what an
interrupted build, sweep or reproduction kept; :class:`SimulationEnded` is a normal end of
a run (an FMU ended the simulation), never shown as an error.
"""
from __future__ import annotations

from pathlib import Path


def _rebuilt(cls, args, state):
    """An error of class ``cls`` with ``args`` and attributes ``state``, without its
    ``__init__`` (:meth:`CosimError.__reduce__`)."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class CosimError(Exception):
    """Base class of every error the orchestrator reports to a user.

    Every subclass pickles (for process pools) as its class, ``args`` and attributes: an
    exception's own pickling calls ``__init__(*args)``, which fails for a class such as
    :class:`RunFault` whose ``__init__`` takes other arguments than its message.
    """

    exit_code = 1

    def __reduce__(self):
        return _rebuilt, (type(self), self.args, dict(vars(self)))


class ScenarioError(CosimError, ValueError):
    """A scenario (or other input) file is malformed or inconsistent.

    The message names the file, the key and what was expected, on one line.
    """

    exit_code = 2

    def __init__(self, file, key, expected):
        self.file = str(file)
        self.key = key
        self.expected = expected
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {expected}")


class OptionError(CosimError, ValueError):
    """A command-line option or API argument with a bad value (the message names it)."""

    exit_code = 2


class BuildError(CosimError, RuntimeError):
    """Building or validating an FMU failed."""

    exit_code = 2


class RunFault(CosimError, RuntimeError):
    """A fault during a run: an FMU status worse than warning, or a non-finite signal.

    Parameters
    ----------
    component, variable : str
        Where the fault was seen (``variable`` may be ``None`` for a failed call).
    time : float
        Simulation time of the communication point at which it was seen.
    step : int
        Index of the base step.
    detail : str
        What happened.
    """

    exit_code = 1

    def __init__(self, component, variable, time, step, detail):
        self.component = component
        self.variable = variable
        self.time = time
        self.step = step
        self.detail = detail
        where = component if variable is None else f"{component}.{variable}"
        super().__init__(f"run stopped at t = {time:.6g} s (step {step}): {where}: {detail}")


class SizeError(ScenarioError):
    """A run's recording would not fit in the free disk or memory."""


class OutputError(CosimError, OSError):
    """A file-system error on an output path: one line naming the path."""

    exit_code = 1


class OutputBusy(CosimError, RuntimeError):
    """Another run holds the output folder."""

    exit_code = 2


class OutputConflict(CosimError, FileExistsError):
    """A file the run would write exists and was not written by cosim."""

    exit_code = 2


def describe_os_error(exc, path=None):
    """``PATH: reason`` for an ``OSError`` (or the ``ValueError`` of a NUL byte)."""
    where = getattr(exc, "filename", None) or path
    reason = getattr(exc, "strerror", None) or str(exc)
    if isinstance(exc, ValueError) and "null" in str(exc):
        reason = "expected a path without NUL bytes"
    return f"{where}: {reason}" if where else reason


class ArchiveError(CosimError, ValueError):
    """A malformed or hostile archive: the message names the archive and the entry."""

    exit_code = 2


class LocationError(CosimError, ValueError):
    """An environment variable names a folder by a path that depends on the working
    directory (bad input: exit code 2). The message names the variable and its value."""

    exit_code = 2


class RealTimeOverrun(CosimError):
    """A strict real-time run fell behind its deadline."""


class SimulationEnded(Exception):
    """An FMU ended the simulation itself (a normal end of the run, never shown as an error).

    ``kept_time``: the time of the row the run keeps after the step that ended it (FMI
    3.0's ``lastSuccessfulTime``; the run reads ``component``'s outputs there), or None
    (FMI 2.0: the run ends at the step's start)."""

    def __init__(self, message, kept_time=None, component=None):
        super().__init__(message)
        self.kept_time = kept_time
        self.component = component


class BuildIOError(CosimError):
    """The file system refused the build (disk full, no permission, ...): exit code 1.

    The message names the file and the system's reason; the ``OSError`` is the cause.
    """

    exit_code = 1


class BuildInterrupted(KeyboardInterrupt):
    """:func:`build_all` was stopped by Ctrl-C.

    Every FMU in :attr:`built` is complete and recorded in the manifest; no temporary file
    is left. It is a ``KeyboardInterrupt``, so code that does not know it still stops.

    Attributes
    ----------
    fmu_dir : Path
        The FMU folder.
    built : list of str
        Class names of the FMUs built before the interrupt.
    """

    def __init__(self, fmu_dir, built):
        self.fmu_dir = Path(fmu_dir)
        self.built = list(built)
        n = len(self.built)
        super().__init__(f"build interrupted; {n} FMU{'' if n == 1 else 's'} built, "
                         "the rest will be built next time")


class StdoutError(CosimError):
    """Standard output cannot be written (a full disk, a closed pipe); the results are whole."""

    exit_code = 1


class CheckFailed(AssertionError):
    """A check did not hold; the message is the report."""


class ReproductionStopped(CosimError, RuntimeError):
    """A reproduction that did not finish: nothing of the previous one was replaced.

    Attributes
    ----------
    cause : Exception
        What stopped it (a :class:`~cosim.errors.RunFault`, an ``OSError``, ...).
    partial : pathlib.Path
        The folder holding what was computed (``OUT/partial-<UTC time>``).
    exit_code : int
        The cause's (1 for a fault or a file-system error, 2 for a user's file in the way).
    """

    def __init__(self, cause, partial, where):
        self.cause = cause
        self.partial = partial
        self.exit_code = getattr(cause, "exit_code", 1)
        job = getattr(cause, "reproduce_job", None)
        text = str(cause) if isinstance(cause, CosimError) else describe_os_error(cause)
        super().__init__(f"{job}: {text}; {where}" if job else f"{text}; {where}")


class ReproductionInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a reproduction; ``str()`` says where the results so far are
    and that the previous reproduction is unchanged. Attribute ``partial``: that folder."""

    def __init__(self, partial, where):
        super().__init__(f"interrupted; {where}")
        self.partial = partial


class SweepOptionError(CosimError, ValueError):
    """A bad sweep option (``--workers``, ``--scheduler``, ``--out``): bad input, exit code 2."""

    exit_code = 2


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was stopped by SIGINT or SIGTERM; the summary is written.

    Attributes
    ----------
    rows : list of dict
        The summary rows, as written to ``summary.csv``.
    """

    def __init__(self, rows):
        super().__init__("sweep interrupted")
        self.rows = rows


class WorkerMismatch(CosimError):
    """A sweep's task reached a worker whose cosim is not the client's (raised on the worker)."""


class UnitError(CosimError, ValueError):
    """A unit string that cannot be read (:mod:`cosim.units`); the message names it."""

    exit_code = 2
