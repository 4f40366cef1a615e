"""The report's figures for runs of a script or a notebook: the surge front
(:func:`plot_front`), a Lobovský pressure sensor (:func:`plot_sensor`) and particle
snapshots (:func:`plot_snapshot`). Each takes one :class:`~sphval.api.Run` or any iterable of
them (a list, a tuple, a generator: read once) and returns a Matplotlib figure, or raises
:class:`~sphval.api.SphvalError` saying why there is nothing to draw (never None)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..io import rundir
from .errors import SphvalError
from .runs import Run

EXPECTED = "expected a Run or a non-empty list of Run objects (sphval.run, sphval.load_run)"


def select_runs(runs) -> list[Run]:
    """``runs`` (one :class:`Run`, or an iterable of them, consumed once) as a list; a
    :class:`SphvalError` for anything else or an empty selection."""
    if isinstance(runs, Run):
        return [runs]
    if isinstance(runs, (str, bytes, Path, dict)) or not isinstance(runs, Iterable):
        raise SphvalError(f"{EXPECTED}, got {type(runs).__name__}")
    out = list(runs)
    if not out:
        raise SphvalError(f"nothing to draw: the selection of runs is empty ({EXPECTED})")
    bad = [r for r in out if not isinstance(r, Run)]
    if bad:
        raise SphvalError(f"{EXPECTED}, got a {type(bad[0]).__name__} in the list")
    return out


def _report_runs(runs: list[Run]) -> list:
    """:class:`Run` objects as the report stage's runs (sphval.report.data.Run)."""
    from ..report.data import Run as ReportRun

    labels = [r.label for r in runs]
    out = []
    for r, label in zip(runs, labels, strict=True):
        if labels.count(label) > 1:  # the legend must tell them apart
            label = f"{label} ({r.key or r.path.name})"
        out.append(ReportRun(key=r.key or str(r.path), label=label, status=r.status,
                             reason=r.reason, params={}, experiments=[], path=r.path,
                             config=r.config, meta=r.meta, metrics=r.metrics, full_label=label,
                             _ts=r.timeseries))
    return out


def _writer():
    """A report figure writer that hands each figure back instead of saving it."""
    from ..report.figures.common import FigureWriter

    class Keep(FigureWriter):
        def __init__(self):
            self.notes: list[str] = []
            self.dpi = 130

        def save(self, fig, stem, caption, citations=()):
            return fig

    return Keep()


def plot_front(runs, *, estimator: str | None = None, title: str | None = None):
    """The surge front Z = x_front/a against T = n t√(g/a) of one run or a list of runs, with
    Martin & Moyce (1952) Table 2 and Fig. 3 and Ritter's Z = 1 + 2T (the report's front
    figure); runs whose column does not have Martin & Moyce's n² = 2 (or with water
    downstream) are drawn against their Ritter or Stoker front instead. ``estimator``:
    the front estimator's column (default: each run's default estimator). ``runs`` may be
    any iterable of runs; an empty one is an error. Returns a
    :class:`matplotlib.figure.Figure`."""
    from ..report.figures.fronts import front_panels

    rruns = _report_runs(select_runs(runs))
    if estimator is not None:
        for r in rruns:
            if rundir.front_column(estimator) not in r.timeseries().columns:
                raise SphvalError(f"estimator {estimator!r}: run {r.label!r} has no column "
                                  f"{rundir.front_column(estimator)!r}")
            r.front_xz = (lambda r=r: type(r).front_xz(r, estimator))
    mode = "experiment" if all(r.matches_martin_moyce() for r in rruns) else "analytical"
    fig = front_panels(_writer(), "front", rruns, [], [], mode, "",
                       title=title or ", ".join(sorted({r.case for r in rruns})))
    if fig is None:
        raise SphvalError("no run has a front to draw (timeseries.csv without x_front columns)")
    return fig


LOBOVSKY_SENSORS = (1, 2, 3, 4)


