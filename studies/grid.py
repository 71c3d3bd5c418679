"""A study's algorithm and problem entries: spec strings or tables, COCO-style suites, grid
expansion and ``{name}`` placeholders (the format is in :mod:`optframe.studies.study`).
"""

from __future__ import annotations

import itertools
import re
from typing import Any

from optframe.errors import suggest

from .model import _NAME, ENTRY_KEYS, SUITE_GROUPS, SUITE_KEYS_ENTRY, Entry
from .validation import FieldChecks


class EntryChecks(FieldChecks):
    """Checks and expands the ``algorithms`` and ``problems`` lists into :class:`Entry` objects."""

    def entries(self, key: str, value: Any) -> tuple[Entry, ...]:
        if value is None:
            self.fail(key, f'missing: list the {key}, e.g. {key} = [{{ label = "...", spec = "..." }}]')
            return ()
        if not isinstance(value, list) or not value:
            self.fail(key, f"{value!r} must be a non-empty list of {{label, spec}} tables or spec strings")
            return ()
        out: list[Entry] = []
        for i, item in enumerate(value):
            out.extend(self.entry(f"{key}[{i}]", item))
        labels: dict[str, str] = {}
        for e in out:
            if e.label in labels:
                self.fail(
                    f"{e.key}.label",
                    f"{e.label!r} is used twice (also by {labels[e.label]}); labels name runs and must be unique",
                )
            labels.setdefault(e.label, e.key)
        return tuple(out)

    def entry(self, key: str, item: Any) -> list[Entry]:
        if isinstance(item, str):
            item = {"spec": item}
        if not isinstance(item, dict):
            self.fail(key, f"{item!r} must be a spec string or a table with label and spec")
            return []
        for k in item:
            if k not in ENTRY_KEYS:
                self.fail(f"{key}.{k}", suggest(k, ENTRY_KEYS, "key"))
        if "suite" in item:
            item = self.suite_entry(key, item)
            if item is None:
                return []
        spec = item.get("spec")
        if not isinstance(spec, str) or not spec.strip():
            self.fail(f"{key}.spec", f"{spec!r}: a non-empty spec string is required")
            return []
        label = item.get("label", spec)
        if not isinstance(label, str) or not label.strip():
            self.fail(f"{key}.label", f"{label!r} must be a non-empty string")
            return []
        tags = item.get("tags", {})
        if not isinstance(tags, dict):
            self.fail(f"{key}.tags", f"{tags!r} must be a table of scalars")
            return []
        stopping = item.get("stopping", {})
        x0 = self.x0(f"{key}.x0", item.get("x0"))
        only = self.only(f"{key}.problems", item.get("problems"))
        grid = self.grid(f"{key}.grid", item.get("grid", {}))
        out = []
        for n, values in enumerate(grid):
            where = key if len(grid) == 1 else f"{key} (grid point {n}: {_show(values)})"
            parts = {"label": label, "spec": spec, "stopping": stopping, "tags": tags, "problems": only}
            expanded = self.substitute(where, parts, values)
            if expanded is None:
                continue
            all_tags = {**values, **expanded["tags"]}
            for t, v in all_tags.items():
                if not isinstance(v, (str, int, float, bool)):
                    self.fail(f"{where}.tags.{t}", f"{v!r} must be a string, number or boolean")
            entry_stopping = self.stopping(f"{where}.stopping", expanded["stopping"])
            out.append(
                Entry(expanded["label"], expanded["spec"], entry_stopping, all_tags, where, x0, expanded["problems"])
            )
        return out

    def suite_entry(self, key: str, item: dict[str, Any]) -> dict[str, Any] | None:
        """A COCO-style suite as one problem entry: functions x dimensions x instances.

        ``suite = { name = "bbob", functions = "1-24", dimensions = [2, 5], instances = "1-5" }``
        becomes the grid of ``<name>:f{function}(n={n}, instance={instance})`` problems, labelled
        ``<name>-f{function}-{n}d-i{instance}``, with ``function``, ``n`` and ``instance`` as tags
        (and placeholders; also ``group``, COCO's function group, for the suites in
        :data:`SUITE_GROUPS`). ``functions`` and ``instances`` are lists of integers or ``"a-b"``
        ranges; ``dimensions`` lists integers, or tables with ``n`` and names of their own
        (``{ n = 5, max_evals = 5000 }``) for per-dimension settings such as the budget.
        """
        where = f"{key}.suite"
        suite = item["suite"]
        if not isinstance(suite, dict):
            self.fail(
                where,
                f'{suite!r} must be a table, e.g. suite = {{ name = "bbob", functions = "1-24", '
                'dimensions = [2, 5], instances = "1-5" }',
            )
            return None
        for k in suite:
            if k not in SUITE_KEYS_ENTRY:
                self.fail(f"{where}.{k}", suggest(k, SUITE_KEYS_ENTRY, "key"))
        if "spec" in item or "grid" in item:
            self.fail(where, "a suite entry makes its own spec and grid: remove spec and grid")
            return None
        name = suite.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            self.fail(f"{where}.name", f'{name!r} must be a problem family name, e.g. "bbob"')
            return None
        axes = [self.id_list(f"{where}.{k}", suite.get(k), k[:-1]) for k in ("functions", "instances")]
        dims = self.dimensions(f"{where}.dimensions", suite.get("dimensions"))
        ids, instances = axes
        if ids is None or instances is None or dims is None:
            return None
        functions: list[Any] = ids
        if name in SUITE_GROUPS:  # the group travels with the function, as a tag
            functions = [
                {"function": f, "group": next((g for a, b, g in SUITE_GROUPS[name] if a <= f <= b), "other")}
                for f in functions
            ]
        return {
            **item,
            "spec": f"{name}:f{{function}}(n={{n}}, instance={{instance}})",
            "label": item.get("label", f"{name}-f{{function}}-{{n}}d-i{{instance}}"),
            "grid": {"function": functions, "n": dims, "instance": instances},
        }

    def id_list(self, key: str, value: Any, what: str) -> list[int] | None:
        """Positive integers from a list (of integers and ``"a-b"`` ranges) or one range string."""
        items = value if isinstance(value, list) else [value]
        out: list[int] = []
        for v in items:
            m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", v) if isinstance(v, str) else None
            a, b = (int(m.group(1)), int(m.group(2) or m.group(1))) if m else (0, 0)
            if m and 1 <= a <= b:
                out.extend(range(a, b + 1))
            elif isinstance(v, int) and not isinstance(v, bool) and v >= 1:
                out.append(v)
            else:
                self.fail(key, f'{v!r}: each {what} must be a positive integer or a range "a-b" (a <= b)')
                return None
        if not out or len(set(out)) != len(out):
            self.fail(key, f"{value!r} must name each {what} once (and at least one)")
            return None
        return out

    def dimensions(self, key: str, value: Any) -> list[Any] | None:
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            if all(isinstance(v.get("n"), int) and v["n"] >= 1 for v in value) and len({tuple(v) for v in value}) == 1:
                return [dict(v) for v in value]
        elif (
            isinstance(value, list)
            and value
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in value)
        ):
            return [{"n": v} for v in value]
        self.fail(
            key,
            f"{value!r} must be a list of dimensions, e.g. [2, 5, 10], or of tables that all set n "
            "and the same names, e.g. [{ n = 2, max_evals = 2000 }, { n = 5, max_evals = 5000 }]",
        )
        return None

    def only(self, key: str, value: Any) -> tuple[str, ...] | None:
        if value is None:
            return None
        if not key.startswith("algorithms"):
            self.fail(key, "problems belongs to an algorithm entry (the problem labels it runs on)")
            return None
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            self.fail(key, f"{value!r} must be a non-empty list of problem labels")
            return None
        return tuple(value)

    def x0(self, key: str, value: Any) -> tuple[Any, ...] | None:
        if value is None:
            return None
        if key.startswith("algorithms"):
            self.fail(key, "x0 belongs to a problem entry (every algorithm then starts there)")
            return None
        population = isinstance(value, list) and bool(value) and all(isinstance(v, list) for v in value)
        rows = value if population else [value]
        ok = all(
            isinstance(r, list) and r and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
            for r in rows
        )
        if not ok or len({len(r) for r in rows}) != 1:
            self.fail(key, f"{value!r} must be a point (a list of numbers) or a population (a list of such lists)")
            return None
        if population:
            return tuple(tuple(float(v) for v in r) for r in rows)
        return tuple(float(v) for v in value)

    def grid(self, key: str, value: Any) -> list[dict[str, Any]]:
        """A table of lists gives every combination; a list of tables gives exactly those points."""
        if isinstance(value, list) and value and all(isinstance(v, dict) and v for v in value):
            if len({tuple(v) for v in value}) != 1:
                self.fail(key, "every point of a grid list must set the same names")
            return [dict(v) for v in value]
        if not isinstance(value, dict) or not all(isinstance(v, list) and v for v in value.values()):
            self.fail(
                key,
                f"{value!r} must be a table of non-empty lists (every combination), e.g. grid = "
                "{ step = [0.1, 0.5] }, or a list of tables (those points), e.g. grid = "
                "[{ k = 1, tol = 0.1 }, { k = 2, tol = 0.01 }]",
            )
            return [{}]
        axes: list[list[dict[str, Any]]] = []
        names: dict[str, str] = {}
        for axis, values in value.items():
            points = self.grid_axis(f"{key}.{axis}", axis, values)
            for name in points[0]:
                if name in names:
                    self.fail(f"{key}.{axis}", f"grid name {name!r} is also set by {names[name]!r}")
                names.setdefault(name, axis)
            axes.append(points)
        return [{k: v for point in combo for k, v in point.items()} for combo in itertools.product(*axes)]

    def grid_axis(self, key: str, axis: str, values: list[Any]) -> list[dict[str, Any]]:
        """One axis of a table grid: plain values of ``axis``, or a list of tables (names varied together)."""
        tables = [isinstance(v, dict) for v in values]
        if not any(tables):
            return [{axis: v} for v in values]
        if not all(tables) or not all(values) or len({tuple(v) for v in values}) != 1:
            self.fail(key, "a list of tables in a grid must hold only non-empty tables that all set the same names")
            return [{}]
        return [dict(v) for v in values]

    def substitute(self, where: str, parts: dict[str, Any], values: dict[str, Any]) -> dict[str, Any] | None:
        """Fill ``{name}`` placeholders with grid values (an exact ``"{name}"`` keeps the value's type)."""
        bad = False

        def fill(text: str, key: str) -> Any:
            nonlocal bad
            if not values:  # no grid: braces are literal (a spec may hold a dict literal)
                return text
            exact = re.fullmatch(r"\{(\w+)\}", text)
            if exact and exact.group(1) in values:
                return values[exact.group(1)]
            try:
                return text.format_map(values)
            except (KeyError, IndexError, ValueError) as exc:
                self.fail(
                    f"{where}.{key}",
                    f"{text!r}: bad placeholder {exc} (grid names: "
                    f"{', '.join(values) or 'none'}; write {{{{ and }}}} for braces)",
                )
                bad = True
                return None

        out: dict[str, Any] = {}
        for name in ("label", "spec"):
            out[name] = fill(parts[name], name)
        for name in ("stopping", "tags"):
            table = parts[name]
            if not isinstance(table, dict):
                self.fail(f"{where}.{name}", f"{table!r} must be a table")
                return None
            out[name] = {k: fill(v, f"{name}.{k}") if isinstance(v, str) else v for k, v in table.items()}
        only = parts.get("problems")
        out["problems"] = None if only is None else tuple(str(fill(v, "problems")) for v in only)
        if bad:
            return None
        if not isinstance(out["spec"], str) or not isinstance(out["label"], str):
            self.fail(where, "label and spec must stay strings after grid substitution")
            return None
        return out


def _show(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in values.items())
