"""Where a run's checkpoint lives, and how a run folder is resumed from it.

A run written with ``sphval run CASE --out DIR`` (:func:`sphval.io.runner.run_to_directory`)
keeps its checkpoint in the hidden sibling ``.DIR.checkpoint/`` of ``DIR``, beside the
``.DIR.building-*`` folder it is being built in (the building folder does not survive a
crash: :func:`sphval.io.atomic.replace_dir` removes it, a kill -9 orphans it); a sweep
keeps each run's in ``runs/KEY.checkpoint/`` of its results folder. The folder holds

    loop.ckpt    the solver's loop state (:mod:`sphval.solver.checkpoint`), replaced
                 atomically at each checkpoint: always the last complete one;
    snapshots/   the snapshot files the run had written up to it (hard links, or copies
                 across filesystems), their sha256 recorded in loop.ckpt.

It appears at the run's first checkpoint (after ``SPHVAL_CHECKPOINT_S`` or
``--checkpoint-s`` seconds of wall time, default 300: a shorter run never has one) and is
removed once the run's folder is in place (or, for a ``--replace`` rerun that failed, once
the run ended). ``--resume`` (``resume=True``) continues from it: the snapshots are put
back into the new building folder and the loop goes on from the checkpoint's step, to the
same files an uninterrupted run writes (``meta.json`` differs only in its timings and
``execution.checkpoints``). :class:`RunCheckpoint` refuses, with one line, before anything
runs or is written:

* ``--resume`` without a checkpoint, or with a damaged or truncated one, one of another
  configuration (a different ``--dx``, ``--set``, case...), of another version of the code
  or another backend, one whose snapshot files are missing or changed, or one a live process
  is still writing;
* a run without ``--resume`` into a ``--out`` that has a checkpoint (it would be
  overwritten: continue it with ``--resume`` or remove the folder).

A sweep resumes automatically (``resume="auto"``): a checkpoint that cannot be resumed is
named on one line of stderr, removed, and the run starts from t = 0.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import socket
import sys
from pathlib import Path

from ..solver.checkpoint import (
    DEFAULT_INTERVAL_S,
    CheckpointError,
    Checkpoints,
    LoopState,
    check_interval,
    identity,
    read_checkpoint,
    read_header,
)
from ..solver.config import ConfigError
from .atomic import pid_alive, safe_rmtree

CHECKPOINT_FILE = "loop.ckpt"
SNAPSHOTS = "snapshots"
ENV_INTERVAL = "SPHVAL_CHECKPOINT_S"


def checkpoint_dir(out) -> Path:
    """The checkpoint folder of the run folder ``out``: its hidden sibling
    ``.NAME.checkpoint``."""
    out = Path(out)
    return out.parent / f".{out.name}.checkpoint"


def checkpoint_interval(value=None) -> float:
    """Seconds of wall time between checkpoints: ``value`` if given, else
    ``SPHVAL_CHECKPOINT_S``, else :data:`DEFAULT_INTERVAL_S`; 0 = never."""
    if value is None:
        text = os.environ.get(ENV_INTERVAL, "").strip()
        if not text:
            return DEFAULT_INTERVAL_S
        try:
            value = float(text)
        except ValueError:
            raise ConfigError(f"{ENV_INTERVAL}={text!r} is not a number of seconds") from None
    return check_interval(value)


def _another_alive(pid) -> bool:
    """A live process other than this one has id ``pid`` (a killed run's pid may have been
    reused by this very process: that one is not a live writer)."""
    return pid != os.getpid() and pid_alive(pid)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _link_or_copy(src: Path, dst: Path) -> None:
    """``dst`` becomes ``src``'s content: a hard link where the filesystem allows, else a
    copy; through a temporary name, so ``dst`` is never half a file."""
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.unlink(missing_ok=True)
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


class RunCheckpoint:
    """The checkpoint folder of one run, for :func:`sphval.io.runner.run_to_directory`.

    ``resume``: False (start at t = 0; refuses a folder that holds a checkpoint), True
    (continue from it; refuses when it cannot) or ``"auto"`` (continue when it can, else
    remove it and start at t = 0: the sweep). ``interval_s``: see
    :func:`checkpoint_interval`. ``extra``: identity fields of the caller (the sphval
    version and solver schema). ``keep``: leave the folder when the run is done (the sweep
    removes it once the run is stored). ``what``: how the folder is named in messages.
    Every check runs here, before anything is simulated or written."""

    def __init__(self, folder, cfg, execution, resume=False, interval_s=None,
                 extra: dict | None = None, keep: bool = False, what: str | None = None):
        self.folder = Path(folder)
        self.file = self.folder / CHECKPOINT_FILE
        self.interval_s = checkpoint_interval(interval_s)
        self.identity = identity(cfg, execution, **(extra or {}))
        self.cfg = cfg
        self.keep = keep
        self.what = what or str(self.folder)
        self.loop: LoopState | None = None
        try:
            if self.folder.exists() and not self.folder.is_dir():
                raise CheckpointError(f"{str(self.folder)!r} exists and is not a checkpoint "
                                      "folder")
            if resume == "auto" and not self.file.exists():
                pass  # a sweep's run with nothing to resume simply starts (no message)
            elif resume:
                self.loop = self._load(check_writer=resume is True)
            elif self.file.exists():
                self._refuse_overwrite()
        except CheckpointError as exc:
            if resume != "auto":
                raise
            sys.stderr.write(f"sphval: {exc}; running {self.what} from the start\n")
            self.discard()

    def _refuse_overwrite(self) -> None:
        try:
            h = read_header(self.file)
            at = f" (step {h.get('step')}, t = {h.get('t'):.6g} s)"
        except (CheckpointError, TypeError, ValueError):
            at = ""
        raise CheckpointError(f"{self.what} has a checkpoint of an unfinished run{at} in "
                              f"{str(self.folder)!r}; continue it with --resume, or remove "
                              "that folder to start again")

    def _load(self, check_writer: bool) -> LoopState:
        """The checkpoint's loop state, verified (``check_writer``: refuse one whose
        writer is a live process on this host; a sweep's claim on the run excludes that)."""
        if not self.file.exists():
            raise CheckpointError(f"no checkpoint to resume for {self.what} (none in "
                                  f"{str(self.folder)!r})")
        header = read_header(self.file)
        pid = header.get("pid")
        if check_writer and header.get("host") == socket.gethostname() and _another_alive(pid):
            raise CheckpointError(f"the run that writes the checkpoint in {str(self.folder)!r} "
                                  f"is still running (pid {pid})")
        _, loop = read_checkpoint(self.file, self.identity, self.cfg)
        for name, digest in (loop.extra.get("snapshot_files") or {}).items():
            path = self.folder / SNAPSHOTS / name
            if not path.is_file() or _sha256(path) != digest:
                raise CheckpointError(f"checkpoint in {str(self.folder)!r} cannot be resumed: "
                                      f"its snapshot {name} is missing or changed")
        return loop

    def start(self, building: Path, vtk_times: dict) -> Checkpoints:
        """The solver's :class:`Checkpoints` for a run built in ``building``: a resumed
        run's snapshot files are put back into ``building/snapshots`` and its ParaView
        times into ``vtk_times``; each checkpoint first adds the snapshot files written
        since the last one to the folder."""
        snaps, kept = building / SNAPSHOTS, self.folder / SNAPSHOTS
        synced: dict[str, str] = {}
        if self.loop is None and self.folder.exists():
            self.discard()  # left by a start killed before its first state was written
        if self.loop is not None:
            self._remove_orphans(building)
            files = self.loop.extra.get("snapshot_files") or {}
            if files:
                snaps.mkdir(parents=True, exist_ok=True)
            for name, digest in files.items():
                _link_or_copy(kept / name, snaps / name)
                synced[name] = digest
            vtk_times.update(self.loop.extra.get("vtk_times") or {})

        def before_save() -> dict:
            present = sorted(p.name for p in snaps.iterdir()
                             if p.is_file() and not p.name.startswith(".")) if snaps.is_dir() else []
            new = [name for name in present if name not in synced]
            if new:
                kept.mkdir(parents=True, exist_ok=True)
            for name in new:
                _link_or_copy(snaps / name, kept / name)
                synced[name] = _sha256(kept / name)
            return {"snapshot_files": dict(synced), "vtk_times": dict(vtk_times)}

        return Checkpoints(self.file, self.identity, interval_s=self.interval_s,
                           config=self.cfg.to_dict(), resume=self.loop, before_save=before_save)

    def _remove_orphans(self, building: Path) -> None:
        """Remove the building folders of the run's earlier processes on this host that are
        gone (a kill -9 leaves ``.NAME.building-HOST-PID-*``; any other end removes it)."""
        name = self.folder.name
        if building.parent != self.folder.parent or not (name.startswith(".")
                                                        and name.endswith(".checkpoint")):
            return
        host = socket.gethostname().split(".")[0] or "host"
        prefix = f"{name[:-len('.checkpoint')]}.building-{host}-"
        for p in self.folder.parent.glob(f"{prefix}*"):
            pid = p.name[len(prefix):].split("-")[0]
            if p != building and p.is_dir() and pid.isdigit() and not _another_alive(int(pid)) \
                    and int(pid) != os.getpid():
                safe_rmtree(p, self.folder.parent)

    def finish(self) -> None:
        """The run is done: its checkpoint is spent (kept when ``keep``)."""
        if not self.keep:
            self.discard()

    def discard(self) -> None:
        safe_rmtree(self.folder, self.folder.parent)
