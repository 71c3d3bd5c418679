"""The ``optframe`` command line: a thin shell over the library.

Built-in commands: ``list`` and ``solve``. Errors print one line (set ``OPTFRAME_DEBUG=1`` for
the traceback). Further commands (``study``, ``ik``, ...) come from
the entry-point group ``optframe.commands``: each entry point names a function
``register(subparsers)`` that adds its sub-parser and sets ``func`` on it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Any

import numpy as np

from .errors import OptframeError
from .extras import MissingExtraError
from .registry import Alias, algorithms, factory_parameters, problems

COMMAND_GROUP = "optframe.commands"
#: Extra kinds for ``optframe list KIND``: entry point name -> function returning rows (dicts
#: with at least "name"; "summary" and "parameters" are shown when present).
LISTING_GROUP = "optframe.listings"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    return run_guarded(args)


def run_guarded(args: argparse.Namespace, interrupted: str = "interrupted") -> int:
    """Run a parsed command: library errors become one line on stderr (exit 2), not a traceback."""
    try:
        return int(args.func(args) or 0)
    except (OptframeError, ValueError, TypeError, FileNotFoundError) as exc:
        if os.environ.get("OPTFRAME_DEBUG"):
            raise
        print(f"optframe: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"optframe: {interrupted}", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")
        return 0
    except OSError as exc:  # a folder that cannot be made, a file that cannot be written: one line too
        if os.environ.get("OPTFRAME_DEBUG"):
            raise
        print(f"optframe: error: {exc}", file=sys.stderr)
        return 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="optframe", description="Pluggable bounded optimisation (EM-MDFP and friends)."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_list(sub)
    _add_solve(sub)
    for ep in entry_points(group=COMMAND_GROUP):
        try:
            register = ep.load()
        except MissingExtraError as exc:  # a wing whose extra is not installed: say so when it is used
            _add_missing(sub, ep.name, str(exc))
            continue
        except Exception as exc:  # a broken third-party command must not break the others
            print(f"optframe: warning: cannot load command {ep.name!r} ({ep.value}): {exc}", file=sys.stderr)
            continue
        register(sub)
    return parser


def _add_missing(sub: Any, name: str, why: str) -> None:
    """A command whose optional packages are missing: using it prints why (and the pip command)."""

    def explain(args: argparse.Namespace) -> int:
        print(f"optframe {name}: {why}", file=sys.stderr)
        return 2

    p = sub.add_parser(name, help=f"(not installed) {why}", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p.set_defaults(func=explain)


# ------------------------------------------------------------------------- list
def _listings() -> dict[str, Any]:
    kinds: dict[str, Any] = {"algorithms": describe_algorithms, "problems": describe_problems}
    for ep in entry_points(group=LISTING_GROUP):
        kinds.setdefault(ep.name, ep)
    return kinds


def _add_list(sub: Any) -> None:
    kinds = _listings()
    p = sub.add_parser("list", help=f"list registered {', '.join(kinds)} with their parameters")
    p.add_argument("what", choices=list(kinds))
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=_cmd_list)


def describe_algorithms() -> list[dict[str, Any]]:
    rows = []
    for name in algorithms.names():
        obj = algorithms.get(name)
        if isinstance(obj, Alias):
            rows.append({"name": name, "kind": "alias", "summary": obj.doc, "spec": obj.spec, "parameters": []})
        else:
            rows.append(
                {"name": name, "kind": obj.role, "summary": obj.summary(), "parameters": obj.params_type.describe()}
            )
    return rows + _broken_rows(algorithms)


def _broken_rows(registry: Any) -> list[dict[str, Any]]:
    """Plugins that cannot be used, each with its error (the others still work)."""
    return [
        {"name": name, "kind": "broken", "summary": error, "parameters": []}
        for name, error in registry.broken().items()
    ]


def describe_problems() -> list[dict[str, Any]]:
    rows = []
    for name in problems.names():
        factory = problems.get(name)
        doc = (getattr(factory, "__doc__", "") or "").strip().splitlines()
        rows.append({"name": name, "summary": doc[0] if doc else "", "parameters": factory_parameters(factory)})
    return rows + _broken_rows(problems)


def _cmd_list(args: argparse.Namespace) -> int:
    source = _listings()[args.what]
    rows = (source.load() if hasattr(source, "load") else source)()
    if args.json:
        print(json.dumps(rows, indent=1, default=repr))
        return 0
    for row in rows:
        head = f"{row['name']}"
        if row.get("kind"):
            head += f"  [{row['kind']}]"
        summary = row.get("summary") or row.get("title", "")
        print(f"{head}  {summary}")
        extras = {k: v for k, v in row.items() if k not in ("name", "kind", "summary", "title", "parameters", "spec")}
        for key, value in extras.items():
            print(f"    {key}: {value}")
        if row.get("spec"):
            print(f"    = {row['spec']}")
        for prm in row.get("parameters", []):
            typ = f": {prm['type']}" if "type" in prm else ""
            doc = f"  {prm['doc']}" if prm.get("doc") else ""
            print(f"    {prm['name']}{typ} = {prm['default']!r}{doc}")
    return 0


# ------------------------------------------------------------------------- solve
def _add_solve(sub: Any) -> None:
    from .minimize import DEFAULT_MAX_EVALS, DEFAULT_METHOD

    p = sub.add_parser("solve", help="minimise a registered problem")
    p.add_argument("problem", help='registry spec, e.g. "hedar:michalewicz(n=5)"')
    p.add_argument("--method", default=DEFAULT_METHOD, help=f"algorithm spec (default {DEFAULT_METHOD})")
    p.add_argument("--seed", type=int, default=None, help="seed of the run (default: fresh entropy)")
    p.add_argument("--max-evals", type=int, default=DEFAULT_MAX_EVALS, help="evaluation budget")
    p.add_argument("--max-time", type=float, default=None, help="wall-time limit in seconds")
    p.add_argument("--target", type=float, default=None, help="stop once f <= TARGET")
    p.add_argument("--x0", type=float, nargs="+", default=None, help="start point")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_solve)


def _cmd_solve(args: argparse.Namespace) -> int:
    from .minimize import minimize

    options = {k: v for k, v in (("max_time", args.max_time), ("target", args.target)) if v is not None}
    result = minimize(args.problem, method=args.method, x0=args.x0, seed=args.seed, max_evals=args.max_evals, **options)
    if args.json:
        print(json.dumps(result.to_dict(), indent=1, default=_json_default))
    else:
        print(result)
    return 0  # the run completed; whether it succeeded is in the output


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return repr(value)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
