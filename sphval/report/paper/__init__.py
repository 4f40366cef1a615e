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

An existing ``OUT/paper/`` is replaced only when it is empty or holds nothing but what a
build writes (:func:`not_a_gallery`): a ``gallery.json``, and no foreign file, folder or
symlink at any depth; anything else is refused and left as it is. The new gallery is built
beside it and swapped in whole, so a build that fails (a refused run, a full disk) leaves
the previous gallery byte for byte, and creates no ``OUT`` that did not exist.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

from ... import __version__
from ...io.atomic import OutputError, replace_dir
from ...io.compact import COMPACT_FILES, MANIFEST
from . import page
from .sources import DeclaredRun, Missing, find_missing, gather

__all__ = ["DeclaredRun", "GALLERY_FILES", "MissingRunsError", "build_paper_report",
           "missing_message", "not_a_gallery"]

GALLERY_FILES = {"README.md", "gallery.json", "figures", "runs"}
_GALLERY_FOLDERS = {"figures", "runs"}
_RUN_FILES = {MANIFEST, *COMPACT_FILES}


def not_a_gallery(target: Path) -> str | None:
    """Why the existing ``target`` may not be replaced by a new gallery, or None when it is
    absent, empty, or holds only what a build writes: ``gallery.json`` (required),
    ``README.md``, ``figures/*.png`` and ``runs/KEY/`` folders of compact-run files, all
    plain files and folders (a symlink anywhere is refused, never followed)."""
    if target.is_symlink():
        return f"{target}: a symlink, not a gallery folder; not replaced"
    if not target.exists():
        return None
    if not target.is_dir():
        return f"{str(target)!r} exists and is not a directory"
    entries = sorted(target.iterdir())
    if not entries:
        return None
    if not (target / "gallery.json").is_file():
        return f"{target}: not a paper gallery (no gallery.json); not replaced"

    bad = next((p for p in entries if p.name not in GALLERY_FILES
                or not _plain(p, folder=p.name in _GALLERY_FOLDERS)), None)
    if bad is None and (target / "figures").exists():
        bad = next((p for p in sorted((target / "figures").iterdir())
                    if not _plain(p) or p.suffix != ".png"), None)
    if bad is None and (target / "runs").exists():
        for run in sorted((target / "runs").iterdir()):
            bad = run if not _plain(run, folder=True) else next(
                (p for p in sorted(run.iterdir()) if not _plain(p) or p.name not in _RUN_FILES),
                None)
            if bad is not None:
                break
    if bad is None:
        return None
    kind = "a symlink" if bad.is_symlink() else "a folder" if bad.is_dir() else "a file"
    return (f"{bad}: {kind} that is not part of a paper gallery; {target} not replaced "
            "(move it away)")


def _plain(p: Path, folder: bool = False) -> bool:
    """A plain file (or, with ``folder``, a plain folder): not a symlink."""
    return not p.is_symlink() and (p.is_dir() if folder else p.is_file())


def _created_by(out: Path) -> Path | None:
    """The topmost folder of ``out`` that does not exist yet (None: ``out`` exists)."""
    top = None
    p = out
    while not p.exists() and not p.is_symlink() and p != p.parent:
        top, p = p, p.parent
    return top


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
    out = Path(out)
    target = out / "paper"
    old_runs = target / "runs"
    results = Path(results) if results is not None else None
    why = not_a_gallery(target)
    if why is not None:
        raise OutputError(why)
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

    created = _created_by(out)
    try:
        replace_dir(target, build, root=out, replace_ok=lambda d: not_a_gallery(d) is None)
    except BaseException:
        if created is not None:  # leave no folder this build made
            for d in (out, *out.parents):
                try:
                    os.rmdir(d)
                except OSError:
                    break
                if d == created:
                    break
        raise
    return target / "README.md"
