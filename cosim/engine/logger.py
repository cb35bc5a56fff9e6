"""The FMU log of a process: the messages every instance logs, kept per instance name."""
from __future__ import annotations


class FmuLogger:
    """Collects FMU log messages; keeps the last ones per instance for fault reports.

    :attr:`callbacks` are FMI 2.0's ``fmi2CallbackFunctions``; an FMI 3.0 instance logs
    through :meth:`log` with its name (``logMessage`` carries no instance name).
    """

    def __init__(self):
        from fmpy.fmi2 import (
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        self.messages = {}
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self.log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy logger proxy: it keeps one Python logger per process (the last one
        # registered anywhere gets every FMU's messages). pythonfmu passes the whole message
        # as the format string, so nothing needs formatting here.
        self.callbacks = cb

    def log(self, env, instance_name, status, category, message):
        """Keep one message (``instance_name``, ``message``: bytes or None)."""
        name = instance_name.decode("utf-8", "replace") if instance_name else "?"
        text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
        lst = self.messages.setdefault(name, [])
        lst.append((status, text.strip()))
        del lst[:-20]

    def forget(self, name):
        """Drop an instance's messages (a new run of that name begins)."""
        self.messages.pop(name, None)

    def warnings(self, names):
        """``{instance: [message, ...]}`` of the Warning-status messages kept (the last 20
        messages per instance are kept)."""
        out = {}
        for name in names:
            texts = [" ".join(text.split()) for status, text in self.messages.get(name, []) if status == 1 and text]
            if texts:
                out[name] = texts
        return out

    def ended_with_error(self, name):
        """True when the instance's last message has status Error or Fatal: a Discard with
        ``fmi2Terminated`` is then a fault, not a normal end (pythonfmu reports every failed
        ``do_step`` as Discard with Terminated true, after logging the error)."""
        msgs = self.messages.get(name)
        return bool(msgs) and msgs[-1][0] >= 3

    def last_error(self, name):
        """The last Discard-or-worse message of the instance, on one line, or None."""
        for status, text in reversed(self.messages.get(name, [])):
            if status >= 2 and text:
                return " ".join(text.split())
        return None


_SHARED = []


def shared_logger():
    """The process's :class:`FmuLogger` (one: FMU callbacks must outlive every instance)."""
    if not _SHARED:
        _SHARED.append(FmuLogger())
    return _SHARED[0]
