"""``cosim build`` and ``cosim validate`` against damaged folders and careless users.

Every case goes through :func:`cosim.cli.main` (or the API) and checks the exit code, the one
line printed (never a traceback) and what is on disk afterwards. The session's ``fmu_dir``
is only read; a test that damages files works on a copy in ``tmp_path``.
"""
from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import pytest
from conftest import default_sigint

from cosim.fmubuild import build as cbuild
from cosim.fmubuild.build import BuildError, build_all, fmu_problem, stale_slaves, validate_all
from cosim.cli import main

EXPECTED = {"AuvAttitudeController", "AuvPlant", "Schedule", "AgvGuidance", "AgvPlant", "AgvSpeedController",
            "AgvSteeringADRC", "AgvSteeringTestPlant", "JointADRC", "JointPID", "ManipulatorPlant",
            "ManipulatorTrajectory", "AgvPaperPlant", "LinearADRC", "NonlinearADRC", "DCMotor", "MassSpringDamper"}


# --- helpers -------------------------------------------------------------------------------

def copy_fmus(fmu_dir, dest):
    """A copy of the session's FMU folder (FMUs and manifest) that a test may damage."""
    dest.mkdir(parents=True, exist_ok=True)
    for p in fmu_dir.iterdir():
        if p.suffix == ".fmu" or p.name == "manifest.json":
            shutil.copy2(p, dest / p.name)
    return dest


