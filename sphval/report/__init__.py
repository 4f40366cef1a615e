"""HTML validation report of one experiment, built from the sweep cache.

``build_report(name, results_dir, out_dir)`` reads ``RESULTS/runs/*/`` (only directories
with a ``COMPLETE`` marker whose ``run.json`` lists the experiment), draws the figures
(PNG + SVG) and writes a self-contained ``OUT/NAME/index.html``.  It never runs a
simulation: failed runs are listed with their reason, completed ones are plotted.
"""

from .build import build_report

__all__ = ["build_report"]
