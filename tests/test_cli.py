"""The command line: bad input is one line, exit status 2, nothing written; a good run writes its files."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

BAD = [
    (["run", "no-such-case"], "no-such-case"),
    (["run", "dry-bed-1", "--kernel", "cubic"], "cubic"),
    (["run", "dry-bed-1", "--set", "no_such_key=1"], "no_such_key"),
    (["run", "dry-bed-1", "--set", "cs"], "KEY=VALUE"),
    (["run", "dry-bed-1", "--dx", "-0.01"], "dx"),
    (["run", "dry-bed-1", "--dx", "0"], "dx"),
    (["run", "dry-bed-1", "--dx", "0.03"], "too coarse"),
    (["run", "wet-bed", "--dx", "0.005"], "too coarse"),
    (["run", "dry-bed-1", "--cs", "1.5"], "cs"),
    (["run", "dry-bed-1", "--cs", "-0.1"], "cs"),
    (["run", "dry-bed-1", "--t-end", "0"], "t_end"),
    (["run", "dry-bed-1", "--t-end", "-1"], "t_end"),
    (["run", "dry-bed-1", "--set", "dx=abc"], "abc"),
]


def sphval(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sphval", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, needle):
    out = tmp_path / "out"
    proc = sphval(*args, "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert needle in lines[0]
    assert not out.exists()


def test_error_names_the_allowed_range(tmp_path):
    proc = sphval("run", "dry-bed-1", "--cs", "2", "--out", str(tmp_path / "o"))
    assert "[0.0, 1.0]" in proc.stderr


def test_list_shows_cases_kernels_models():
    proc = sphval("list")
    assert proc.returncode == 0
    for word in ("dry-bed-1", "dry-bed-2", "wet-bed", "hydrostatic-tank", "double-cosine", "gaussian",
                 "wendland-c2", "smagorinsky", "main_body", "column_width"):
        assert word in proc.stdout


def test_run_writes_a_complete_run_directory(tmp_path):
    out = tmp_path / "run"
    proc = sphval("run", "dry-bed-1", "--dx", "0.01", "--t-end", "0.02", "--cs", "0.1",
                  "--set", "snapshot_times=0,0.02", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["dx"] == 0.01 and cfg["cs"] == 0.1 and cfg["t_end"] == 0.02
    meta = json.loads((out / "meta.json").read_text())
    for key in ("sphval_version", "git_commit", "python", "numpy", "scipy", "n_fluid", "n_wall",
                "n_steps", "wall_time_s", "particle_steps_per_s", "status"):
        assert key in meta
    assert meta["status"] == "completed" and meta["n_fluid"] == 200
    ts = pd.read_csv(out / "timeseries.csv")
    assert {"t_s", "x_front_m", "max_density_error", "reflections", "dt_s"} <= set(ts.columns)
    assert ts.t_s.iloc[-1] == pytest.approx(0.02)
    snaps = sorted((out / "snapshots").glob("*.npz"))
    assert len(snaps) == 2
    with np.load(snaps[-1]) as s:
        assert float(s["t"]) == pytest.approx(0.02)
        assert s["position"].shape[1] == s["kind"].shape[0] == s["pressure"].shape[0]
        assert {"velocity", "density"} <= set(s.files)
    assert (out / "metrics.json").exists()


def test_blow_up_stops_with_a_clear_message(tmp_path):
    """A run whose density error passes its bound stops, names step and time, keeps its diagnostics."""
    out = tmp_path / "run"
    proc = sphval("run", "dry-bed-1", "--dx", "0.01", "--t-end", "0.05", "--set", "density_error_limit=1e-4",
                  "--out", str(out))
    assert proc.returncode == 1
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed"
    assert "step" in meta["reason"] and "t =" in meta["reason"] and "density error" in meta["reason"]
    ts = pd.read_csv(out / "timeseries.csv")
    assert len(ts) >= 1
