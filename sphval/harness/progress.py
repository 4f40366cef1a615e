"""A sweep's one-line progress report on a terminal (runs done, failed, pending, ETA)."""

from __future__ import annotations

import math
import sys
import time

from ..io.rundir import FAILED


def fmt_seconds(s: float) -> str:
    """A duration as seconds, minutes or hours."""
    if not math.isfinite(s):
        return "?"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


class SweepProgress:
    """One status line on a terminal (stderr); silent otherwise. ``todo`` are the planned
    runs (each with its cost estimate ``est``)."""

    def __init__(self, name: str, todo: list, jobs: int, enabled: bool | None = None):
        self.name = name
        self.total_cost = sum(p.est.seconds for p in todo) or 1e-9
        self.n = len(todo)
        self.jobs = max(jobs, 1)
        self.done = self.failed = 0
        self.cost_done = 0.0
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.last = 0.0

    def finished(self, p, status: str) -> None:
        self.done += 1
        self.failed += status == FAILED
        self.cost_done += p.est.seconds
        self.update(force=True)

    def update(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < 1.0:
            return
        self.last = now
        elapsed = now - self.start
        remaining = self.total_cost - self.cost_done
        if self.cost_done > 0:
            eta = remaining * elapsed / self.cost_done
        else:
            eta = max(remaining / self.jobs - elapsed, 0.0)
        sys.stderr.write(
            f"\r{self.name}: {self.done - self.failed} done, {self.failed} failed, "
            f"{self.n - self.done} pending  elapsed {fmt_seconds(elapsed)}  "
            f"ETA {fmt_seconds(eta)}   ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()
