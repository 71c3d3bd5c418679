"""A guard for numba's on-disk cache of the IK engine's kernels.

numba's ``cache=True`` keys a compiled function on its own source file only (its modification
time and size). A kernel compiled with a callee from another module carries that callee's
machine code, so after an edit of the callee's file the caller's cache entry still loads, stale.
The engine's kernels span three modules (engine_kernels, engine_lm, engine_search), so
:func:`guard_kernel_cache` runs when :mod:`.engine` is imported, before any kernel is called
(numba loads a cache entry at a function's first call): it hashes the modules' sources together
and, when the digest differs from the one recorded beside numba's cache files (or none is
recorded), deletes those modules' cache files (``.nbi`` index and ``.nbc`` data) and records the
new digest. numba then compiles the kernels afresh, once, and caches them again. An unchanged
tree costs one SHA-256 of ~30 kB per process.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import ModuleType

#: The file, in numba's cache directory, recording the digest of the sources its entries were
#: compiled from.
STAMP = "optframe-ik-engine.sha256"


def sources_digest(sources: Iterable[Path]) -> str:
    """SHA-256 of the files' names and contents (in name order)."""
    h = hashlib.sha256()
    for path in sorted(Path(p) for p in sources):
        h.update(path.name.encode() + b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()


def refresh_cache(sources: Sequence[Path], cache_dir: Path, stamp: str = STAMP) -> bool:
    """Delete numba's cache files of the modules ``sources`` in ``cache_dir`` when the digest
    of ``sources`` differs from the one recorded in ``cache_dir / stamp``, then record it.

    Returns True if the cache was cleared. A cache directory that cannot be written is left
    alone (numba does not write there either).
    """
    digest = sources_digest(sources)
    record = cache_dir / stamp
    try:
        if record.read_text() == digest:
            return False
    except OSError:
        pass  # (none recorded: the entries are of unknown sources)
    stems = {Path(p).stem for p in sources}
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for f in cache_dir.iterdir():
            # numba names them <module>.<function>-<line>.py<version>[.<n>].nbi/.nbc
            if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in stems:
                f.unlink(missing_ok=True)
        record.write_text(digest)
    except OSError:
        return False
    return True


def cache_dir_of(module: ModuleType) -> Path | None:
    """numba's cache directory of a module's ``cache=True`` kernels (None if it has none)."""
    for value in vars(module).values():
        path = getattr(getattr(value, "_cache", None), "_cache_path", None)  # (numba's FunctionCache)
        if isinstance(path, str) and getattr(value, "__module__", None) == module.__name__:
            return Path(path)
    return None


def guard_kernel_cache(modules: Sequence[ModuleType]) -> bool:
    """:func:`refresh_cache` for kernel modules that call each other, before any of their
    kernels runs; returns True if a stale cache was cleared.
    """
    by_dir: dict[Path, list[Path]] = {}
    for m in modules:
        where = cache_dir_of(m)
        if where is not None and m.__file__ is not None:
            by_dir.setdefault(where, []).append(Path(m.__file__))
    sources = [Path(m.__file__) for m in modules if m.__file__ is not None]
    cleared = False
    for where in by_dir:
        # Every module's source counts in every directory: a callee's edit invalidates callers.
        cleared = refresh_cache(sources, where) or cleared
    return cleared
