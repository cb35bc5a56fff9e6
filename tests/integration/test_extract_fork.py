"""Forked workers (cosim reproduce runs its scenarios in two) never replace each other's
extracted FMU folders: ``cosim reproduce`` once failed with ``binaries: No such file or
directory`` when two siblings extracted the same FMU into the same inherited folder."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from cosim.engine.pool import FmuFolders


def test_siblings_forked_from_one_process_extract_into_folders_of_their_own(fmu_dir, tmp_path):
    fmus = sorted(fmu_dir.glob("*.fmu"))
    folders = FmuFolders()
    folders.extract(fmus[0])  # the parent has a root and a table, as reproduce's parent does
    fresh = tmp_path / "Fresh.fmu"  # a file the parent has surely not extracted
    shutil.copy(fmus[1], fresh)
    r, w = os.pipe()
    children = []
    for _ in range(2):
        pid = os.fork()
        if pid == 0:  # a child: extract an FMU the parent has not, report the folder, leave
            os.close(r)
            folder = folders.extract(fresh)
            ok = (Path(folder) / "binaries").is_dir()
            os.write(w, f"{folder}|{ok}\n".encode())
            os._exit(0)
        children.append(pid)
    os.close(w)
    for pid in children:
        os.waitpid(pid, 0)
    lines = os.fdopen(r).read().split()
    folders = [line.split("|")[0] for line in lines]
    assert len(folders) == 2 and len(set(folders)) == 2, folders
    assert all(line.endswith("|True") for line in lines)
    assert all(Path(f, "binaries").is_dir() for f in folders)  # neither replaced the other's