def plot_sensor(runs, sensor: int = 2, *, title: str | None = None):
    """One Lobovský et al. (2014) pressure sensor of one run or a list of runs (lobovsky-2d
    with its probes), p/(ρ₀gH) against T = t√(g/H), H = 0.3 m, as in the report: sensor 2
    against the experiment's 2.5-97.5 % band and median, each run raw (pale) and low-passed;
    sensors 1, 3 and 4 against the digitised experimental curve. ``runs`` may be any
    iterable of runs; an empty one is an error. Returns a
    :class:`matplotlib.figure.Figure`."""
    from ..report.sections.pressure import (
        LOBOVSKY_P_LABEL,
        LOBOVSKY_T_LABEL,
        draw_lobovsky_sensor,
    )

    if isinstance(sensor, bool) or sensor not in LOBOVSKY_SENSORS:
        raise SphvalError(f"sensor={sensor!r} is not a Lobovsky sensor; allowed: "
                          f"{', '.join(map(str, LOBOVSKY_SENSORS))}")
    chosen = select_runs(runs)
    column = f"p_sensor{sensor}_Pa"
    for r in chosen:
        if r.probes is None or column not in r.probes.columns:
            raise SphvalError(f"run {r.label!r} has no probe column {column!r} (run lobovsky-2d, "
                              "whose preset declares sensors 1-4)")
    rruns = _report_runs(chosen)
    fw = _writer()
    fig, axes = fw.new(1, 1, width=7.6, height=3.4)
    ax = axes[0, 0]
    draw_lobovsky_sensor(ax, rruns, sensor)
    ax.set_xlabel(LOBOVSKY_T_LABEL)
    if sensor != 2:
        ax.set_ylabel(LOBOVSKY_P_LABEL + " (filtered)")
        ax.legend(fontsize=7, loc="upper right")
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def plot_snapshot(run: Run, which=-1, *, max_points: int | None = None):
    """Particle snapshots of ``run`` as the report draws them: in 2D, fluid coloured by speed,
    walls grey and the Ritter or Stoker depth at the same time; in 3D a side and a top view.
    ``which``: an index into ``run.snapshots`` (default: the last) or any iterable of
    indices (one panel each; an empty one is an error). ``max_points`` thins 3D views
    (default: the report's). Returns a :class:`matplotlib.figure.Figure`."""
    from ..report.figures.snapshots import MAX_POINTS_3D, snapshot_figure

    if not isinstance(run, Run):
        raise SphvalError("expected a Run (sphval.run, sphval.load_run)")
    if not run.snapshots:
        raise SphvalError(f"run {run.label!r} has no snapshots (snapshot_times is empty)")
    if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
        picks = [which]
    elif isinstance(which, Iterable) and not isinstance(which, (str, bytes)):
        picks = list(which)
        if not picks:
            raise SphvalError("nothing to draw: the selection of snapshots is empty")
    else:
        picks = [which]
    n = len(run.snapshots)
    for i in picks:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not -n <= i < n:
            raise SphvalError(f"snapshot {i!r} is out of range: the run has {n} snapshots "
                              f"(0 to {n - 1}, or negative from the end)")
    if max_points is not None and (isinstance(max_points, bool)
                                   or not isinstance(max_points, (int, np.integer))
                                   or max_points < 1):
        raise SphvalError(f"max_points={max_points!r}: expected a positive integer")
    paths = [run.snapshots[i].path for i in picks]
    for i in picks:
        run.snapshots[i].data  # noqa: B018 - a snapshot that cannot be read: SphvalError here
    (rr,) = _report_runs([run])
    rr.snapshot_paths = lambda: paths  # only the chosen ones, in the order given
    fw = _writer()
    fig = snapshot_figure(fw, "snapshot", rr, max_panels=len(paths),
                          max_points=MAX_POINTS_3D if max_points is None else max_points)
    if fig is None:
        raise SphvalError(f"run {run.label!r}: no snapshot could be drawn")
    return fig


__all__ = ["plot_front", "plot_sensor", "plot_snapshot", "select_runs", "LOBOVSKY_SENSORS"]
