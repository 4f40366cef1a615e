"""How a run is executed - backend and threads - as opposed to what it computes.

An :class:`Execution` is not part of the physics: it is *not* a :class:`SimConfig` field,
does not enter ``config.json`` or the cache key, and is recorded in ``meta.json`` instead.
Both backends compute the same equations; they differ in the order of floating-point sums
(tests/solver/test_fast_backend.py bounds the difference).

* ``backend``: ``"numba"`` (default) - compiled, parallel gather loops
  (:mod:`sphval.solver.fast`); ``"numpy"`` - the readable reference
  (:mod:`sphval.solver.rhs`, docs/equations.md), one core.
* ``threads``: threads of the numba backend; 0 = every core this process may use.
  The result does not depend on it (bit for bit).

Environment: ``SPHVAL_BACKEND`` and ``SPHVAL_THREADS`` give the defaults; command-line
options (``--backend``, ``--threads``) override them. A thread count above what numba can
start (:func:`thread_limit`) is clamped to it, with a warning on stderr that says so.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import asdict, dataclass

from .config import ConfigError

BACKENDS = ("numba", "numpy")
DEFAULT_BACKEND = "numba"


def available_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def thread_limit() -> int:
    """The most threads the numba backend can start: numba's ``NUMBA_NUM_THREADS`` (its
    default is the machine's cores); the cores this process may use without numba."""
    try:
        import numba
    except ImportError:
        return available_cores()
    return max(int(numba.config.NUMBA_NUM_THREADS), 1)  # type: ignore[attr-defined]  # set from the environment when numba.config is imported


@dataclass(frozen=True)
class Execution:
    backend: str = DEFAULT_BACKEND
    threads: int = 0  # 0: all available cores

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ConfigError(f"backend={self.backend!r} is not known; allowed: {', '.join(BACKENDS)}")
        # the row `threads` of the bounds table (0 = all cores)
        from .bounds import check

        object.__setattr__(self, "threads", int(check("threads", self.threads)))

    @property
    def n_threads(self) -> int:
        """Threads actually used: 1 for numpy, else ``threads`` or every core."""
        if self.backend == "numpy":
            return 1
        return self.threads if self.threads > 0 else available_cores()

    def to_dict(self) -> dict:
        d = asdict(self)
        d["threads"] = self.n_threads
        return d

    @classmethod
    def from_env(cls, backend: str | None = None, threads: int | None = None) -> Execution:
        """Explicit values, else SPHVAL_BACKEND / SPHVAL_THREADS, else the defaults; a
        thread count above :func:`thread_limit` is clamped to it with a warning."""
        if backend is None:
            backend = os.environ.get("SPHVAL_BACKEND", "").strip() or DEFAULT_BACKEND
        source = "--threads"
        if threads is None:
            threads, source = env_threads(), "SPHVAL_THREADS"
            threads = 0 if threads is None else threads
        ex = cls(backend, threads)
        if ex.backend == "numba" and ex.threads > 0:
            limit = thread_limit()
            if ex.threads > limit:
                sys.stderr.write(f"sphval: warning: {source}={ex.threads} is more threads than "
                                 f"numba can start here (NUMBA_NUM_THREADS = {limit}); using "
                                 f"{limit}\n")
                ex = cls(ex.backend, limit)
        return ex

    @classmethod
    def from_dict(cls, d: dict | None) -> Execution:
        if not d:
            return cls.from_env()
        return cls(d.get("backend", DEFAULT_BACKEND), int(d.get("threads", 0)))


def check_execution(backend: str | None = None, threads: int | None = None) -> None:
    """``backend`` and ``threads`` (or ``SPHVAL_BACKEND`` and ``SPHVAL_THREADS``) checked as
    :meth:`Execution.from_env` checks them, without the clamp and its warning (that comes
    when the runs' execution is made): so a command refuses them before writing anything."""
    env_backend = os.environ.get("SPHVAL_BACKEND", "").strip()
    Execution(backend or env_backend or DEFAULT_BACKEND,
              threads if threads is not None else (env_threads() or 0))


def env_threads() -> int | None:
    """``SPHVAL_THREADS`` as an integer >= 0; None when it is unset or empty."""
    text = os.environ.get("SPHVAL_THREADS", "").strip()
    if not text:
        return None
    from .bounds import check  # the row `threads` of the bounds table

    return int(check("threads", text, "SPHVAL_THREADS"))


class PhaseClock:
    """Wall seconds a backend spends in each phase of the time loop (``neighbours``, the
    pair passes, ...), for ``sphval bench``'s profile and each run's ``meta.json``. A few
    clock reads per step: nothing measurable beside a step of milliseconds."""

    def __init__(self):
        self.seconds: dict[str, float] = {}

    def add(self, phase: str, since: float) -> float:
        """Charge the time since ``since`` (a ``time.perf_counter()``) to ``phase``; returns
        the current clock, the start of the next phase."""
        now = time.perf_counter()
        self.seconds[phase] = self.seconds.get(phase, 0.0) + (now - since)
        return now

    def reset(self) -> None:
        self.seconds.clear()
