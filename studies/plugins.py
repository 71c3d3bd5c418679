"""Study plugins: modules (or ``.py`` files) imported before a study runs, in every worker.

A plugin registers algorithms or problems with :func:`optframe.register_algorithm` /
:func:`optframe.register_problem` when imported, which lets a study use plugins that are not
installed through entry points. Worker processes (and Dask workers) start from a clean
interpreter, so the runner imports the study's plugins in each of them before the first run.

A reference is a module name (``"mypackage.plugins"``, importable on every worker) or a path to
a ``.py`` file (relative to the study file; the file must exist at the same path on workers).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

from optframe.errors import OptframeError

_loaded: dict[str, ModuleType] = {}


class PluginError(OptframeError, ImportError):
    """A study plugin that cannot be found or raised while being imported."""


def is_path(ref: str) -> bool:
    return ref.endswith(".py") or "/" in ref or "\\" in ref


def resolve_plugins(refs: Iterable[str], base: Path) -> tuple[str, ...]:
    """Module names unchanged; file paths made absolute (relative to ``base``) and checked to exist."""
    out = []
    for ref in refs:
        if is_path(ref):
            path = (base / ref).resolve()
            if not path.is_file():
                raise PluginError(f"plugin file {ref!r} not found (looked for {path})")
            out.append(str(path))
        else:
            out.append(ref)
    return tuple(out)


def load_plugins(refs: Iterable[str]) -> None:
    """Import each plugin once per process (later calls are free)."""
    for ref in refs:
        if ref not in _loaded:
            _loaded[ref] = _load_file(ref) if is_path(ref) else _load_module(ref)


def _load_module(name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except Exception as exc:
        raise PluginError(f"cannot import plugin module {name!r}: {type(exc).__name__}: {exc}") from exc


def _load_file(path: str) -> ModuleType:
    # A stable module name per file, so that importing the same file twice in one process
    # (e.g. from a second study) reuses the module instead of registering its plugins again.
    digest = hashlib.sha256(path.encode()).hexdigest()[:10]
    name = f"_optframe_plugin_{Path(path).stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"cannot import plugin file {path!r}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise PluginError(f"plugin file {path!r} raised {type(exc).__name__}: {exc}") from exc
    return module


def forget_plugins() -> None:
    """Forget the plugins imported so far, so that loading one again imports it afresh (for tests
    that remove what a plugin registered).
    """
    for ref in list(_loaded):
        module = _loaded.pop(ref)
        if is_path(ref):
            sys.modules.pop(module.__name__, None)
