"""Compact runs: what a committed gallery keeps of a finished run, verified on read.

A run of the paper's resolution writes hundreds of megabytes (particle snapshots as NumPy
and VTK files). A gallery that a later session must rebuild without rerunning anything
needs far less: the run's configuration, provenance, metrics and time series as they are,
and its snapshots as water frames (:class:`sphval.io.frames.Frame`: a wet/dry
raster on the run's own Δx, a few kB a frame). The layout of ``<dir>/`` ::

    compact.json      format, key, label, frame times, raster shape and cell, and the
                      size and sha256 of every other file (written last)
    config.json       the run's resolved configuration, byte for byte
    meta.json         its provenance and cost, byte for byte
    metrics.json      its metrics, byte for byte (absent if the run had none)
    timeseries.csv    its diagnostics, byte for byte
    frames.npz        per frame: t, the wet raster packed 8 cells a byte (np.packbits over
                      the C-ordered raster), the fluid particles outside the raster, and in
                      2D the mean speed per cell quantised to 0..255 with its scale

The archive is written with fixed zip timestamps, so the same run always gives the same
bytes: a gallery rebuilt from the cache or from its own compact runs is the same page.
:func:`read_compact` treats a compact folder as untrusted input (a committed gallery is
edited by hand and by merges): it refuses a folder whose entries are not exactly the plain
files ``compact.json`` vouches for, or whose bytes differ from its sha256, and, since a
consistent edit passes that check, verifies the content as well: the configuration against
its schema, meta, metrics and time series as every other reader of runs does
(:mod:`sphval.io.verify`), and every array of ``frames.npz`` against the run (its
dimension, tank, dx and frame times). Each refusal is one :class:`RunDirError` naming the
file.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..solver.config import SimConfig
from . import rundir
from .atomic import replace_dir
from .frames import Frame, raster_shape, rasterize
from .rundir import RunDirError
from .verify import (
    VerifiedRun,
    _read_timeseries,
    verify_config,
    verify_meta,
    verify_metrics,
)

__all__ = ["COMPACT_FORMAT", "CompactRun", "compact_files", "frame_extent", "read_compact",
           "write_compact"]

COMPACT_FORMAT = 1
MANIFEST = "compact.json"
FRAMES = "frames.npz"
VERBATIM = (rundir.CONFIG, rundir.META, rundir.METRICS, rundir.TIMESERIES)
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def frame_extent(config: dict) -> tuple[float, ...]:
    """The raster's size [m]: the tank's interior, length, (width,) height."""
    if int(config["dim"]) == 3:
        return (float(config["tank_length"]), float(config["tank_width"]),
                float(config["tank_height"]))
    return (float(config["tank_length"]), float(config["tank_height"]))


def frames_of_run(run: VerifiedRun) -> list[Frame]:
    """Every snapshot of a verified run as a water frame on the run's own Δx."""
    extent = frame_extent(run.config)
    dx = float(run.config["dx"])
    frames = []
    for path in run.snapshots:
        s = rundir.load_snapshot(path)
        frames.append(rasterize(float(s["t"]), s["position"], s["velocity"], s["kind"], dx,
                                extent))
    return frames


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An .npz archive with fixed timestamps (np.savez stamps the current time)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(arrays[name], order="C"),
                                      allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def _frames_bytes(frames: list[Frame], keep_speed: bool) -> bytes:
    shape = frames[0].wet.shape
    if any(f.wet.shape != shape for f in frames):
        raise ValueError("every frame of a run must have the same raster")
    arrays: dict[str, np.ndarray] = {
        "t": np.array([f.t for f in frames], dtype=float),
        "shape": np.array(shape, dtype=np.int64),
        "cell": np.array(frames[0].cell, dtype=float),
        "wet_bits": np.stack([np.packbits(f.wet.ravel()) for f in frames]),
        "outside": np.array([f.outside for f in frames], dtype=np.int64),
    }
    if keep_speed:
        scale = np.array([max(float(np.max(f.speed)) if f.speed is not None else 0.0, 1e-12)
                          / 255.0 for f in frames])
        arrays["speed_scale"] = scale
        arrays["speed_q"] = np.stack([
            np.round((f.speed if f.speed is not None else np.zeros(shape)) / s).astype(np.uint8)
            for f, s in zip(frames, scale, strict=True)])
    return _npz_bytes(arrays)


