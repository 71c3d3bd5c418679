"""The guard of the IK engine's numba cache (ik/engine_cache.py): numba keys a cached
kernel on its own file only, so a caller compiled with a callee from another file would load
stale machine code after the callee's file changed; the guard clears the cache files of the
engine's kernel modules when their combined source changed."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from optframe.ik import engine, engine_cache
from optframe.ik.engine_cache import STAMP, cache_dir_of, refresh_cache


def _touch(d: Path, *names: str) -> None:
    for name in names:
        (d / name).write_bytes(b"x")


def test_the_guard_clears_every_module_of_a_changed_source_and_nothing_else(tmp_path):
    a, b = tmp_path / "callee.py", tmp_path / "caller.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    ours = ["callee.f-1.py311.nbi", "callee.f-1.py311.1.nbc", "caller.g-3.py311.nbi", "caller.g-3.py311.2.nbc"]
    other = ["other.h-1.py311.nbi", "callee.cpython-311.pyc"]
    _touch(cache, *ours, *other)
    assert refresh_cache([a, b], cache)  # nothing recorded: entries of unknown sources go
    assert sorted(p.name for p in cache.iterdir()) == sorted(other + [STAMP])
    _touch(cache, *ours)
    assert not refresh_cache([a, b], cache)  # unchanged sources: the cache stays
    assert all((cache / name).exists() for name in ours)
    a.write_text("x = 11\n")  # the callee changed: the caller's entries go too
    assert refresh_cache([a, b], cache)
    assert not any((cache / name).exists() for name in ours)
    assert all((cache / name).exists() for name in other)
    assert not refresh_cache([a, b], cache)


def test_the_engine_guards_every_kernel_module():
    """Every ik module with cached kernels is among the guarded ones, so no kernel
    can be loaded with a stale callee; the digest recorded is that of the current sources."""
    here = Path(engine.__file__).parent
    guarded = {m.__name__.rsplit(".", 1)[1] for m in engine.KERNEL_MODULES}
    for path in here.glob("*.py"):
        if re.search(r"^@njit\(.*cache=True", path.read_text(), re.MULTILINE):
            assert path.stem in guarded, path.name
    cache = cache_dir_of(engine.engine_search)
    assert cache is not None and cache_dir_of(engine) is None  # (engine.py holds no kernels)
    sources = [Path(m.__file__) for m in engine.KERNEL_MODULES]
    assert (cache / STAMP).read_text() == engine_cache.sources_digest(sources)


PACKAGE_INIT = """
import importlib.util
import os
from . import callee, caller
if os.environ.get("GUARD"):  # the engine's guard module, loaded by path (light: no optframe import)
    spec = importlib.util.spec_from_file_location("engine_cache", os.environ["GUARD"])
    guard = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(guard)
    guard.guard_kernel_cache([callee, caller])
"""
CALLEE = "from numba import njit\n\n\n@njit(cache=True)\ndef f():\n    return {}\n"
CALLER = "from numba import njit\n\nfrom .callee import f\n\n\n@njit(cache=True)\ndef g():\n    return f() + 1000\n"


def _run(root: Path, guard: bool) -> int:
    env = dict(
        os.environ,
        PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""),
        GUARD=engine_cache.__file__ if guard else "",
    )
    env.pop("NUMBA_CACHE_DIR", None)  # (the cache beside the sources, as for the engine)
    out = subprocess.run(
        [sys.executable, "-c", "import pkg.caller as c; print(c.g())"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return int(out.stdout.split()[-1])


@pytest.mark.parametrize(
    "guards",
    [
        (True,),
        # without the guard numba loads the stale caller: the reason for the guard, recorded so
        # that the slow run fails once numba tracks callees itself (two more fresh processes)
        pytest.param((False, True), marks=pytest.mark.slow),
    ],
)
def test_a_caller_sees_its_edited_callee_through_the_cache(tmp_path, guards):
    """End to end, in fresh processes: a cached caller in one file, its callee in another. With
    the guard the caller sees the callee's edit."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent(PACKAGE_INIT))
    (pkg / "caller.py").write_text(CALLER)
    for guard in guards:
        (pkg / "callee.py").write_text(CALLEE.format(1))
        assert _run(tmp_path, guard) == 1001  # compiled and cached
        (pkg / "callee.py").write_text(CALLEE.format(22))  # (another size: numba's own stamp sees it)
        stale = 1001 if not guard else 1022
        assert _run(tmp_path, guard) == stale, "guarded" if guard else "numba now tracks callees"
