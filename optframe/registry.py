"""The plugin registry: names -> algorithm classes and problem factories, filled from entry points.

Entry-point groups ``optframe.algorithms`` and ``optframe.problems``. An entry point's object
is either

* one plugin (an :class:`~optframe.algorithm.Algorithm` subclass, an :class:`Alias`, or a problem
  factory), registered under the entry point's name, or
* a mapping ``{key: plugin}``, a family, registered as ``"<entry point name>:<key>"`` (this is
  how ``hedar:michalewicz`` or ``scipy:de`` are named).

The built-in plugins are registered this way too, from optframe's own ``pyproject.toml``.
Two plugins claiming one name is an error, never a silent override: that name is refused
(naming both claimants) while every other name keeps working. Entry points are indexed by
name and imported only when one of their names is asked for.

The registry stamps each algorithm class it loads with the name it loaded it under
(:attr:`Algorithm.registered_names <optframe.algorithm.Algorithm.registered_names>`), so the
contracts below it never ask the registry for a name: the registry sits above
:mod:`optframe.algorithm` and :mod:`optframe.problem`, and they never import it.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from .algorithm import Algorithm
from .errors import ParameterError, RegistryError, UnknownNameError, suggest
from .problem import Problem
from .spec import parse_stage

ALGORITHM_GROUP = "optframe.algorithms"
RUNTIME = "python"  # the source of plugins registered at run time
PROBLEM_GROUP = "optframe.problems"


@dataclass(frozen=True)
class Alias:
    """A registered name for a configured chain, e.g. ``em-mdfp`` -> ``em(m=10, max_iter=30)>mdfp``.

    Attributes
    ----------
    spec : str
        The chain the name stands for, as a spec string.
    doc : str
        A one-line description (shown by ``optframe list algorithms``).
    """

    spec: str
    doc: str = ""


@dataclass(frozen=True)
class Entry:
    name: str
    obj: Any
    source: str


class Registry:
    """Name -> plugin for one entry-point group, loaded on demand.

    The entry points are indexed by name at first use without importing anything; a plugin's
    module is imported only when its name is asked for (a family, ``"scipy:de"``, when one of
    its names is). A plugin that fails to load (or a name two plugins claim) is recorded as
    broken with its error: asking for that name raises the error, every other name still works,
    and :meth:`broken` lists them (``optframe list`` shows them).
    """

    def __init__(self, group: str, kind: str, check: Callable[[Any], str | None] | None = None):
        self.group = group
        self.kind = kind
        self.check = check  # obj -> why it is not a plugin of this kind (None: it is one)
        self._entries: dict[str, Entry] = {}  # loaded plugins (and ones added at run time)
        self._broken: dict[str, str] = {}  # name -> why it cannot be used
        self._index: dict[str, list[EntryPoint]] | None = None  # entry point name -> its entry points
        self._pending: set[str] = set()  # entry points not loaded yet

    # ----------------------------------------------------------------- lookup
    def get(self, name: str) -> Any:
        """The plugin registered as ``name`` (its entry point is loaded now if it is not yet)."""
        entry = self._entries.get(name)
        if entry is None:
            self._load_for(name)
            entry = self._entries.get(name)
        if entry is not None:
            return entry.obj
        if name in self._broken:
            raise RegistryError(self._broken[name])
        raise UnknownNameError(suggest(name, self.names(), self.kind)) from None

    def source(self, name: str) -> str:
        self.get(name)
        return self._entries[name].source

    def names(self) -> list[str]:
        """Every usable name (loads every entry point of the group; broken ones are left out)."""
        self._load_all()
        return sorted(self._entries)

    def broken(self) -> dict[str, str]:
        """Name -> error of every plugin that cannot be used (loads every entry point)."""
        self._load_all()
        return dict(sorted(self._broken.items()))

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        try:
            self.get(name)
        except (UnknownNameError, RegistryError):
            return False
        return True

    # ----------------------------------------------------------------- changes
    def add(self, name: str, obj: Any, source: str = RUNTIME) -> None:
        """Register ``obj`` under ``name``; refuses a name that is taken (or claimed by an entry point)."""
        self._load_for(name)
        if name in self._eps() or name in self._broken:
            raise RegistryError(
                f"duplicate {self.kind} name {name!r}: claimed by an installed plugin "
                f"({self._claimant(name)}) and again by {source}"
            )
        problem = self.check(obj) if self.check is not None else None
        if problem is not None:
            raise RegistryError(f"cannot register {self.kind} {name!r}: {problem}")
        self._add(name, obj, source)

    def remove(self, name: str) -> None:
        """Unregister ``name`` (for plugins added at run time, e.g. in tests)."""
        entry = self._entries.pop(name, None)
        if entry is not None:
            _unstamp(entry.obj, name)

    def reload(self) -> None:
        """Read the entry points again (e.g. after installing a plugin package); plugins
        registered at run time with :meth:`add` are kept.
        """
        runtime = [e for e in self._entries.values() if e.source == RUNTIME]
        self._entries.clear()
        self._broken.clear()
        self._index = None
        for entry in runtime:
            self._add(entry.name, entry.obj, entry.source)

    # ----------------------------------------------------------------- loading
    def _eps(self) -> dict[str, list[EntryPoint]]:
        if self._index is None:
            index: dict[str, list[EntryPoint]] = {}
            for ep in entry_points(group=self.group):
                index.setdefault(ep.name, []).append(ep)
            self._index = index
            self._pending = set(index)
        return self._index

    def _load_for(self, name: str) -> None:
        """Load the entry point that may define ``name``: its own, or its family's (``family:key``)."""
        index = self._eps()
        if name in index:
            self._load(name)
        family = name.partition(":")[0]
        if family != name and family in index:
            self._load(family)

    def _load_all(self) -> None:
        for name in sorted(self._eps()):
            self._load(name)

    def _load(self, ep_name: str) -> None:
        if ep_name not in self._pending:
            return
        self._pending.discard(ep_name)
        eps = self._eps()[ep_name]
        if len(eps) > 1:
            sources = " and again by ".join(_source(ep) for ep in eps)
            self._broken[ep_name] = f"duplicate {self.kind} name {ep_name!r}: registered by {sources}"
            return
        ep = eps[0]
        try:
            obj = ep.load()
        except Exception as exc:  # a broken plugin must not disable the others
            self._broken[ep_name] = (
                f"cannot load {self.kind} plugin {ep_name!r} from {_source(ep)}: {type(exc).__name__}: {exc}"
            )
            return
        members = (
            {f"{ep_name}:{key}": member for key, member in obj.items()} if isinstance(obj, Mapping) else {ep_name: obj}
        )
        for name, member in members.items():
            if name in self._entries:
                first = self._entries.pop(name)
                _unstamp(first.obj, name)
                self._broken[name] = (
                    f"duplicate {self.kind} name {name!r}: registered by {first.source} and again by {_source(ep)}"
                )
            elif name not in self._broken:
                problem = self.check(member) if self.check is not None else None
                if problem is None:
                    self._add(name, member, _source(ep))
                else:
                    self._broken[name] = f"{self.kind} plugin {name!r} from {_source(ep)}: {problem}"

    def _add(self, name: str, obj: Any, source: str) -> None:
        if name in self._entries:
            raise RegistryError(
                f"duplicate {self.kind} name {name!r}: registered by {self._entries[name].source} and again by {source}"
            )
        self._entries[name] = Entry(name, obj, source)
        if _is_algorithm_class(obj) and name not in obj.registered_names:  # stamp the name on the class
            obj.registered_names = (*obj.registered_names, name)

    def _claimant(self, name: str) -> str:
        if name in self._entries:
            return self._entries[name].source
        return ", ".join(_source(ep) for ep in self._eps().get(name, [])) or self._broken.get(name, "?")


