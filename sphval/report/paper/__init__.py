"""``sphval report paper``: Yang & Peng's figures reproduced, one section per figure.

The gallery is a folder ``OUT/paper/`` (``--out docs`` gives the committed ``docs/paper/``):

    README.md     the page: per figure, the panels, the measured claims with verdicts, what
                  matches the paper and what does not, the runs' cost and folders
    gallery.json  the experiment's declared runs (keys = configuration hashes) and which
                  of them the page was built from, the code version and solver schema
    figures/      the PNG figures
    runs/KEY/     each run in compact form (sphval.io.compact): what the page is built from

Built from the result cache where a run completed there, else from the gallery's own
``runs/KEY/`` of an earlier build, so a committed gallery rebuilds without rerunning
anything, and a rebuild from the cache writes the same page (no timestamps, fixed archive
dates). With declared runs missing it lists them with the commands that make them and
writes nothing, unless ``allow_missing`` (``--allow-missing``): then the page says at its
top which runs it lacks and draws what there is.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from ... import __version__
from ...io.atomic import OutputError, replace_dir
from . import page
from .sources import DeclaredRun, Missing, find_missing, gather

__all__ = ["DeclaredRun", "GALLERY_FILES", "MissingRunsError", "build_paper_report",
           "missing_message"]

GALLERY_FILES = {"README.md", "gallery.json", "figures", "runs"}


class MissingRunsError(OutputError):
    """Declared runs are missing: ``lines`` lists them and the commands that make them."""

    def __init__(self, message: str, lines: list[str]):
        super().__init__(message)
        self.lines = lines


def missing_message(target: str, missing: Sequence[Missing]) -> list[str]:
    """One line per missing run (label, key, why), then the commands that make them;
    ``target`` is how ``sphval sweep`` names the experiment."""
    lines = [f"  {m.spec.label}  [{m.spec.key}]  {m.why}" for m in missing]
    lines.append(f"make them with: sphval sweep {target}   (sphval sweep {target} --dry-run "
                 "shows their cost and the session-sized batches: --batch 1 is the next "
                 "session's work)")
    if any(m.why.startswith("failed") for m in missing):
        lines.append(f"failed runs are rerun with: sphval sweep {target} --retry-failed")
    return lines


def build_paper_report(declared: Sequence[DeclaredRun], name: str, sweep_target: str,
                       results, out, solver_schema: int, allow_missing: bool = False) -> Path:
    """Build ``OUT/paper/README.md`` (module docstring) for the experiment ``name`` whose
    runs are ``declared``; returns its path. ``results``: the result cache (None: none);
    ``sweep_target``: how ``sphval sweep`` names the experiment, for the missing runs'
    commands. Raises :class:`MissingRunsError` when runs are missing and not
    ``allow_missing``: nothing is written then.
    """
    declared = list(declared)
    target = Path(out) / "paper"
    old_runs = target / "runs"
    results = Path(results) if results is not None else None
    missing = find_missing(declared, results, old_runs)
    if missing and not allow_missing:  # before anything is created
        raise MissingRunsError(f"report paper: {len(missing)} of {len(declared)} declared runs "
                               "are missing; nothing written", missing_message(sweep_target, missing))

    def build(tmp: Path) -> Path:
        runs, missing = gather(declared, results, old_runs, tmp / "runs")
        text, figures = page.render(declared, runs, missing, tmp / "figures")
        (tmp / "README.md").write_text(text, encoding="utf-8")
        present = {r.spec.key for r in runs}
        manifest = {
            "experiment": name,
            "sphval_version": __version__,
            "solver_schema": solver_schema,
            "runs": {s.key: {"label": s.label, "group": s.group, "present": s.key in present}
                     for s in declared},
            "figures": figures,
        }
        (tmp / "gallery.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n",
                                          encoding="utf-8")
        return tmp / "README.md"

    replace_dir(target, build, root=out,
                replace_ok=lambda d: {p.name for p in d.iterdir()} <= GALLERY_FILES)
    return target / "README.md"
