"""Checkpoint and resume of the time loop (sphval.solver.checkpoint): a run interrupted at
its checkpoints and resumed from each in turn ends in the uninterrupted run's state, bit for
bit, in both backends; the checkpoint file refuses what it cannot vouch for."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd
import pytest

from sphval.solver import checkpoint as ck
from sphval.solver.checkpoint import (
    CheckpointError,
    Checkpoints,
    identity,
    read_checkpoint,
)
from sphval.solver.execution import Execution
from sphval.solver.setup import resolve
from sphval.solver.simulation import simulate

PROBES = dict(pressure_probes="wall:1.0:0.01,mid:0.5:0.05", level_probes="0.3,0.6",
              snapshot_times=(0.0, 0.01, 0.03))
CONFIGS = {
    # the default scheme (Smagorinsky, delta-SPH, dynamic walls), probes, a wall sensor
    "default": dict(dx=0.02, t_end=0.04, sample_interval=0.005, **PROBES),
    # a free-slip gate that is cut from the run at t = 0.03 s, Adami walls, no turbulence
    # the staggered integrator: its last pass also advanced the density (two passes a step)
    "staggered": dict(dx=0.02, t_end=0.04, sample_interval=0.005, integrator="staggered",
                      **PROBES),
    "gate": dict(dx=0.02, t_end=0.04, sample_interval=0.005, column_height=0.1,
                 gate="constant-speed", gate_speed=5.0, wall_model="adami",
                 turbulence="none", **PROBES),
}
EVERY = 37  # steps between checkpoints: a few per run, none on a sample step


class Killed(Exception):
    """Raised right after a checkpoint is on disk: the process 'dies' there."""


def _interrupted(cfg, ex, path):
    """Run ``cfg``, stopping right after each checkpoint and resuming from the file, until
    it ends; returns the last segment's result and the steps each segment resumed at."""
    ident = identity(cfg, ex)
    resume, starts = None, []

    def die(loop):
        raise Killed

    while True:
        cps = Checkpoints(path, ident, interval_s=0, every_steps=EVERY, resume=resume,
                          after_save=die)
        try:
            return simulate(cfg, execution=ex, checkpoints=cps), starts
        except Killed:
            _, resume = read_checkpoint(path, ident)
            starts.append(resume.state.step)


@pytest.fixture(scope="module", params=["numba", "numpy"])
def backend(request):
    return request.param


