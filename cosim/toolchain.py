"""The system C compiler, for the export layers and the master's compiled step helper."""
from __future__ import annotations

import os
import shlex
import shutil


def c_compiler():
    """The C compiler's command as a list (``$CC``, else ``cc``, else ``gcc``), or None.

    ``$CC`` is split as a shell would split it, so a wrapper works (``CC="ccache gcc"``:
    ``["/usr/bin/ccache", "gcc"]``); its first word must be a program on ``PATH`` (or a
    path to one), else there is no compiler.
    """
    given = os.environ.get("CC", "").strip()
    if given:
        try:
            words = shlex.split(given)
        except ValueError:  # an unbalanced quote
            return None
        program = shutil.which(words[0]) if words else None
        return [program, *words[1:]] if program else None
    found = shutil.which("cc") or shutil.which("gcc")
    return [found] if found else None
