"""The paper report's runs: each declared run of the experiment, found as a compact run.

A run is taken from the result cache when it completed there (and compacted:
:mod:`sphval.io.compact`), else from the gallery's own ``runs/KEY/`` folder written by an
earlier build (a committed gallery rebuilds from it without any cache), else it is missing.
A run that failed in the cache is missing too, with its reason: a failed run is not a
result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...harness.cache import COMPLETED, FAILED, ResultStore
from ...harness.experiments import Experiment, RunSpec
from ...io.compact import CompactRun, compact_files, read_compact
from ...io.rundir import RunDirError
from ...io.verify import verify_run

__all__ = ["PaperRun", "Missing", "scheme_of", "role_of", "gather", "find_missing"]


def scheme_of(spec: RunSpec) -> str:
    """The named scheme of a declared run: its swept ``scheme`` value, else its group's
    ("paper-scheme..." groups set ``scheme = "paper"`` in their base)."""
    swept = spec.params.get("scheme")
    if swept:
        return str(swept)
    return "paper" if spec.group.startswith("paper-scheme") else "default"


def role_of(spec: RunSpec) -> tuple[str, str, str]:
    """(case, scheme, kernel): how the figures name a run."""
    return (spec.cfg.case, scheme_of(spec), spec.cfg.kernel)


@dataclass
class PaperRun:
    spec: RunSpec
    run: CompactRun
    source: str  # "cache" or "gallery"

    @property
    def role(self) -> tuple[str, str, str]:
        return role_of(self.spec)


@dataclass(frozen=True)
class Missing:
    spec: RunSpec
    why: str  # "not run" or "failed: reason"

    @property
    def role(self) -> tuple[str, str, str]:
        return role_of(self.spec)


def _from_cache(store: ResultStore, spec: RunSpec) -> tuple[dict[str, bytes] | None, str | None]:
    status = store.status(spec.key)
    if status == FAILED:
        reason = (store.run_info(spec.key) or {}).get("reason") or "see its run folder"
        return None, f"failed in the cache: {str(reason).splitlines()[0]}"
    if status != COMPLETED:
        return None, None
    run = verify_run(store.run_dir(spec.key), spec.key)
    return compact_files(run, spec.key, spec.label), None


def gather(exp: Experiment, results: Path | None, gallery_runs: Path,
           into: Path) -> tuple[list[PaperRun], list[Missing]]:
    """Every declared run of ``exp`` as a compact run written under ``into/KEY/`` (the
    gallery being built), from the cache ``results`` (may be None or absent) or the last
    gallery's ``gallery_runs/KEY/``; the others as :class:`Missing`."""
    store = ResultStore(results) if results is not None and Path(results).is_dir() else None
    found: list[PaperRun] = []
    missing: list[Missing] = []
    for spec in exp.runs:
        files, why = _from_cache(store, spec) if store is not None else (None, None)
        source = "cache"
        if files is None:
            old = gallery_runs / spec.key
            if (old / "compact.json").is_file():
                read_compact(old, spec.key)  # verified before it is copied
                files = {p.name: p.read_bytes() for p in sorted(old.iterdir()) if p.is_file()}
                source = "gallery"
        if files is None:
            missing.append(Missing(spec, why or "not run"))
            continue
        dest = into / spec.key
        dest.mkdir(parents=True)
        for name, data in files.items():
            (dest / name).write_bytes(data)
        try:
            found.append(PaperRun(spec, read_compact(dest, spec.key), source))
        except RunDirError as exc:  # pragma: no cover - we just wrote it
            raise RunDirError(f"compact run {spec.key}: {exc}") from None
    return found, missing


def find_missing(exp: Experiment, results: Path | None, gallery_runs: Path) -> list[Missing]:
    """The declared runs that :func:`gather` would not find (nothing is read but statuses
    and the presence of compact runs; nothing is written)."""
    store = ResultStore(results) if results is not None and Path(results).is_dir() else None
    out = []
    for spec in exp.runs:
        status = store.status(spec.key) if store is not None else None
        if status == COMPLETED or (gallery_runs / spec.key / "compact.json").is_file():
            continue
        why = "not run"
        if status == FAILED:
            reason = (store.run_info(spec.key) or {}).get("reason") if store else None
            why = f"failed in the cache: {str(reason or 'see its run folder').splitlines()[0]}"
        out.append(Missing(spec, why))
    return out
