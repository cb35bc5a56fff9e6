"""The master's compiled per-step helper: compiled on demand into the cache, or absent."""
from __future__ import annotations

import shutil

import pytest

import cosim.engine.native as native


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """No helper loaded yet, and an empty cache folder."""
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("COSIM_NATIVE", raising=False)
    return tmp_path / "cache" / "adrc-cosim"


@pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")), reason="no C compiler")
def test_compiled_into_the_cache_on_first_use_then_reused(fresh, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    fn = native.step_function()
    assert fn is not None
    built = list(fresh.glob("native_step-*.so"))
    assert len(built) == 1 and not list(fresh.glob("*.tmp*"))
    stamp = built[0].stat().st_mtime_ns
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setenv("CC", "/nonexistent/cc")  # a cached build needs no compiler
    assert native.step_function() is not None
    assert built[0].stat().st_mtime_ns == stamp


def test_without_a_compiler_the_master_falls_back(fresh, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    assert native.step_function() is None
    assert not list(fresh.glob("*.so"))


def test_disabled_by_the_environment(fresh, monkeypatch):
    monkeypatch.setenv("COSIM_NATIVE", "0")
    assert native.step_function() is None


@pytest.mark.parametrize("compiler", [True, False])
def test_a_broken_cached_library_is_rebuilt_or_not_used(compiler, fresh, monkeypatch):
    if compiler and not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler")
    if compiler:
        monkeypatch.delenv("CC", raising=False)
    else:
        monkeypatch.setenv("CC", "/nonexistent/cc")
    path = native.library_path()
    assert path.parent == fresh
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not a shared library")
    assert (native.step_function() is not None) is compiler


@pytest.mark.parametrize("value", ["relcache", "./relcache", "~/relcache"])
def test_a_relative_xdg_cache_home_is_ignored_not_the_working_directory(value, monkeypatch, tmp_path):
    """B29: the rule of cosim.locations.xdg_dir, not a folder under the working directory."""
    cwd, home = tmp_path / "cwd", tmp_path / "home"
    cwd.mkdir()
    home.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_CACHE_HOME", value)
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.delenv("COSIM_NATIVE", raising=False)
    path = native.library_path()
    assert path.parent == home / ".cache" / "adrc-cosim"
    if shutil.which("cc") or shutil.which("gcc"):
        monkeypatch.delenv("CC", raising=False)
        assert native.step_function() is not None
        assert path.is_file()
    assert list(cwd.iterdir()) == []


def test_a_relative_home_means_no_cache_and_the_python_loop(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HOME", "relhome")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.delenv("COSIM_NATIVE", raising=False)
    assert native.step_function() is None
    assert list(tmp_path.iterdir()) == []
