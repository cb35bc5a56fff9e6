"""Safe extraction of the zip archives the project opens (FMUs, SSP files)."""
from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from .errors import ArchiveError


def safe_extract(archive, target):
    """Extract a zip archive (FMU or SSP), refusing entries that escape ``target``.

    Absolute paths, ``..`` components, drive letters and symbolic links are refused with a
    :class:`ArchiveError` naming the archive and the entry; nothing is left
    half extracted.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        zf = zipfile.ZipFile(archive)
    except (OSError, zipfile.BadZipFile) as exc:
        raise ArchiveError(f"{archive}: not a readable zip archive ({exc})") from None
    with zf:
        for info in zf.infolist():
            name = info.filename
            mode = info.external_attr >> 16
            parts = PurePosixPath(name.replace("\\", "/")).parts
            if name.startswith(("/", "\\")) or (parts and ":" in parts[0]) or ".." in parts:
                raise ArchiveError(f"{archive}: entry '{name}' escapes the target folder")
            if (mode & 0o170000) == 0o120000:
                raise ArchiveError(f"{archive}: entry '{name}' is a symbolic link")
        tmp = Path(tempfile.mkdtemp(prefix=".extract_", dir=target.parent))
        try:
            zf.extractall(tmp)
            if target.exists():
                shutil.rmtree(target)
            os.replace(tmp, target)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return target
