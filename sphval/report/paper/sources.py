"""The paper report's runs: each declared run of the experiment, found as a compact run.

A run is taken from the result cache when it completed there (and compacted:
:mod:`sphval.io.compact`), else from the gallery's own ``runs/KEY/`` folder written by an
earlier build (a committed gallery rebuilds from it without any cache), else it is missing.
A run that failed in the cache, or whose files no longer match its marker, is missing too,
with its reason: a failed run is not a result. A run in both the cache and the gallery is
taken from the cache: the key pins the configuration, code version and solver schema, and
the cache holds the full run the compact form is made from (a rerun there supersedes the
copy). A gallery's ``runs/KEY/`` that is there at all is read, and refused when it is not a
valid compact run (:func:`sphval.io.compact.read_compact`), never skipped as "not run".

The report stage sits below the harness, so the declared runs come in as plain
:class:`DeclaredRun` records (the harness makes them from the experiment:
:mod:`sphval.harness.reports`) and the cache is read through :mod:`sphval.io` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...io import rundir
from ...io.compact import CompactRun, compact_files, read_compact
from ...io.verify import verify_run

__all__ = ["DeclaredRun", "Missing", "PaperRun", "find_missing", "gather"]


@dataclass(frozen=True)
class DeclaredRun:
    """One run the experiment declares: its cache key, label and group, and its role in
    the figures: (case, named scheme, kernel)."""

    key: str
    label: str
    group: str
    case: str
    scheme: str  # "paper" or "default"
    kernel: str

    @property
    def role(self) -> tuple[str, str, str]:
        return (self.case, self.scheme, self.kernel)


@dataclass
class PaperRun:
    spec: DeclaredRun
    run: CompactRun
    source: str  # "cache" or "gallery"

    @property
    def role(self) -> tuple[str, str, str]:
        return self.spec.role


@dataclass(frozen=True)
class Missing:
    spec: DeclaredRun
    why: str  # "not run", "failed in the cache: reason", "corrupt in the cache: reason"

    @property
    def role(self) -> tuple[str, str, str]:
        return self.spec.role


def _cache_status(results: Path | None, key: str) -> tuple[str, str | None]:
    """('completed' | 'failed' | 'corrupt' | 'pending', the reason for the middle two)."""
    if results is None:
        return rundir.PENDING, None
    d = results / "runs" / key
    status, reason = rundir.marker_status_reason(d, key)
    if status == rundir.CORRUPT:
        return status, str(reason).splitlines()[0]
    if status == rundir.FAILED:
        info = rundir.load_json(d / rundir.RUN_INFO) or {}
        return status, str(info.get("reason") or "see its run folder").splitlines()[0]
    return status, None


def _why(status: str, reason: str | None) -> str:
    if status == rundir.FAILED:
        return f"failed in the cache: {reason}"
    if status == "corrupt":
        return f"corrupt in the cache: {reason}"
    return "not run"


def _in_gallery(gallery_runs: Path, key: str) -> bool:
    """Whether the gallery has an entry ``runs/KEY`` (a folder, a file or a link: read and
    verified by :func:`gather`, which refuses it unless it is a compact run)."""
    p = gallery_runs / key
    return p.is_symlink() or p.exists()


def find_missing(declared: list[DeclaredRun], results: Path | None,
                 gallery_runs: Path) -> list[Missing]:
    """The declared runs :func:`gather` would not find. Reads only the cache's markers
    and whether compact runs are present; writes nothing."""
    out = []
    for spec in declared:
        status, reason = _cache_status(results, spec.key)
        if status == rundir.COMPLETED or _in_gallery(gallery_runs, spec.key):
            continue
        out.append(Missing(spec, _why(status, reason)))
    return out


def gather(declared: list[DeclaredRun], results: Path | None, gallery_runs: Path,
           into: Path) -> tuple[list[PaperRun], list[Missing]]:
    """Every declared run as a compact run written under ``into/KEY/`` (the gallery being
    built), from the cache ``results`` (None: no cache) or the last gallery's
    ``gallery_runs/KEY/``; the others as :class:`Missing`."""
    found: list[PaperRun] = []
    missing: list[Missing] = []
    for spec in declared:
        status, reason = _cache_status(results, spec.key)
        files: dict[str, bytes] | None = None
        source = "cache"
        if status == rundir.COMPLETED and results is not None:
            run = verify_run(results / "runs" / spec.key, spec.key)
            files = compact_files(run, spec.key, spec.label)
        else:
            if _in_gallery(gallery_runs, spec.key):  # the bytes verified are the bytes copied
                files = read_compact(gallery_runs / spec.key, spec.key).files
                source = "gallery"
        if files is None:
            missing.append(Missing(spec, _why(status, reason)))
            continue
        dest = into / spec.key
        dest.mkdir(parents=True)
        for name, data in sorted(files.items()):
            (dest / name).write_bytes(data)
        found.append(PaperRun(spec, read_compact(dest, spec.key), source))
    return found, missing