def compact_files(run: VerifiedRun, key: str, label: str) -> dict[str, bytes]:
    """The files of the compact form of ``run`` (a verified, completed cache run)."""
    if run.status != rundir.COMPLETED:
        raise RunDirError(f"{run.path}: a {run.status} run is not a result; not compacted")
    files: dict[str, bytes] = {}
    for name in VERBATIM:
        p = run.path / name
        if p.is_file():
            files[name] = p.read_bytes()
    frames = frames_of_run(run)
    if frames:
        files[FRAMES] = _frames_bytes(frames, keep_speed=int(run.config["dim"]) == 2)
    manifest = {
        "format": COMPACT_FORMAT, "key": key, "label": label,
        "frame_times": [f.t for f in frames],
        "raster_shape": list(frames[0].wet.shape) if frames else None,
        "cell_m": float(run.config["dx"]),
        "files": {n: {"size": len(b), "sha256": hashlib.sha256(b).hexdigest()}
                  for n, b in sorted(files.items())},
    }
    files[MANIFEST] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
    return files


def write_compact(dest, files: dict[str, bytes], root) -> Path:
    """Write the compact run folder ``dest`` (inside ``root``) whole, or not at all."""
    def build(tmp: Path) -> Path:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        return tmp
    replace_dir(Path(dest), build, root=root,
                replace_ok=lambda d: (d / MANIFEST).is_file())
    return Path(dest)


@dataclass
class CompactRun:
    """A verified compact run (the module docstring): the run's files as read, and its
    frames decoded on first use."""

    path: Path
    key: str
    label: str
    config: dict
    meta: dict
    metrics: dict | None
    timeseries: pd.DataFrame
    manifest: dict
    _frames: list[Frame] | None = None
    files: dict[str, bytes] = field(default_factory=dict)  # the verified bytes, by name

    @property
    def dim(self) -> int:
        return int(self.config["dim"])

    @property
    def frame_times(self) -> list[float]:
        return list(self.manifest.get("frame_times") or [])

    def frames(self) -> list[Frame]:
        if self._frames is None:
            self._frames = _read_frames(self.path / FRAMES, self.dim) \
                if (self.path / FRAMES).is_file() else []
        return self._frames

    def frame_at(self, t: float) -> Frame | None:
        """The frame nearest ``t`` (within half a frame interval of 1 ms), or None."""
        frames = self.frames()
        if not frames:
            return None
        best = min(frames, key=lambda f: abs(f.t - t))
        return best if abs(best.t - t) <= 1e-3 else None


# ----------------------------------------------------------------------------- reading
#: the files a compact run may hold besides compact.json; the first three it must hold
COMPACT_FILES = (rundir.CONFIG, rundir.META, rundir.TIMESERIES, rundir.METRICS, FRAMES)
REQUIRED = COMPACT_FILES[:3]
#: the arrays of frames.npz (2D runs also keep the quantised speed)
FRAME_ARRAYS = ("cell", "outside", "shape", "t", "wet_bits")
SPEED_ARRAYS = ("speed_q", "speed_scale")


def _finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_manifest(manifest: Any, mpath: Path, key: str | None) -> dict[str, tuple[int, str]]:
    """compact.json's fields, each of its type; the vouched files as name -> (size, sha256)."""
    if not isinstance(manifest, dict) or manifest.get("format") != COMPACT_FORMAT:
        raise RunDirError(f"{mpath}: not a compact run of format {COMPACT_FORMAT}")
    mkey = manifest.get("key")
    if not isinstance(mkey, str) or (key is not None and mkey != key):
        raise RunDirError(f"{mpath}: key {mkey!r}, expected {key!r}")
    if not isinstance(manifest.get("label", ""), str):
        raise RunDirError(f"{mpath}: 'label' is not text")
    times = manifest.get("frame_times")
    if not isinstance(times, list) or not all(_finite_number(t) for t in times):
        raise RunDirError(f"{mpath}: 'frame_times' is not a list of finite times")
    shape = manifest.get("raster_shape")
    if shape is not None and not (isinstance(shape, list) and all(
            isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)):
        raise RunDirError(f"{mpath}: 'raster_shape' is not a list of cell counts")
    if not _finite_number(manifest.get("cell_m")):
        raise RunDirError(f"{mpath}: 'cell_m' is not a number")
    files = manifest.get("files")
    if not isinstance(files, dict):
        raise RunDirError(f"{mpath}: 'files' is not an object")
    vouched = {}
    for name, want in files.items():
        if name not in COMPACT_FILES:
            raise RunDirError(f"{mpath.parent / name}: not a file of a compact run "
                              f"({', '.join(COMPACT_FILES)})")
        size = want.get("size") if isinstance(want, dict) else None
        sha = want.get("sha256") if isinstance(want, dict) else None
        if not isinstance(size, int) or isinstance(size, bool) or not isinstance(sha, str):
            raise RunDirError(f"{mpath}: the entry of {name} is not a size and a sha256")
        vouched[name] = (size, sha)
    lost = [n for n in REQUIRED if n not in vouched]
    if lost:
        raise RunDirError(f"{mpath.parent}: a compact run holds {lost[0]}; {MANIFEST} vouches "
                          "for none")
    return vouched