def _source(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"{dist.name if dist else '?'} ({ep.value})"


def _is_algorithm_class(obj: Any) -> bool:
    return isinstance(obj, type) and issubclass(obj, Algorithm)


def _unstamp(obj: Any, name: str) -> None:
    """Take ``name`` off the class's stamped names (it is no longer registered under it)."""
    if _is_algorithm_class(obj):
        obj.registered_names = tuple(n for n in obj.registered_names if n != name)


def _not_an_algorithm(obj: Any) -> str | None:
    if isinstance(obj, Alias) or _is_algorithm_class(obj):
        return None
    return f"{obj!r} is not an Algorithm subclass or an Alias"


def _not_a_factory(obj: Any) -> str | None:
    return None if callable(obj) else f"{obj!r} is not a problem factory (a Problem subclass or a function)"


algorithms = Registry(ALGORITHM_GROUP, "algorithm", _not_an_algorithm)
problems = Registry(PROBLEM_GROUP, "problem", _not_a_factory)


def register_algorithm(name: str, cls: Any) -> None:
    """Register an algorithm class (or an :class:`Alias`) at run time, e.g. from a notebook.

    Parameters
    ----------
    name : str
        The name specs use (``name`` or ``name(key=value, ...)``).
    cls : type or Alias
        An :class:`~optframe.Algorithm` subclass, or an alias of a chain.
    """
    algorithms.add(name, cls)


def register_problem(name: str, factory: Callable[..., Any]) -> None:
    """Register a problem factory (a Problem subclass or a function returning a Problem).

    Parameters
    ----------
    name : str
        The name specs use (``name`` or ``name(key=value, ...)``).
    factory : callable
        Called with the spec's keyword arguments; returns a :class:`~optframe.Problem`.
    """
    problems.add(name, factory)


def make_problem(spec: str) -> Problem:
    """Build a problem from ``"name"`` or ``"name(key=value, ...)"``, e.g. ``hedar:michalewicz(n=5)``.

    Parameters
    ----------
    spec : str
        A registered problem name with optional keyword arguments.

    Returns
    -------
    Problem
        The problem; an unknown name or argument raises an error naming the valid ones.
    """
    stage = parse_stage(spec)
    factory = problems.get(stage.name)
    args, kwargs = _bind(factory, stage.kwargs, f"problem {stage.name!r}")
    problem = factory(*args, **kwargs)  # the factory's own errors are its own: let them through
    if not isinstance(problem, Problem):
        raise RegistryError(f"problem factory {stage.name!r} returned {type(problem).__name__}, not a Problem")
    return problem


def factory_parameters(factory: Callable[..., Any]) -> list[dict[str, Any]]:
    """Parameters of a problem factory with their defaults (for ``optframe list problems``)."""
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return []
    return [
        {"name": p.name, "default": None if p.default is inspect.Parameter.empty else p.default}
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    ]


def _bind(factory: Callable[..., Any], kwargs: dict[str, Any], who: str) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """Bind ``kwargs`` to the factory's signature before calling it: an unknown name (with the
    closest match) or a missing argument is the caller's error, raised as one line here.
    """
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):  # no signature to check: the call itself will tell
        return (), kwargs
    params = sig.parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        names = [n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
        for key in kwargs:
            if key not in names:
                raise UnknownNameError(f"{who}: " + suggest(key, names, "parameter"))
    try:
        bound = sig.bind(**kwargs)
    except TypeError as exc:
        raise ParameterError(f"{who}: {exc}") from None
    return bound.args, bound.kwargs
