"""The runner's progress bar: runs done (stored ones included), failed, rate and ETA, on stderr."""

from __future__ import annotations

import sys
from typing import Any


class Progress:
    """A tqdm bar over a study's runs; off unless ``enabled`` (default: when stderr is a terminal)."""

    def __init__(self, total: int, done: int, failed: int, *, enabled: bool | None = None):
        self.failed = failed
        if enabled is None:
            enabled = sys.stderr.isatty()
        self.bar: Any = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, initial=done, unit="run", desc="runs", dynamic_ncols=True, file=sys.stderr, smoothing=0.05
            )
            self.bar.set_postfix(failed=failed, refresh=False)

    def update(self, failed: bool) -> None:
        if self.bar is None:
            return
        if failed:
            self.failed += 1
            self.bar.set_postfix(failed=self.failed, refresh=False)
        self.bar.update(1)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.close()