@pytest.mark.parametrize("name", CONFIGS)
def test_resumed_run_is_bit_identical(tmp_path, backend, name):
    cfg = resolve("dry-bed-1", CONFIGS[name])
    ex = Execution(backend, 1)
    ref = simulate(cfg, execution=ex)
    res, starts = _interrupted(cfg, ex, tmp_path / "loop.ckpt")
    assert ref.status == res.status == "completed"
    assert len(starts) >= 5 and starts == sorted(starts)  # it resumed at every checkpoint
    a, b = ref.final_state, res.final_state
    for field in ("position", "velocity", "density"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert (a.t, a.step) == (b.t, b.step)
    assert pd.DataFrame(ref.rows).equals(pd.DataFrame(res.rows))
    assert np.array_equal(ref.probes.table(), res.probes.table(), equal_nan=True)
    assert ref.sanity == res.sanity
    assert (ref.dt_limit_counts, ref.n_pair_builds) == (res.dt_limit_counts, res.n_pair_builds)
    assert ref.gate_removed_at == res.gate_removed_at
    if name == "gate":  # the gate was cut mid-run: checkpoints on both sides of the cut
        assert ref.gate_removed_at is not None
        cut = next(r["step"] for r in ref.rows if r["t_s"] >= ref.gate_removed_at)
        assert starts[0] < cut < starts[-1]
    assert res.execution["checkpoints"]["resumed_from_step"] == starts


def _one_checkpoint(tmp_path, backend="numba"):
    cfg = resolve("dry-bed-1", {"dx": 0.02, "t_end": 0.005})
    ex = Execution(backend, 1)
    path = tmp_path / "loop.ckpt"
    simulate(cfg, execution=ex, checkpoints=Checkpoints(path, identity(cfg, ex), interval_s=0,
                                                        every_steps=5))
    return cfg, ex, path


def test_checkpoint_file_is_replaced_atomically_and_versioned(tmp_path):
    cfg, ex, path = _one_checkpoint(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["loop.ckpt"]  # the last one, no temp files
    header, loop = read_checkpoint(path, identity(cfg, ex))
    assert header["format"] == ck.FORMAT and header["config_sha256"] == ck.config_sha256(cfg)
    assert header["step"] == loop.state.step and header["step"] % 5 == 0


@pytest.mark.parametrize("change, words", [
    ({"cs": 0.2}, "another configuration"),
    ({"t_end": 0.006}, "another configuration"),
])
def test_checkpoint_of_another_configuration_is_refused(tmp_path, change, words):
    cfg, ex, path = _one_checkpoint(tmp_path)
    other = resolve("dry-bed-1", {"dx": 0.02, "t_end": 0.005, **change})
    with pytest.raises(CheckpointError, match=words):
        read_checkpoint(path, identity(other, ex))


def test_checkpoint_of_other_code_or_backend_is_refused(tmp_path, monkeypatch):
    cfg, ex, path = _one_checkpoint(tmp_path)
    with pytest.raises(CheckpointError, match="numba backend.*--backend numba"):
        read_checkpoint(path, identity(cfg, Execution("numpy", 1)))
    monkeypatch.setattr(ck, "solver_sha256", lambda: "0" * 64)
    with pytest.raises(CheckpointError, match="another version of the solver's code"):
        read_checkpoint(path, identity(cfg, ex))


def test_damaged_checkpoints_are_refused_before_unpickling(tmp_path):
    cfg, ex, path = _one_checkpoint(tmp_path)
    ident = identity(cfg, ex)
    data = path.read_bytes()
    cases = {
        "truncated": data[:-100],
        "flipped": data[:-10] + bytes([data[-10] ^ 1]) + data[-9:],
        "garbage": b"\x00garbage" * 50,
        "header": ck.MAGIC + b"{not json\n" + data[len(ck.MAGIC):],
        "empty": b"",
    }
    for name, content in cases.items():
        path.write_bytes(content)
        with pytest.raises(CheckpointError) as info:
            read_checkpoint(path, ident)
        assert "\n" not in str(info.value), name
    with pytest.raises(CheckpointError, match="no checkpoint"):
        read_checkpoint(tmp_path / "none.ckpt", ident)


def test_unpickler_refuses_anything_but_arrays_and_sphval_classes(tmp_path):
    """A crafted payload with a valid header (size and sha256 right) still cannot call
    anything: only NumPy's constructors and sphval's own classes are resolved."""
    cfg, ex, path = _one_checkpoint(tmp_path)
    ident = identity(cfg, ex)

    class Evil:
        def __reduce__(self):
            return (print, ("executed",))

    payload = pickle.dumps(Evil())
    header = {"format": ck.FORMAT, **ident, "payload_bytes": len(payload),
              "payload_sha256": ck.hashlib.sha256(payload).hexdigest()}
    path.write_bytes(ck.MAGIC + ck.json.dumps(header).encode() + b"\n" + payload)
    with pytest.raises(CheckpointError, match="damaged"):
        read_checkpoint(path, ident)


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf"), "10", True])
def test_checkpoint_interval_bounds(tmp_path, value):
    with pytest.raises(ck.ConfigError, match="checkpoint interval"):
        Checkpoints(tmp_path / "x", {}, interval_s=value)


def test_the_next_checkpoint_waits_fifty_times_the_last_write(tmp_path):
    """Writing costs at most 2 % of the loop however large the state: the interval is at
    least COST_FACTOR x the last write's seconds (the clock is set, not waited for)."""
    cps = Checkpoints(tmp_path / "x", {}, interval_s=1.0)
    cps.last_save_s = 0.5  # a large state: 0.5 s to write
    now = ck.time.perf_counter()
    cps._last = now - 10.0  # past the interval, not past 50 x 0.5 s
    assert not cps.due(1)
    cps._last = now - 26.0
    assert cps.due(1)
    assert ck.COST_FACTOR * 0.02 == 1.0  # 1 / 50 = 2 %
    assert not Checkpoints(tmp_path / "y", {}, interval_s=0).due(1)  # 0: never
    assert Checkpoints(tmp_path / "z", {}, interval_s=0, every_steps=3).due(6)
