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
:func:`read_compact` refuses a folder whose files differ from what ``compact.json``
vouches for, and checks the configuration against its schema, like every other reader of
runs (:mod:`sphval.io.verify`).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import rundir
from .atomic import replace_dir
from .frames import Frame, raster_shape, rasterize
from .rundir import RunDirError
from .verify import VerifiedRun, verify_config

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


def _read_frames(path: Path, dim: int) -> list[Frame]:
    with np.load(path, allow_pickle=False) as z:
        shape = tuple(int(v) for v in z["shape"])
        cell = float(z["cell"])
        n_cells = int(np.prod(shape))
        speed_q = z["speed_q"] if "speed_q" in z.files else None
        scale = z["speed_scale"] if "speed_scale" in z.files else None
        frames = []
        for i, t in enumerate(z["t"]):
            wet = np.unpackbits(z["wet_bits"][i], count=n_cells).astype(bool).reshape(shape)
            speed = None
            if speed_q is not None and scale is not None:
                speed = (speed_q[i].astype(np.float32) * np.float32(scale[i]))
            frames.append(Frame(t=float(t), cell=cell, origin=(0.0,) * dim, wet=wet,
                                speed=speed, outside=int(z["outside"][i])))
    if len(shape) != dim:
        raise RunDirError(f"{path}: a {len(shape)}D raster in a {dim}D run")
    return frames


def read_compact(path, key: str | None = None) -> CompactRun:
    """Read and verify a compact run folder; ``key``: the key it must have."""
    path = Path(path)
    mpath = path / MANIFEST
    if not mpath.is_file():
        raise RunDirError(f"{path}: not a compact run (no {MANIFEST})")
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RunDirError(f"{mpath}: unreadable ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != COMPACT_FORMAT:
        raise RunDirError(f"{mpath}: not a compact run of format {COMPACT_FORMAT}")
    if key is not None and manifest.get("key") != key:
        raise RunDirError(f"{mpath}: key {manifest.get('key')!r}, expected {key!r}")
    vouched = manifest.get("files") or {}
    present = {p.name for p in path.iterdir() if p.is_file() and p.name != MANIFEST}
    if present != set(vouched):
        extra, lost = sorted(present - set(vouched)), sorted(set(vouched) - present)
        raise RunDirError(f"{path}: files differ from {MANIFEST} (extra {extra}, missing {lost})")
    for name, want in vouched.items():
        data = (path / name).read_bytes()
        if len(data) != want.get("size") or hashlib.sha256(data).hexdigest() != want.get("sha256"):
            raise RunDirError(f"{path / name}: differs from what {MANIFEST} vouches for")
    raw = json.loads((path / rundir.CONFIG).read_text(encoding="utf-8"))
    verify_config(raw, path / rundir.CONFIG)
    meta = json.loads((path / rundir.META).read_text(encoding="utf-8"))
    metrics = None
    if (path / rundir.METRICS).is_file():
        metrics = json.loads((path / rundir.METRICS).read_text(encoding="utf-8"))
    ts = pd.read_csv(path / rundir.TIMESERIES)
    return CompactRun(path=path, key=str(manifest["key"]), label=str(manifest.get("label", "")),
                      config=raw, meta=meta, metrics=metrics, timeseries=ts, manifest=manifest)


def describe(run: CompactRun) -> dict[str, Any]:
    """Cost and provenance of a compact run, for the page."""
    m = run.meta
    return {"key": run.key, "n_fluid": m.get("n_fluid"), "n_wall": m.get("n_wall"),
            "n_steps": m.get("n_steps"), "wall_time_s": m.get("wall_time_s"),
            "cpu_time_s": m.get("cpu_time_s"), "threads": (m.get("execution") or {}).get("threads"),
            "sphval_version": m.get("sphval_version"), "git_commit": m.get("git_commit")}


_ = raster_shape  # re-exported for readers that size rasters like the frames
