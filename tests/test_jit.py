"""The JIT writes nothing into the user's working directory, cleans up at exit, and keeps a
cached library only in its cache folder, named by its source."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import casadi as ca, os, sys
from rsea_design import jit
x = ca.SX.sym("x")
f = jit.function("f", [x], [x ** 3], flags=["-O1"])
g = jit.function("g", [x], [x ** 2], flags=["-O1"], cache=True)
assert float(f(2.0)) == 8.0 and float(g(3.0)) == 9.0
print(jit._directory())
assert os.listdir(jit._directory()), "the uncached library is in the private folder"
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler for the JIT")
def test_jit_leaves_no_file_in_the_working_directory(tmp_path):
    work, cache = tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    env = {"RSEA_DESIGN_JIT_CACHE": str(cache), "PATH": shutil.os.environ["PATH"],
           "PYTHONPATH": shutil.os.environ.get("PYTHONPATH", "")}
    for run in range(2):
        proc = subprocess.run([sys.executable, "-c", SCRIPT], cwd=work, capture_output=True,
                              text=True, timeout=300, env=env)
        assert proc.returncode == 0, proc.stderr
        assert list(work.iterdir()) == []
        assert not Path(proc.stdout.strip()).exists()        # removed at exit
        assert "WARNING" not in proc.stderr
        libs = list(cache.iterdir())
        if run == 0:
            inode = libs[0].stat().st_ino
    # one library, g's, made by the first run and found by the second
    assert [p.name[:2] for p in libs] == ["g-"] and libs[0].suffix == ".so"
    assert libs[0].stat().st_ino == inode                    # not compiled again


def test_the_cache_folder_can_be_turned_off(monkeypatch):
    from rsea_design import jit

    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", "off")
    assert jit.cache_directory() is None
    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", "/some/where")
    assert jit.cache_directory() == Path("/some/where")


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler for the JIT")
def test_the_cache_keeps_the_last_used_and_finds_without_compiling(tmp_path, monkeypatch):
    import casadi as ca

    from rsea_design import jit

    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", str(tmp_path))
    monkeypatch.setattr(jit, "CACHE_KEPT", 2)
    x = ca.SX.sym("x")
    assert jit.compiled(ca.Function("h0", [x], [x]), build=False) is None   # nothing built
    for k in range(3):
        assert float(jit.function(f"h{k}", [x], [x * k], cache=True)(2.0)) == 2.0 * k
    assert sorted(p.name[:2] for p in tmp_path.iterdir()) == ["h1", "h2"]
    assert float(jit.compiled(ca.Function("h2", [x], [x * 2]), build=False)(3.0)) == 6.0


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler for the JIT")
def test_a_cached_library_others_could_write_is_not_loaded(tmp_path, monkeypatch):
    # a cached library is code: it is loaded only from a folder, and as a file, that no other
    # user can write; else the process compiles for itself (the result is the same)
    import casadi as ca

    from rsea_design import jit

    cache = tmp_path / "c"
    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", str(cache))
    x = ca.SX.sym("x")
    assert float(jit.function("s", [x], [x * x], cache=True)(3.0)) == 9.0
    assert cache.stat().st_mode & 0o777 == 0o700
    (lib,) = cache.glob("*.so")
    lib.chmod(0o666)                               # anyone may have replaced it
    assert jit.compiled(ca.Function("s", [x], [x * x]), build=False) is None
    assert float(jit.function("s", [x], [x * x], cache=True)(3.0)) == 9.0   # compiled again
    assert lib.stat().st_mode & 0o022 == 0          # and the cache holds this user's file
    cache.chmod(0o777)                             # a folder shared with everyone: not used
    assert jit.compiled(ca.Function("s", [x], [x * x]), build=False) is None


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler for the JIT")
@pytest.mark.parametrize("damage", ["removed", "truncated"])
def test_a_cached_library_gone_or_broken_at_load_is_compiled_again(tmp_path, monkeypatch, damage):
    # the cache keeps its 64 last used: another process's trimming may remove a library between
    # this process's check and its load (seen once in a parallel test run), or a full disk may
    # have left it short; the process then compiles it again, the same result
    import casadi as ca

    from rsea_design import jit

    cache = tmp_path / "c"
    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", str(cache))
    code = ("import casadi as ca; from rsea_design import jit; x = ca.SX.sym('x'); "
            f"jit.function('g_{damage}', [x], [x + 1], cache=True)")
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ})
    (lib,) = cache.glob("*.so")                     # made by another process, not loaded here
    real, calls = ca.external, []

    def trimmed_meanwhile(name, path):
        calls.append(path)
        if len(calls) > 1:                          # the library compiled again: untouched
            return real(name, path)
        if damage == "removed":
            Path(path).unlink(missing_ok=True)
        else:
            Path(path).write_bytes(b"\x7fELF")
        return real(name, path)

    monkeypatch.setattr(jit.ca, "external", trimmed_meanwhile, raising=True)
    x = ca.SX.sym("x")
    f = jit.compiled(ca.Function(f"g_{damage}", [x], [x + 1]))
    assert float(f(2.0)) == 3.0
    assert len(calls) == 2 and lib.exists()         # tried the cached one, then its rebuild
