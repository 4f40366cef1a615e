"""Checkpoints of the time loop: a long run continues after a kill, bit for bit.

At the end of a step, every ``interval_s`` seconds of wall time (default
:data:`DEFAULT_INTERVAL_S`; a run shorter than that never writes one), the integrator
(:func:`sphval.solver.simulation.simulate`) hands its whole loop state to
:meth:`Checkpoints.save`, which writes it to one file atomically (a temporary file in the
same folder, flushed to disk, then ``os.replace``): the file always holds the last complete
checkpoint, never half of one. What the loop carries from one step to the next
(:class:`LoopState`):

* the particles: position, velocity, density, t and step (``state``), their masses and
  kinds, the wall context (``walls``, with the gate's prescribed acceleration) and the
  gate's rows, or when it was cut from the run;
* the neighbour list's reference: the positions it was last built at and the count of
  builds. A build at the same positions is deterministic (sorted pairs; a stable counting
  sort of the cells), so the list is rebuilt there;
* the rates the next step needs. The last force pass saw the half-step velocity
  U^{n+1/2} and the density before the wall rows were written back, so its rates cannot be
  recomputed from the end-of-step state; the checkpoint keeps those inputs
  (``pass_velocity``, ``pass_density``) and the resumed run evaluates the pass again on
  them, into the very arrays that then take the end-of-step values (so whatever the rates
  share with their inputs is shared as before). Both backends are deterministic functions
  of these inputs; the pass's outputs (acceleration, pressure, density, nu_t max) are
  kept too and must come out equal, array for array, or the resume is refused. On the
  compiled backend the evaluation also refills the in-support F buffers that the next
  density pass reads, as the uninterrupted run's last pass did;
* the time-step bookkeeping: the dt limits' counts, the last dt and its limit, the next
  diagnostic sample time, the next snapshot, the reflections, the diagnostic rows so far;
* the probes' sampler and the sanity monitor with their accumulators (pickled whole);
* the wall and CPU seconds and the phase profile so far, so that ``meta.json`` counts the
  whole run (less the work lost between the last checkpoint and the kill);
* ``extra``: what the caller saves with it (the run folder's snapshot files,
  :mod:`sphval.io.resume`).

The file is ``MAGIC``, one JSON header line, then the pickled :class:`LoopState`. The
header holds the format number (:data:`FORMAT`), the identity the checkpoint belongs to
(:func:`identity`: the sha256 of the configuration, of the solver's source files and the
versions of Python, NumPy, SciPy and Numba, the backend that ran it, plus the caller's
own fields) and the payload's size and sha256. :func:`read_checkpoint` refuses, with one
line, a file that is not a checkpoint, of another format, configuration, code or backend,
or truncated or damaged, before it unpickles anything; the unpickler then accepts only
NumPy's array and scalar constructors and sphval's own classes.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import pickle
import platform
import socket
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError

FORMAT = 1  # bump when LoopState or the file layout changes
MAGIC = b"SPHVAL-CHECKPOINT\n"
DEFAULT_INTERVAL_S = 300.0  # wall seconds between checkpoints (0: never)
COST_FACTOR = 50.0  # a checkpoint waits at least this many times the last one's write time
MAX_HEADER_BYTES = 1 << 16


class CheckpointError(ConfigError):
    """A checkpoint that cannot be resumed: missing, damaged, or of another configuration,
    code version or backend (one line; exit status 2 on the command line)."""


@dataclass
class LoopState:
    """Everything the time loop carries from one step to the next (module docstring)."""

    state: Any  # sphval.solver.simulation.State at the end of the step
    mass: np.ndarray
    kind: np.ndarray
    walls: Any  # sphval.solver.walls.WallContext
    gate: np.ndarray  # the gate's rows (empty once it is cut from the run)
    n_fixed: int  # fluid + fixed walls
    gate_removed_at: float | None
    position_at_build: np.ndarray  # where the neighbour list was last built
    n_builds: int
    pass_velocity: np.ndarray  # the last force pass's inputs (dim, N) and (N,)
    pass_density: np.ndarray
    acceleration: np.ndarray  # ... and its outputs, compared on resume
    pressure: np.ndarray
    rate_density: np.ndarray
    nu_t_max: float
    probes: Any  # sphval.solver.probes.ProbeSampler
    sanity: Any  # sphval.solver.sanity.SanityMonitor
    rows: list
    reflections: int
    counts: dict
    dt: float
    dt_limit: str
    snap_next: int
    next_sample: float
    wall_s: float
    cpu_s: float
    phase_s: dict
    backend: str
    written: int = 0  # checkpoints written before this one, by every segment of the run
    resumed_from: list = field(default_factory=list)  # steps each earlier segment resumed at
    extra: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- identity
def config_sha256(cfg) -> str:
    """sha256 of the configuration's canonical JSON (sorted keys), as the cache keys it."""
    text = json.dumps(cfg.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@lru_cache(maxsize=1)
def solver_sha256() -> str:
    """sha256 over the path and content of every source file of ``sphval.solver``: an
    edit of any of them makes earlier checkpoints another code version."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def backend_name(cfg, execution) -> str:
    """The backend that will run ``cfg`` under ``execution`` (a numba request falls back
    to numpy for a model the compiled loops lack: :func:`sphval.solver.backends.make_backend`)."""
    from .backends import numba_missing

    if execution.backend == "numpy" or numba_missing(cfg):
        return "numpy"
    return execution.backend


def identity(cfg, execution, **extra) -> dict:
    """What a checkpoint must match to be resumed: the configuration, the solver's code
    and the libraries that compute it, the backend, and the caller's ``extra`` fields."""
    import numba  # a dependency: its version decides the compiled code
    import scipy

    return {"config_sha256": config_sha256(cfg), "solver_sha256": solver_sha256(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__,
            "backend": backend_name(cfg, execution), **extra}


_WHAT = {"config_sha256": "another configuration",
         "solver_sha256": "another version of the solver's code",
         "backend": "another backend"}


def config_changes(saved: dict | None, cfg) -> str:
    """The fields in which ``cfg`` differs from the configuration ``saved`` in a
    checkpoint's header, as ' (t_end: 0.1 there, 0.11 here)'; '' when they cannot be named."""
    if not isinstance(saved, dict) or cfg is None:
        return ""
    here = json.loads(json.dumps(cfg.to_dict()))
    names = sorted(k for k in set(saved) | set(here) if saved.get(k) != here.get(k))
    if not names:
        return ""
    shown = "; ".join(f"{k}: {saved.get(k)!r} there, {here.get(k)!r} here" for k in names[:3])
    return f" ({shown}{'; ...' if len(names) > 3 else ''})"


def mismatch(header: dict, expected: dict, cfg=None) -> str | None:
    """Why a checkpoint's header does not belong to ``expected``; None if it does.
    ``cfg``: this run's configuration, to name the fields that differ."""
    for key, want in expected.items():
        have = header.get(key)
        if have != want:
            what = _WHAT.get(key, f"another {key}")
            if key == "config_sha256":
                return f"it is of {what}{config_changes(header.get('config'), cfg)}"
            if key == "backend":
                return (f"it was written by the {have} backend, this run uses {want} (the "
                        f"backends' sums differ in their last bits; use --backend {have})")
            if key.endswith("sha256"):
                return f"it is of {what}"
            return f"it is of {what} ({have}; this run: {want})"
    return None


# ----------------------------------------------------------------------------- policy
@dataclass
class Checkpoints:
    """When and where the loop is checkpointed, and the state it resumes from.

    ``interval_s``: wall seconds between checkpoints (0: never), and at least
    :data:`COST_FACTOR` times the seconds the last one took to write, so that writing
    costs at most 2 % of the run however large its state (~184 bytes a particle, written
    at ~1 us a particle: 0.1 s for 80,000 particles); ``every_steps``: also one every N
    steps (a test hook; 0: off). ``identity``: the header fields
    (:func:`identity`). ``resume``: the :class:`LoopState` to continue from (None: start
    at t = 0). ``before_save()``: called before each checkpoint is written; what it
    returns is saved as ``LoopState.extra``. ``after_save(loop)``: called once it is on
    disk."""

    path: Path
    identity: dict
    interval_s: float = DEFAULT_INTERVAL_S
    config: dict | None = None  # the configuration, in the header (names what differs)
    every_steps: int = 0
    resume: LoopState | None = None
    before_save: Callable[[], dict] | None = None
    after_save: Callable[[LoopState], None] | None = None
    written: int = 0
    resumed_from: list = field(default_factory=list)
    save_s: float = 0.0  # wall seconds spent writing checkpoints in this process
    last_save_s: float = 0.0  # ... the last one
    _last: float = field(default_factory=time.perf_counter)

    def __post_init__(self):
        self.path = Path(self.path)
        self.interval_s = check_interval(self.interval_s)
        if self.resume is not None:
            self.written = self.resume.written
            self.resumed_from = list(self.resume.resumed_from) + [self.resume.state.step]

    def due(self, step: int) -> bool:
        """True when the step that ends at ``step`` is to be checkpointed."""
        if self.every_steps and step % self.every_steps == 0:
            return True
        wait = max(self.interval_s, COST_FACTOR * self.last_save_s)
        return self.interval_s > 0 and time.perf_counter() - self._last >= wait

    def save(self, loop: LoopState) -> None:
        t = time.perf_counter()
        if self.before_save is not None:
            loop.extra = self.before_save()
        self.written += 1
        loop.written, loop.resumed_from = self.written, list(self.resumed_from)
        write_checkpoint(self.path, loop, self.identity, self.config)
        if self.after_save is not None:
            self.after_save(loop)
        self._last = time.perf_counter()
        self.last_save_s = self._last - t
        self.save_s += self.last_save_s

    def record(self) -> dict:
        """What meta.json's ``execution`` holds under ``checkpoints`` (not physics)."""
        return {"interval_s": self.interval_s, "written": self.written,
                "resumed_from_step": list(self.resumed_from), "save_s": round(self.save_s, 6)}


def check_interval(value) -> float:
    """A checkpoint interval: a finite number of seconds >= 0 (0: never)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0:
        raise ConfigError(f"checkpoint interval {value!r} is out of range; allowed a finite "
                          "number of seconds >= 0 (0: never)")
    from .bounds import check  # the one table of bounds (docs/bounds.md)

    return float(check("checkpoint_s", value, "checkpoint interval"))


# ----------------------------------------------------------------------------- the file
def write_checkpoint(path, loop: LoopState, ident: dict, config: dict | None = None) -> Path:
    """Write ``loop`` to ``path`` atomically (temporary file, fsync, ``os.replace``);
    ``config`` (the configuration's dict) goes into the header, to name what differs."""
    path = Path(path)
    payload = pickle.dumps(loop, protocol=pickle.HIGHEST_PROTOCOL)
    header = {"format": FORMAT, **ident, "config": config,
              "step": int(loop.state.step), "t": float(loop.state.t),
              "payload_bytes": len(payload),
              "payload_sha256": hashlib.sha256(payload).hexdigest(),
              "host": socket.gethostname(), "pid": os.getpid(), "written_at": time.time()}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(MAGIC)
            fh.write(json.dumps(header, sort_keys=True).encode("utf-8") + b"\n")
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def read_header(path) -> dict:
    """The JSON header of the checkpoint ``path`` (nothing is unpickled); raises
    :class:`CheckpointError` for a missing file or one that is not a checkpoint."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(MAGIC) + MAX_HEADER_BYTES)
    except FileNotFoundError:
        raise CheckpointError(f"no checkpoint at {str(path)!r}") from None
    except IsADirectoryError:
        raise CheckpointError(f"checkpoint {str(path)!r} is a directory") from None
    if not head.startswith(MAGIC):
        raise CheckpointError(f"{str(path)!r} is not a sphval checkpoint")
    line, newline, _ = head[len(MAGIC):].partition(b"\n")
    try:
        header = json.loads(line.decode("utf-8")) if newline else None
    except (UnicodeDecodeError, json.JSONDecodeError):
        header = None
    if not isinstance(header, dict):
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged (its header does not parse)")
    if header.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {str(path)!r} has format {header.get('format')!r}; "
                              f"this sphval reads format {FORMAT}")
    header["_offset"] = len(MAGIC) + len(line) + 1
    return header


def read_checkpoint(path, expected: dict, cfg=None) -> tuple[dict, LoopState]:
    """(header, loop state) of the checkpoint ``path`` if it belongs to ``expected``
    (:func:`identity`) and its payload is whole; else :class:`CheckpointError` (naming the
    fields in which ``cfg``, when given, differs from the checkpoint's configuration)."""
    path = Path(path)
    header = read_header(path)
    why = mismatch(header, expected, cfg)
    if why:
        raise CheckpointError(f"checkpoint {str(path)!r} cannot be resumed: {why}")
    with open(path, "rb") as fh:
        fh.seek(header["_offset"])
        payload = fh.read()
    size = header.get("payload_bytes")
    if len(payload) != size or hashlib.sha256(payload).hexdigest() != header.get("payload_sha256"):
        raise CheckpointError(f"checkpoint {str(path)!r} is truncated or damaged ({len(payload)} "
                              f"bytes of state, its header says {size})")
    try:
        loop = _Unpickler(io.BytesIO(payload)).load()
    except Exception as exc:  # noqa: BLE001 - any unpickling fault is a damaged file
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged ({type(exc).__name__})") from None
    if not isinstance(loop, LoopState):
        raise CheckpointError(f"checkpoint {str(path)!r} does not hold a loop state")
    return header, loop


# NumPy's array and scalar constructors: the only globals besides sphval's own classes
_NUMPY = {("numpy", "ndarray"), ("numpy", "dtype"),
          ("numpy._core.numeric", "_frombuffer"), ("numpy.core.numeric", "_frombuffer"),
          ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
          ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar")}


class _Unpickler(pickle.Unpickler):
    """Resolves only NumPy's constructors (:data:`_NUMPY`, NumPy's dtype classes) and
    classes defined in sphval's modules: a crafted file cannot call anything else."""

    def find_class(self, module, name):
        if (module, name) in _NUMPY or (module == "numpy.dtypes" and name.endswith("DType")):
            return super().find_class(module, name)
        if module.startswith("sphval."):
            obj = super().find_class(module, name)
            if isinstance(obj, type):
                return obj
        raise pickle.UnpicklingError(f"{module}.{name} is not allowed in a checkpoint")