def cli(capsys, *argv):
    """Run ``cosim ARGV`` in this process: exit code, stdout, stderr (no traceback allowed)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def one_error_line(err):
    """The single line of stderr besides the build's ``building ...`` progress lines."""
    lines = [line for line in err.strip().splitlines() if not line.startswith("building ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("cosim: "), err
    return lines[0]


def manifest(folder):
    doc = json.loads((folder / "manifest.json").read_text())
    assert doc["manifest_format"] == cbuild.MANIFEST_FORMAT
    return doc["fmus"]


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def assert_consistent(folder):
    """No temporary file; every project FMU present is readable and matches its record."""
    assert not list(folder.glob("*.tmp")), list(folder.glob("*.tmp"))
    records = manifest(folder) if (folder / "manifest.json").exists() else {}
    present = {p.stem for p in folder.glob("*.fmu")} & EXPECTED
    for name in present:
        path = folder / f"{name}.fmu"
        assert fmu_problem(path, deep=True) is None, name
        assert records[name]["size"] == path.stat().st_size, name
        assert records[name]["sha256"] == sha256(path), name
    return present


def snapshot(folder):
    """name -> bytes of every file in the folder (to prove that nothing else changed)."""
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def rebuilt(results):
    return {name for name, _, was_built in results if was_built}


def wait_for(condition, timeout=120.0, what="condition"):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.002)


# --- 1. a damaged build is detected -----------------------------------------------------------

def test_manifest_records_digest_hash_and_size(fmu_dir):
    records = manifest(fmu_dir)
    assert EXPECTED <= set(records)
    for name in EXPECTED:
        path = fmu_dir / f"{name}.fmu"
        assert set(records[name]) == {"digest", "sha256", "size", "export_layer", "export_layer_key"}
        assert records[name]["size"] == path.stat().st_size
        assert records[name]["sha256"] == sha256(path)
    assert stale_slaves(fmu_dir) == []


def test_truncated_fmu_is_rebuilt_then_validates(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    with open(d / "AuvPlant.fmu", "r+b") as f:  # truncate -s 100000
        f.truncate(100000)
    assert [s.class_name for s in stale_slaves(d)] == ["AuvPlant"]

    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 0
    assert f"built: {d / 'AuvPlant.fmu'}" in out.splitlines()
    assert sum(line.startswith("up to date: ") for line in out.splitlines()) == len(EXPECTED) - 1
    assert "size 100000 B differs" in err
    assert assert_consistent(d) == EXPECTED

    code, out, err = cli(capsys, "validate", "--fmu-dir", d)
    assert code == 0 and err == ""
    assert out.count(": OK") == 2 * len(EXPECTED)  # the FMI 2.0 and the FMI 3.0 editions


def test_same_size_corruption_is_rebuilt(fmu_dir, tmp_path):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    path = d / "JointPID.fmu"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte: same size, still opens as a zip
    mtime = path.stat().st_mtime_ns
    path.write_bytes(bytes(data))
    os.utime(path, ns=(mtime, mtime))  # same mtime too: only the hash can tell
    assert fmu_problem(path) is None
    assert rebuilt(build_all(d)) == {"JointPID"}
    assert assert_consistent(d) == EXPECTED


def test_missing_fmu_and_fmu_without_model_description_are_rebuilt(fmu_dir, tmp_path):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AgvPlant.fmu").unlink()
    # a readable zip without modelDescription.xml, its record edited to match the file
    with zipfile.ZipFile(d / "Schedule.fmu", "w") as z:
        z.writestr("resources/x.txt", "x")
    doc = json.loads((d / "manifest.json").read_text())
    doc["fmus"]["Schedule"].update(size=(d / "Schedule.fmu").stat().st_size, sha256=sha256(d / "Schedule.fmu"))
    (d / "manifest.json").write_text(json.dumps(doc))
    assert {s.class_name for s in stale_slaves(d)} == {"AgvPlant", "Schedule"}
    assert rebuilt(build_all(d)) == {"AgvPlant", "Schedule"}
    assert assert_consistent(d) == EXPECTED


def test_old_manifest_format_is_rebuilt(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    old = {name: rec["digest"] for name, rec in manifest(d).items()}  # format 1: class -> digest
    (d / "manifest.json").write_text(json.dumps(old))
    assert {s.class_name for s in stale_slaves(d)} == EXPECTED

    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 0
    assert {line.split(": ", 1)[0] for line in out.splitlines()} == {"built"}
    assert f"{d / 'manifest.json'} is an older format: its FMUs are rebuilt" in err.splitlines()
    assert assert_consistent(d) == EXPECTED


@pytest.mark.parametrize("text", ['{"manifest_format": 2, "fmus": {"AuvPlant": "nope"}}',
                                  '{"manifest_format": 2, "fmus": {"AuvPlant": {"size": "big"}}}',
                                  '{"manifest_format": 2, "fmus": [1]}',
                                  '{"manifest_format": 99, "fmus": []}',
                                  '{"manifest_format": 1}'])
def test_damaged_manifest_of_ours_means_rebuild_without_traceback(fmu_dir, tmp_path, capsys, text):
    """Our format (an integer manifest_format), its records unusable: rebuilt, not refused."""
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "manifest.json").write_bytes(text.encode("latin-1"))
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 0, err
    assert "AuvPlant.fmu" in {Path(line.split(": ", 1)[1]).name for line in out.splitlines()
                              if line.startswith("built: ")}
    assert assert_consistent(d) == EXPECTED
    assert not (d / "manifest.json.tmp").exists()


#: a manifest.json the build did not write -> why it is refused
FOREIGN_MANIFESTS = {
    '{"mine": 1}': "it is a JSON object of another layout",
    '{"AuvPlant": "0123"}': "it is a JSON object of another layout",  # not a 64-hex digest
    '{"my notes": "%s"}' % ("a" * 64): "it is a JSON object of another layout",  # not a class name
    '{"manifest_format": "2", "fmus": {}}': "it is a JSON object of another layout",
    '{"manifest_format": true, "fmus": {}}': "it is a JSON object of another layout",
    "{}": "it is a JSON object of another layout",
    "[1, 2]": "it is a JSON list of another layout",
    '"manifest"': "it is a JSON str of another layout",
    "{not json": "it is not valid JSON",
    "\xff\xfe": "it is not valid JSON",
    "[" * 100000: "it is not valid JSON",
    "": "it is empty",
    " \n": "it is empty",
}


@pytest.mark.parametrize("text", list(FOREIGN_MANIFESTS))
def test_manifest_the_build_did_not_write_is_refused_then_replaced_with_force(fmu_dir, tmp_path, capsys, text):
    """B27: a manifest.json of the user's (any JSON not in our formats, or not JSON) is kept."""
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "manifest.json").write_bytes(text.encode("latin-1"))
    (d / "JointPID.fmu").unlink()  # something to build: the refusal comes before it
    before = snapshot(d)
    for verb in ("build", "validate"):
        code, out, err = cli(capsys, verb, "--fmu-dir", d)
        assert code == 2
        assert one_error_line(err) == (
            f"cosim: error: {d / 'manifest.json'}: not a manifest this build wrote "
            f"({FOREIGN_MANIFESTS[text]}); not overwriting it: move it away or build with --force")
        assert out == ""
        assert snapshot(d) == before
    with pytest.raises(BuildError, match="not a manifest this build wrote"):
        build_all(d)
    assert {s.class_name for s in stale_slaves(d)} == EXPECTED  # nothing is recorded

    code, out, err = cli(capsys, "build", "--fmu-dir", d, "--force")
    assert code == 0, err
    assert f"{d / 'manifest.json'} is not the build's manifest ({FOREIGN_MANIFESTS[text]}), replaced " \
           "(--force): its FMUs are rebuilt" in err.splitlines()
    assert assert_consistent(d) == EXPECTED


def test_manifest_that_is_a_link_or_a_folder(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    ours = tmp_path / "elsewhere.json"
    (d / "manifest.json").rename(ours)
    (d / "manifest.json").symlink_to(ours)  # even to a manifest of ours: the build made no link
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 2
    assert one_error_line(err) == (f"cosim: error: {d / 'manifest.json'}: not a manifest this build wrote "
                                   "(it is a symbolic link, which the build did not make); not overwriting "
                                   "it: move it away or build with --force")
    kept = ours.read_bytes()
    code, out, err = cli(capsys, "build", "--fmu-dir", d, "--force")
    assert code == 0, err
    assert ours.read_bytes() == kept  # the link was replaced, not written through
    assert not (d / "manifest.json").is_symlink() and assert_consistent(d) == EXPECTED

    (d / "manifest.json").unlink()
    (d / "manifest.json").mkdir()
    (d / "manifest.json" / "mine.txt").write_text("mine")
    for extra in ([], ["--force"]):
        code, out, err = cli(capsys, "build", "--fmu-dir", d, *extra)
        assert code == 2
        assert one_error_line(err) == (f"cosim: error: {d / 'manifest.json'}: is a folder, not the build's "
                                       "manifest; the build does not replace folders: move it away")
        assert (d / "manifest.json" / "mine.txt").read_text() == "mine"


def test_unreadable_manifest_is_a_file_system_error(fmu_dir, tmp_path, capsys, monkeypatch):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    path = d / "manifest.json"
    real = Path.read_bytes

    def read_bytes(self):
        if self == path:  # as chmod 000 would for a user other than root
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return real(self)

    before = snapshot(d)
    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 1
    assert one_error_line(err) == (f"cosim: error: cannot read {path}: Permission denied; not overwriting "
                                   "it: fix its permissions, move it away or build with --force")
    monkeypatch.setattr(Path, "read_bytes", real)
    assert snapshot(d) == before


def test_noop_build_is_cheap(fmu_dir):
    """Hashing every FMU on every check: a no-op build stays well under a second."""
    build_all(fmu_dir)
    t0 = time.perf_counter()
    assert rebuilt(build_all(fmu_dir)) == set()
    assert time.perf_counter() - t0 < 1.0


# --- 2. validate never crashes --------------------------------------------------------------------

def test_validate_reports_foreign_unreadable_fmus_as_problems(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "Broken.fmu").write_bytes((d / "AuvPlant.fmu").read_bytes()[:100000])
    with zipfile.ZipFile(d / "NoModel.fmu", "w") as z:
        z.writestr("resources/x.txt", "x")
    (d / "AuvPlant.fmu").write_bytes(b"")  # a damaged project FMU: validate's build rebuilds it

    code, out, err = cli(capsys, "validate", "--fmu-dir", d)
    assert code == 1
    lines = out.splitlines()
    assert f"{d / 'Broken.fmu'}: 1 problem(s)" in lines
    assert "  - not a readable FMU: File is not a zip file" in lines
    assert f"{d / 'NoModel.fmu'}: 1 problem(s)" in lines
    assert "  - not a readable FMU: no modelDescription.xml in the archive" in lines
    assert f"{d / 'AuvPlant.fmu'}: OK" in lines
    assert out.count(": OK") == 2 * len(EXPECTED)  # the FMI 2.0 and the FMI 3.0 editions
    assert (d / "Broken.fmu").stat().st_size == 100000  # a foreign file is reported, not touched


def test_validate_all_covers_odd_entries_without_raising(fmu_dir, tmp_path):
    d = tmp_path / "fmus"
    d.mkdir()
    shutil.copy2(fmu_dir / "Schedule.fmu", d / "Schedule.fmu")
    (d / "Folder.fmu").mkdir()                       # an empty folder with an FMU's name
    (d / "Dangling.fmu").symlink_to(d / "nowhere")   # a dangling link
    os.mkfifo(d / "Pipe.fmu")                        # opening it would block
    report = {Path(p).name: problems for p, problems in validate_all(d).items()}
    assert report["Schedule.fmu"] == []
    assert report["Pipe.fmu"] == ["not a readable FMU: not a regular file"]
    assert report["Dangling.fmu"] == ["not a readable FMU: No such file or directory"]
    assert len(report["Folder.fmu"]) == 1 and report["Folder.fmu"][0]


def test_validate_all_of_missing_folder_is_a_build_error(tmp_path):
    with pytest.raises(BuildError, match="no such folder"):
        validate_all(tmp_path / "nope")


# --- 3. bad --fmu-dir ------------------------------------------------------------------------------

@pytest.mark.parametrize("verb", ["build", "validate"])
def test_fmu_dir_that_is_a_file_is_bad_argument(tmp_path, capsys, verb):
    f = tmp_path / "afile"
    f.write_text("mine")
    code, out, err = cli(capsys, verb, "--fmu-dir", f)
    assert code == 2
    assert one_error_line(err) == f"cosim: error: FMU folder {f}: exists and is not a folder"
    code, out, err = cli(capsys, verb, "--fmu-dir", f / "sub")
    assert code == 2
    assert one_error_line(err) == f"cosim: error: FMU folder {f / 'sub'}: a part of the path is not a folder"
    assert f.read_text() == "mine" and list(tmp_path.iterdir()) == [f]


@pytest.mark.parametrize("verb", ["build", "validate"])
def test_fmu_dir_with_nul_byte_is_bad_argument(tmp_path, capsys, verb):
    code, out, err = cli(capsys, verb, "--fmu-dir", f"{tmp_path}/a\0b")
    assert code == 2
    assert "NUL" in one_error_line(err)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(BuildError, match="NUL byte"):
        build_all(f"{tmp_path}/a\0b")


def test_read_only_fmu_dir(fmu_dir, tmp_path, capsys, monkeypatch):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    d.chmod(0o555)
    try:
        # up to date: nothing to write, so a read-only folder (a shared install) is fine
        code, out, err = cli(capsys, "build", "--fmu-dir", d)
        assert code == 0 and out.count("up to date: ") == len(EXPECTED)
        code, out, err = cli(capsys, "validate", "--fmu-dir", d)
        assert code == 0
        # something to build: the first write into the folder is refused
        before = snapshot(d)
        shutil.copy2(d / "AuvPlant.fmu", tmp_path / "keep.fmu")
        d.chmod(0o755)
        (d / "AuvPlant.fmu").unlink()
        before.pop("AuvPlant.fmu")
        d.chmod(0o555)
        if os.geteuid() == 0:  # root ignores the mode bits: refuse the write as the kernel would
            def refuse(src, dest, doc, slave):
                raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(dest))
            monkeypatch.setattr(cbuild, "_postprocess", refuse)
        code, out, err = cli(capsys, "build", "--fmu-dir", d)
        assert code == 1
        target = d / "AuvPlant.fmu"
        assert one_error_line(err) == (f"cosim: error: cannot write {target}: Permission denied "
                                       f"({target}.tmp)")
        assert snapshot(d) == before
    finally:
        d.chmod(0o755)


# --- 4. Ctrl-C -----------------------------------------------------------------------------------------

def test_interrupted_build_message_and_state(fmu_dir, tmp_path, capsys, monkeypatch):
    d = tmp_path / "fmus"
    real = cbuild._build_to
    calls = []

    def interrupt_third(slave, dest):
        calls.append(slave.class_name)
        if len(calls) == 3:
            Path(dest).write_bytes(b"PK half written")
            raise KeyboardInterrupt
        real(slave, dest)

    monkeypatch.setattr(cbuild, "_build_to", interrupt_third)
    code, out, err = cli(capsys, "build", "--fmu-dir", d, "--force")
    assert code == 130
    assert one_error_line(err) == "cosim: build interrupted; 2 FMUs built, the rest will be built next time"
    assert assert_consistent(d) == set(calls[:2])
    monkeypatch.setattr(cbuild, "_build_to", real)
    assert rebuilt(build_all(d)) == EXPECTED - set(calls[:2])
    assert assert_consistent(d) == EXPECTED


def test_interrupted_validation(fmu_dir, capsys, monkeypatch):
    def interrupt(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(cbuild, "validate_one", interrupt)
    code, out, err = cli(capsys, "validate", "--fmu-dir", fmu_dir)
    assert code == 130
    assert one_error_line(err) == "cosim: validation interrupted; no FMU was changed"


def _sigint_build(folder, cwd):
    """Start ``python -m cosim build --force``, SIGINT it once its first FMU exists."""
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "build", "--fmu-dir", str(folder), "--force"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
                            preexec_fn=default_sigint)
    try:
        wait_for(lambda: proc.poll() is not None or any(folder.glob("*.fmu")), what="the first FMU")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def test_sigint_during_build_keeps_every_finished_fmu(tmp_path):
    # the remaining eleven builds take ~0.4 s after the first FMU appears, the signal ~ms;
    # should the build still win the race (exit 0), it is tried again in a fresh folder
    for attempt in range(3):
        d = tmp_path / f"fmus{attempt}"
        code, out, err = _sigint_build(d, tmp_path)
        if code != 0:
            break
    assert code == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("cosim: build interrupted; ") and last.endswith(
        " built, the rest will be built next time"), err
    n = int(last.split("; ")[1].split()[0])
    present = assert_consistent(d)
    assert 1 <= len(present) < len(EXPECTED)
    # an interrupt between installing an FMU and counting it can leave one more than counted
    assert n in (len(present), len(present) - 1), (n, present)
    assert rebuilt(build_all(d)) == EXPECTED - present
    assert assert_consistent(d) == EXPECTED


# --- 5. files the build did not write -------------------------------------------------------------

def test_user_file_with_a_class_name_is_not_overwritten(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AuvPlant.fmu").write_bytes(b"my own AuvPlant, not a zip")
    doc = json.loads((d / "manifest.json").read_text())
    del doc["fmus"]["AuvPlant"]
    (d / "manifest.json").write_text(json.dumps(doc))
    (d / "notes.txt").write_text("mine")
    (d / "Mine.fmu").write_bytes(b"also mine")
    (d / "sub").mkdir()
    (d / "sub" / "x").write_text("mine")
    (d / "JointPID.fmu").unlink()  # something stale: the refusal comes before any build
    before = snapshot(d)

    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 2
    assert one_error_line(err) == (f"cosim: error: {d / 'AuvPlant.fmu'}: exists but was not built here "
                                   "(not in manifest.json); not overwriting it: move it away or build "
                                   "with --force")
    assert snapshot(d) == before and not (d / "JointPID.fmu").exists()

    code, out, err = cli(capsys, "build", "--fmu-dir", d, "--force")
    assert code == 0
    assert assert_consistent(d) == EXPECTED
    after = snapshot(d)
    for name in ("notes.txt", "Mine.fmu"):
        assert after[name] == before[name]
    assert (d / "sub" / "x").read_text() == "mine"
    assert set(after) == set(before) | {"JointPID.fmu"}


def test_foreign_fmu_renamed_to_a_class_name_is_refused(fmu_dir, tmp_path, capsys):
    d = tmp_path / "fmus"
    d.mkdir()
    shutil.copy2(fmu_dir / "JointPID.fmu", d / "AuvPlant.fmu")  # a valid FMU, another model
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 2
    assert "AuvPlant.fmu: exists but was not built here" in one_error_line(err)
    assert sorted(p.name for p in d.iterdir()) == ["AuvPlant.fmu"]


def test_lost_manifest_with_our_fmus_rebuilds(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "manifest.json").unlink()
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 0, err
    assert out.count("built: ") == 2 * len(EXPECTED)  # both editions (the FMI 3.0 ones are new in this folder)
    assert assert_consistent(d) == EXPECTED


def test_folder_or_link_with_a_class_name(fmu_dir, tmp_path, capsys):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AuvPlant.fmu").unlink()
    (d / "AuvPlant.fmu").mkdir()
    (d / "AuvPlant.fmu" / "mine.txt").write_text("mine")
    for extra in ([], ["--force"]):
        code, out, err = cli(capsys, "build", "--fmu-dir", d, *extra)
        assert code == 2
        assert one_error_line(err) == (f"cosim: error: {d / 'AuvPlant.fmu'}: is a folder, not an FMU file; "
                                       "the build does not replace folders: move it away")
        assert (d / "AuvPlant.fmu" / "mine.txt").read_text() == "mine"
    shutil.rmtree(d / "AuvPlant.fmu")
    mine = tmp_path / "mine.fmu"
    mine.write_bytes(b"mine")
    (d / "AuvPlant.fmu").symlink_to(mine)
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 2 and "is a symbolic link" in one_error_line(err)
    code, out, err = cli(capsys, "build", "--fmu-dir", d, "--force")
    assert code == 0
    assert mine.read_bytes() == b"mine"  # the link was replaced, not written through
    assert not (d / "AuvPlant.fmu").is_symlink() and assert_consistent(d) == EXPECTED


# --- 6. other careless cases ----------------------------------------------------------------------

def test_disk_full_while_writing_an_fmu(fmu_dir, tmp_path, capsys, monkeypatch):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AuvPlant.fmu").unlink()
    before = snapshot(d)

    def full(src, dest, doc, slave):
        Path(dest).write_bytes(b"PK\x03\x04 partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(cbuild, "_postprocess", full)
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    assert code == 1
    assert one_error_line(err) == f"cosim: error: cannot write {d / 'AuvPlant.fmu'}: No space left on device"
    assert snapshot(d) == before  # no partial FMU, no temporary file, manifest unchanged


def test_disk_full_while_writing_the_manifest(fmu_dir, tmp_path, capsys, monkeypatch):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AgvGuidance.fmu").unlink()
    (d / "AgvPlant.fmu").unlink()
    real = Path.write_text
    writes = []

    def write_text(self, *args, **kwargs):
        if self.name == "manifest.json.tmp":
            writes.append(self)
            if len(writes) == 2:
                real(self, "{ half")
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)
    code, out, err = cli(capsys, "build", "--fmu-dir", d)
    monkeypatch.undo()
    assert code == 1
    assert one_error_line(err) == f"cosim: error: cannot write {d / 'manifest.json'}: No space left on device"
    assert (d / "AgvGuidance.fmu").exists() and not (d / "AgvPlant.fmu").exists()
    assert assert_consistent(d) == EXPECTED - {"AgvPlant"}
    assert rebuilt(build_all(d)) == {"AgvPlant"}


def test_a_second_build_waits_for_the_first(fmu_dir, tmp_path):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AuvPlant.fmu").unlink()
    fd = os.open(d, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another build holds the folder
    messages, results = [], []
    worker = threading.Thread(target=lambda: results.append(build_all(d, log=messages.append)))
    try:
        worker.start()
        wait_for(lambda: any("waiting for another build" in m for m in messages), what="the wait notice")
        assert not (d / "AuvPlant.fmu").exists()
    finally:
        os.close(fd)
        worker.join(120)
    assert rebuilt(results[0]) == {"AuvPlant"}
    assert assert_consistent(d) == EXPECTED


def test_leftover_temporary_files_of_a_killed_build_are_removed(fmu_dir, tmp_path):
    d = copy_fmus(fmu_dir, tmp_path / "fmus")
    (d / "AuvPlant.fmu.tmp").write_bytes(b"PK half")
    (d / "manifest.json.tmp").write_text("{ half")
    (d / "other.tmp").write_text("mine")
    assert rebuilt(build_all(d)) == set()
    assert sorted(p.name for p in d.glob("*.tmp")) == ["other.tmp"]


def test_slave_with_a_syntax_error_is_one_line(tmp_path, capsys, monkeypatch):
    pkg = tmp_path / "pkg"
    (pkg / "slaves").mkdir(parents=True)
    (pkg / "slaves" / "bad_slave.py").write_text("class Bad(Fmi2Slave:\n    pass\n")
    monkeypatch.setattr(cbuild, "_package_dir", lambda name: pkg)
    code, out, err = cli(capsys, "build", "--fmu-dir", tmp_path / "fmus")
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"cosim: error: {pkg / 'slaves' / 'bad_slave.py'}: line 1: ")
