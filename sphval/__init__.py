"""sphval: a validation and benchmark suite for weakly-compressible SPH dam-break flows.

The solver implements Yang & Peng, "Simulation of dam-break flow with SPH method"
(equation numbers as in ``docs/equations.md``) twice over one set of equations: a readable
NumPy reference backend (``scipy.spatial.cKDTree`` neighbour pairs, ``np.bincount``
scatter) and a compiled, parallel Numba backend (``sphval.solver.fast``, the default).

``__version__`` is the one place the version is written: ``pyproject.toml`` reads it.

The Python API (:mod:`sphval.api`, reference in ``docs/api.md``) is available here too:
``sphval.run``, ``sphval.load_run``, ``sphval.compare``, ``sphval.Results``,
``sphval.sweep``, ``sphval.report``, the ``plot_*`` functions and ``sphval.SphvalError``.
It is imported on first use, so ``import sphval`` alone stays light and every stage can
import ``__version__`` from here.
"""

import importlib
import types

__version__ = "0.1.0"

_API = ("FailedRunError", "Results", "Run", "Snapshot", "SphvalError", "Sweep", "compare", "load_run",
        "plot_front", "plot_sensor", "plot_snapshot", "report", "run", "sweep")

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    """The API's names (:mod:`sphval.api`), imported on first use."""
    if name in _API:  # by name, not an import statement: the root stays below every stage
        return getattr(importlib.import_module(f"{__name__}.api"), name)
    raise AttributeError(f"module 'sphval' has no attribute {name!r}")


class CallableReport(types.ModuleType):
    """The class of the report stage's package, ``sphval.report``: the subpackage and the
    API's :func:`sphval.api.report` share the name ``sphval.report``, so once the subpackage
    is imported (and the name is the module) calling it still builds a report."""

    def __call__(self, *args, **kwargs):
        """``sphval.api.report(*args, **kwargs)``."""
        return getattr(importlib.import_module(f"{__name__}.api"), "report")(*args, **kwargs)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