def _json_object(data: bytes, where: Path) -> dict:
    try:
        value = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise RunDirError(f"{where}: invalid JSON ({rundir.first_line(exc)})") from None
    if not isinstance(value, dict):
        raise RunDirError(f"{where}: expected a JSON object")
    return value


_KINDS = {"iu": "integers", "f": "floats", "uint8": "uint8"}


def _array(arrays: dict, name: str, kind: str, shape: tuple, where: Path) -> np.ndarray:
    """``arrays[name]``, refused unless it holds ``kind`` (dtype kinds ``"iu"`` or ``"f"``,
    or exactly ``"uint8"``) in the shape ``shape`` (None: any length on that axis)."""
    a = arrays[name]
    typed = a.dtype == np.uint8 if kind == "uint8" else a.dtype.kind in kind
    if not typed or a.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(a.shape, shape, strict=True)):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise RunDirError(f"{where}: {name} is {a.dtype} of shape {a.shape}, expected "
                          f"{_KINDS[kind]} of shape {want}")
    return a


def _read_frames(data: bytes | None, where: Path, manifest: dict, config: SimConfig
                 ) -> list[Frame]:
    """frames.npz's frames, after checking every array against the run: the raster is the
    run's tank on the run's dx in the run's dimension, the times are finite, in order and
    those compact.json lists, and each frame's arrays have the raster's size."""
    times = manifest["frame_times"]
    if data is None:
        if times:
            raise RunDirError(f"{where}: missing, yet {MANIFEST} lists {len(times)} frames")
        return []
    try:
        z = np.load(io.BytesIO(data), allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("a single array, not an archive of frames")
        with z:
            arrays = {n: z[n] for n in z.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise RunDirError(f"{where}: not a frames archive ({rundir.first_line(exc)})") from None
    dim, dx = config.dim, config.dx
    want = sorted(FRAME_ARRAYS + (SPEED_ARRAYS if dim == 2 else ()))
    if sorted(arrays) != want:
        raise RunDirError(f"{where}: holds the arrays {sorted(arrays)}, a {dim}D run's frames "
                          f"are {want}")
    shape_a = _array(arrays, "shape", "iu", (None,), where)
    if shape_a.size != dim:
        raise RunDirError(f"{where}: a {shape_a.size}D raster in a {dim}D run")
    shape = tuple(int(n) for n in shape_a)
    expected = raster_shape(frame_extent(asdict(config)), dx)
    if shape != expected or list(shape) != manifest["raster_shape"]:
        raise RunDirError(f"{where}: a raster of {shape} cells; the run's tank at dx = {dx:g} "
                          f"m is {expected} (compact.json: {manifest['raster_shape']})")
    cell = float(_array(arrays, "cell", "f", (), where))
    if cell != dx or manifest["cell_m"] != dx:
        raise RunDirError(f"{where}: cell {cell:g} m, the run's dx is {dx:g} m")
    t = _array(arrays, "t", "f", (None,), where)
    if not np.isfinite(t).all() or (t < 0).any() or (np.diff(t) < 0).any():
        raise RunDirError(f"{where}: a frame time is not finite, negative or out of order "
                          f"({t.tolist()})")
    if t.tolist() != [float(v) for v in times]:
        raise RunDirError(f"{where}: frame times {t.tolist()}, {MANIFEST}'s frame_times "
                          f"{times}")
    n, n_cells = t.size, int(np.prod(shape))
    bits = _array(arrays, "wet_bits", "uint8", (n, (n_cells + 7) // 8), where)
    outside = _array(arrays, "outside", "iu", (n,), where)
    if (outside < 0).any():
        raise RunDirError(f"{where}: outside counts a negative number of particles")
    speed_q = scale = None
    if dim == 2:
        speed_q = _array(arrays, "speed_q", "uint8", (n, *shape), where)
        scale = _array(arrays, "speed_scale", "f", (n,), where)
        if not np.isfinite(scale).all() or (scale <= 0).any():
            raise RunDirError(f"{where}: speed_scale is not finite and positive")
    frames = []
    for i in range(n):
        wet = np.unpackbits(bits[i], count=n_cells).astype(bool).reshape(shape)
        speed = None
        if speed_q is not None and scale is not None:
            speed = speed_q[i].astype(np.float32) * np.float32(scale[i])
        frames.append(Frame(t=float(t[i]), cell=cell, origin=(0.0,) * dim, wet=wet,
                            speed=speed, outside=int(outside[i])))
    return frames


def read_compact(path, key: str | None = None) -> CompactRun:
    """Read and verify a compact run folder; ``key``: the key it must have.

    Refused with a :class:`RunDirError` naming the file: a folder that is a symlink or holds
    anything but the plain files ``compact.json`` vouches for (no symlink, no subfolder, no
    stray or missing file, no name outside :data:`COMPACT_FILES`); a ``compact.json`` that
    is not an object of this format and key with fields of their types; a file whose size or
    sha256 differs; and, with the hashes consistent, content that is not a completed run's:
    ``config.json`` against the schema, ``meta.json``, ``metrics.json`` and
    ``timeseries.csv`` as :func:`sphval.io.verify.verify_run` checks them (with the front
    the page draws), and every array of ``frames.npz`` (:func:`_read_frames`).
    """
    path = Path(path)
    try:
        return _read_compact(path, key)
    except OSError as exc:  # unreadable (permissions, a file vanishing mid-read)
        raise RunDirError(f"{exc.filename or path}: unreadable "
                          f"({exc.strerror or rundir.first_line(exc)})") from None


def _read_compact(path: Path, key: str | None) -> CompactRun:
    if path.is_symlink():
        raise RunDirError(f"{path}: a symlink, not a compact run folder")
    mpath = path / MANIFEST
    if not path.is_dir() or mpath.is_symlink() or not mpath.is_file():
        raise RunDirError(f"{path}: not a compact run (no {MANIFEST})")
    mbytes = mpath.read_bytes()
    try:
        manifest = json.loads(mbytes.decode("utf-8"))
    except ValueError as exc:  # not UTF-8, not JSON
        raise RunDirError(f"{mpath}: unreadable ({rundir.first_line(exc)})") from None
    vouched = _check_manifest(manifest, mpath, key)
    entries = sorted(path.iterdir())
    for p in entries:
        if p.is_symlink() or not p.is_file():
            kind = "a symlink" if p.is_symlink() else "a folder"
            raise RunDirError(f"{p}: {kind}; a compact run holds plain files only")
    present = {p.name for p in entries} - {MANIFEST}
    if present != set(vouched):
        extra, lost = sorted(present - set(vouched)), sorted(set(vouched) - present)
        raise RunDirError(f"{path}: files differ from {MANIFEST} (extra {extra}, missing {lost})")
    data = {}
    for name, (size, sha) in vouched.items():
        data[name] = (path / name).read_bytes()
        if len(data[name]) != size or hashlib.sha256(data[name]).hexdigest() != sha:
            raise RunDirError(f"{path / name}: differs from what {MANIFEST} vouches for")
    raw = _json_object(data[rundir.CONFIG], path / rundir.CONFIG)
    config = verify_config(raw, path / rundir.CONFIG)
    meta = verify_meta(_json_object(data[rundir.META], path / rundir.META), path / rundir.META,
                       config.case)
    if meta["status"] != rundir.COMPLETED:
        raise RunDirError(f"{path / rundir.META}: a {meta['status']} run; a compact run is a "
                          "completed one")
    if not isinstance(meta.get("execution", {}), dict):  # the page reads its threads
        raise RunDirError(f"{path / rundir.META}: execution is not an object")
    metrics = None
    if rundir.METRICS in data:
        metrics = verify_metrics(_json_object(data[rundir.METRICS], path / rundir.METRICS),
                                 path / rundir.METRICS, config, meta["status"])
    ts = _read_timeseries(path)
    if rundir.FRONT_COLUMN not in ts.columns:
        raise RunDirError(f"{path / rundir.TIMESERIES}: no {rundir.FRONT_COLUMN!r} column")
    frames = _read_frames(data.get(FRAMES), path / FRAMES, manifest, config)
    return CompactRun(path=path, key=manifest["key"], label=str(manifest.get("label", "")),
                      config=raw, meta=meta, metrics=metrics, timeseries=ts, manifest=manifest,
                      _frames=frames, files={MANIFEST: mbytes, **data})
