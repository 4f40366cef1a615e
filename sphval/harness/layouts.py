"""The report layouts an experiment may declare (``report = "NAME"`` at the top of its
TOML): a registry of the harness.

``standard`` is the validation report of every experiment (:func:`sphval.report.build_report`);
``paper`` is the figure-by-figure page of Yang & Peng's paper
(:func:`sphval.harness.reports.paper_report`, which builds it with
:func:`sphval.report.paper.build_paper_report`). The builders are imported on use: this
module is read when an experiment is loaded, which must not import matplotlib.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module

__all__ = ["DEFAULT_LAYOUT", "LAYOUTS", "layout_builder"]

DEFAULT_LAYOUT = "standard"
#: layout name -> (module, function) of its builder
LAYOUTS: dict[str, tuple[str, str]] = {
    "standard": ("sphval.report.build", "build_report"),
    "paper": ("sphval.harness.reports", "paper_report"),
}


def layout_builder(name: str) -> Callable:
    module, func = LAYOUTS[name]
    return getattr(import_module(module), func)
