"""The Python API: run a case, load a run, compare it, sweep an experiment, read the result
cache, build a report and draw the report's figures, from a script or a notebook.

Every function here is a thin layer over the stages the command line uses
(:func:`sphval.io.runner.run_to_directory`, :mod:`sphval.io.rundir`,
:func:`sphval.validation.compare.compare_run`, :mod:`sphval.harness.sweep` and
:mod:`sphval.harness.cache`, :mod:`sphval.report`), and ``sphval run``, ``compare``,
``sweep`` and ``report`` call these same functions, so both give the same files and numbers.
Bad input raises :class:`SphvalError` with the message the command line prints (after
``sphval: error:``), before anything is written. Every run that is read (:func:`load_run`,
:func:`compare`, :class:`Results`) is verified first (:func:`sphval.io.verify.verify_run`:
the configuration against its schema, the status, each file what it claims, the cache's
marker), and a failed run is never shown as a result (:class:`FailedRunError`).

The package has four modules: ``sphval.api.runs`` (:func:`run`, :func:`load_run`,
:func:`compare`, :class:`Run`, :class:`Snapshot`), ``sphval.api.results`` (:func:`sweep`,
:class:`Results`, :func:`report`), ``sphval.api.plots`` (the ``plot_*`` figures) and
``sphval.api.errors``. The run directory these functions read and write is described in
``docs/run-format.md``; the reference page of this package, ``docs/api.md``, is generated
from these docstrings (``python -m sphval.api_doc``).
"""

from __future__ import annotations

from .errors import FailedRunError, SphvalError
from .plots import plot_front, plot_sensor, plot_snapshot
from .results import Results, Sweep, report, sweep
from .runs import Run, Snapshot, compare, load_run, run

__all__ = [
    "SphvalError", "FailedRunError", "Snapshot", "Run", "run", "load_run", "compare",
    "Results", "Sweep", "sweep", "report", "plot_front", "plot_sensor", "plot_snapshot",
]
