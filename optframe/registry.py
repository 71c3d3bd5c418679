"""The plugin registry: names -> algorithm classes and problem factories, filled from entry points.

Entry-point groups ``optframe.algorithms`` and ``optframe.problems``. An entry point's object
is either

* one plugin (an :class:`~optframe.algorithm.Algorithm` subclass, an :class:`Alias`, or a problem
  factory), registered under the entry point's name, or
* a mapping ``{key: plugin}``, a family, registered as ``"<entry point name>:<key>"`` (this is
  how ``hedar:michalewicz`` or ``scipy:de`` are named).

The built-in plugins are registered this way too, from optframe's own ``pyproject.toml``.
Two plugins claiming one name is an error, never a silent override.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from .errors import ParameterError, RegistryError, UnknownNameError, suggest

ALGORITHM_GROUP = "optframe.algorithms"
RUNTIME = "python"  # the source of plugins registered at run time
PROBLEM_GROUP = "optframe.problems"


@dataclass(frozen=True)
class Alias:
    """A registered name for a configured chain, e.g. ``em-mdfp`` -> ``em(m=10, max_iter=30)>mdfp``."""

    spec: str
    doc: str = ""


@dataclass(frozen=True)
class Entry:
    name: str
    obj: Any
    source: str


class Registry:
    """Name -> plugin for one entry-point group (loaded on first use)."""

    def __init__(self, group: str, kind: str):
        self.group = group
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._loaded = False

    def add(self, name: str, obj: Any, source: str = RUNTIME) -> None:
        """Register ``obj`` under ``name``; refuses a name that is taken."""
        self._load()
        self._add(name, obj, source)

    def remove(self, name: str) -> None:
        """Unregister ``name`` (for plugins added at run time, e.g. in tests)."""
        self._load()
        self._entries.pop(name, None)

    def get(self, name: str) -> Any:
        self._load()
        try:
            return self._entries[name].obj
        except KeyError:
            raise UnknownNameError(suggest(name, self._entries, self.kind)) from None

    def source(self, name: str) -> str:
        self._load()
        return self._entries[name].source

    def names(self) -> list[str]:
        self._load()
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries

    def reload(self) -> None:
        """Read the entry points again (e.g. after installing a plugin package); plugins
        registered at run time with :meth:`add` are kept."""
        runtime = [e for e in self._entries.values() if e.source == RUNTIME]
        self._entries.clear()
        self._loaded = False
        self._load()
        for entry in runtime:
            self._add(entry.name, entry.obj, entry.source)

    def _add(self, name: str, obj: Any, source: str) -> None:
        if name in self._entries:
            raise RegistryError(
                f"duplicate {self.kind} name {name!r}: registered by {self._entries[name].source} "
                f"and again by {source}"
            )
        self._entries[name] = Entry(name, obj, source)

    def _load(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for ep in entry_points(group=self.group):
            dist = getattr(ep, "dist", None)
            source = f"{dist.name if dist else '?'} ({ep.value})"
            try:
                obj = ep.load()
            except Exception as exc:
                self._loaded = False
                self._entries.clear()
                raise RegistryError(f"cannot load {self.kind} plugin {ep.name!r} from {source}: {exc}") from exc
            if isinstance(obj, Mapping):
                for key, member in obj.items():
                    self._add(f"{ep.name}:{key}", member, source)
            else:
                self._add(ep.name, obj, source)


algorithms = Registry(ALGORITHM_GROUP, "algorithm")
problems = Registry(PROBLEM_GROUP, "problem")


def register_algorithm(name: str, cls: Any) -> None:
    """Register an algorithm class (or an :class:`Alias`) at run time, e.g. from a notebook."""
    algorithms.add(name, cls)


def register_problem(name: str, factory: Callable[..., Any]) -> None:
    """Register a problem factory (a Problem subclass or a function returning a Problem)."""
    problems.add(name, factory)


def make_problem(spec: str) -> Any:
    """Build a problem from ``"name"`` or ``"name(key=value, ...)"``, e.g. ``hedar:michalewicz(n=5)``."""
    from .problem import Problem
    from .spec import parse_stage

    stage = parse_stage(spec)
    factory = problems.get(stage.name)
    _check_kwargs(factory, stage.kwargs, f"problem {stage.name!r}")
    try:
        problem = factory(**stage.kwargs)
    except TypeError as exc:
        raise ParameterError(f"problem {stage.name!r}: {exc}") from None
    if not isinstance(problem, Problem):
        raise RegistryError(f"problem factory {stage.name!r} returned {type(problem).__name__}, not a Problem")
    return problem


def factory_parameters(factory: Callable[..., Any]) -> list[dict[str, Any]]:
    """Parameters of a problem factory with their defaults (for ``optframe list problems``)."""
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return []
    return [{"name": p.name, "default": None if p.default is inspect.Parameter.empty else p.default}
            for p in sig.parameters.values() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def _check_kwargs(factory: Callable[..., Any], kwargs: dict[str, Any], who: str) -> None:
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return
    names = [n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    for key in kwargs:
        if key not in names:
            raise UnknownNameError(f"{who}: " + suggest(key, names, "parameter"))
