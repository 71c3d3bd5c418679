"""Checks across a study's entries: problem labels, the study's size, and every chain and problem
built once, with the (algorithm, problem) pairs that cannot run together.
"""

from __future__ import annotations

from typing import Any

from optframe.errors import OptframeError, suggest

from .model import MAX_RUNS, Entry
from .validation import FieldChecks


class PairChecks(FieldChecks):
    """Checks that need several entries, or the built chains and problems."""

    def check_only(self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...]) -> None:
        labels = [p.label for p in problems]
        for a in algorithms:
            for name in a.only or ():
                if name not in labels:
                    self.fail(f"{a.key}.problems", suggest(name, labels, "problem label"))
            if a.only is not None and problems and not any(a.runs_on(p) for p in problems):
                self.fail(f"{a.key}.problems", "runs on no problem")

    def check_size(self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...], reps: int) -> None:
        pairs = sum(a.runs_on(p) for a in algorithms for p in problems)
        if pairs * reps > MAX_RUNS:
            self.fail(
                "repetitions",
                f"{pairs} pairs x {reps} repetitions = {pairs * reps} runs is more than {MAX_RUNS}: split the study",
            )

    def build(
        self, algorithms: tuple[Entry, ...], problems: tuple[Entry, ...], stopping: dict[str, Any], start: str
    ) -> dict[str, float | None]:
        """Build every chain and problem once; check the pairs that cannot run together."""
        from optframe.chain import build_chain
        from optframe.registry import make_problem

        chains = {}
        for a in algorithms:
            try:
                chains[a.label] = build_chain(a.spec)
            except Exception as exc:  # any plugin error is a study error, reported with its key
                self.fail(f"{a.key}.spec", f"{a.spec!r}: {_why(exc)}")
        built = {}
        for p in problems:
            try:
                built[p.label] = make_problem(p.spec)
            except Exception as exc:
                self.fail(f"{p.key}.spec", f"{p.spec!r}: {_why(exc)}")
        for p in problems:
            if p.x0 is not None and p.label in built:
                self.check_x0(p, built[p.label])
            for a in algorithms:
                if p.label in built and a.label in chains and a.runs_on(p):
                    merged = {**stopping, **p.stopping, **a.stopping}
                    self.check_pair(a, p, chains[a.label], built[p.label], merged, start)
        return {label: problem.f_star for label, problem in built.items()}

    def check_x0(self, p: Entry, problem: Any) -> None:
        from optframe.algorithm import Start

        try:
            Start.of(p.x0, problem.lower, problem.upper, p.label)
        except ValueError as exc:
            self.fail(f"{p.key}.x0", str(exc))

    def check_pair(self, a: Entry, p: Entry, chain: Any, problem: Any, stopping: dict[str, Any], start: str) -> None:
        if "target_gap" in stopping and problem.f_star is None:
            self.fail(
                f"{p.key}.spec",
                f"{p.spec!r} has no known f* (f_star), so stopping.target_gap cannot be used "
                "with it; use stopping.target instead",
            )
        if p.x0 is not None:
            return
        first = chain.stages[0]
        if start == "none" and first.needs_finite_bounds and not problem.has_finite_bounds:
            self.fail(
                f"{a.key}.spec",
                f"{a.spec!r} starts with {first.name!r}, which needs finite bounds, but problem "
                f'{p.label!r} has infinite ones; set start = "uniform" or bound the problem',
            )


def _why(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if isinstance(exc, OptframeError) else f"{type(exc).__name__}: {text}"
