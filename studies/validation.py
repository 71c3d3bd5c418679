"""Validation of a study file's single values: names, numbers, choices, stopping rules, plugins.

Each check records a ``(key, message)`` and returns a harmless default, so one pass reports every
mistake of a study file at once (:class:`~optframe.studies.model.StudyError`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from optframe.errors import suggest

from .model import _NAME, DEFAULT_TARGETS, STOPPING_KEYS, StudyError
from .plugins import PluginError, load_plugins, resolve_plugins


class FieldChecks:
    """The checks of single values of a parsed study; collects every problem instead of stopping at
    the first (:class:`~optframe.studies.study.Validator` puts the parts together).
    """

    def __init__(self, path: str, text: str, data: dict[str, Any]):
        self.path, self.text, self.data = path, text, data
        self.errors: list[tuple[str, str]] = []
        self.plugins_ok = True

    def fail(self, key: str, msg: str) -> None:
        if (key, msg) not in self.errors:  # a pair check may find the same fault for every algorithm
            self.errors.append((key, msg))

    def raise_if_failed(self) -> None:
        if self.errors:
            raise StudyError(self.path, self.errors)

    def name(self, value: Any) -> str:
        if value is None:
            self.fail("name", "missing: every study needs a name (it names the store results/<name>.sqlite)")
        elif not isinstance(value, str) or not _NAME.match(value):
            self.fail(
                "name",
                f"{value!r} is not a valid study name (letters, digits, '_', '-', '.'; it is used in file names)",
            )
        else:
            return value
        return ""

    # ------------------------------------------------------------------ scalars
    def integer(self, key: str, value: Any, low: int, high: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
            self.fail(key, f"{value!r} must be an integer >= {low}" + (f" and <= {high}" if high is not None else ""))
            return low
        return value

    def positive(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or math.isinf(value):
            self.fail(key, f"{value!r} must be a positive number")
            return 1.0
        return float(value)

    def choice(self, key: str, value: Any, choices: Sequence[str]) -> str:
        if value not in choices:
            self.fail(key, f"{value!r} must be one of {', '.join(map(repr, choices))}")
            return choices[0]
        return str(value)  # one of the choices

    def text_value(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            self.fail(key, f"{value!r} must be a string")
            return ""
        return value

    def targets(self, value: Any) -> tuple[float, ...]:
        if not isinstance(value, list) or not value:
            self.fail("targets", f"{value!r} must be a non-empty list of positive tolerances, e.g. [1e-1, 1e-3, 1e-6]")
            return DEFAULT_TARGETS
        out = tuple(self.positive(f"targets[{i}]", v) for i, v in enumerate(value))
        if len(set(out)) != len(out):
            self.fail("targets", f"{value!r} has repeated tolerances")
        return out

    # ------------------------------------------------------------------ tables
    def stopping(self, key: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, f"{value!r} must be a table of stopping rules ({', '.join(STOPPING_KEYS)})")
            return {}
        out: dict[str, Any] = {}
        for k, v in value.items():
            where = f"{key}.{k}"
            if k not in STOPPING_KEYS:
                self.fail(where, suggest(k, STOPPING_KEYS, "stopping rule"))
            elif k in ("max_evals", "max_iter"):
                out[k] = self.integer(where, v, low=1)
            elif k in ("gtol", "max_time"):
                out[k] = self.positive(where, v)
            elif k == "target_gap":
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or math.isinf(v):
                    self.fail(where, f"{v!r} must be a number >= 0 (stop once f <= f* + target_gap)")
                else:
                    out[k] = float(v)
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                self.fail(where, f"{v!r} must be a number (stop once f <= target)")
            else:
                out[k] = float(v)
        if "target" in out and "target_gap" in out:
            self.fail(key, "give target or target_gap, not both")
        return out

    def plugins(self, value: Any) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            self.fail("plugins", f"{value!r} must be a list of module names or .py file paths")
            self.plugins_ok = False
            return ()
        try:
            resolved = resolve_plugins(value, Path(self.path).parent)
            load_plugins(resolved)
        except PluginError as exc:
            self.fail("plugins", str(exc))
            self.plugins_ok = False
            return ()
        return resolved
