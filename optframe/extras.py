"""Optional dependencies: import one, or fail with the pip command that installs it."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import OptframeError


class MissingExtraError(OptframeError, ImportError):
    """An optional dependency (an optframe extra) is not installed."""


def require(module: str, extra: str, who: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``pip install "optframe[extra]"``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f'{who} needs the optional package {module!r}, which is not installed: pip install "optframe[{extra}]"'
        ) from exc


def available(module: str) -> bool:
    """Whether ``module`` can be imported (for skipping tests and listing plugins)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True
