"""Backend and thread options: CLI, meta.json, bench rows, and the sweep's division of cores."""

import json

import pytest

from sphval.cli import main
from sphval.harness.sweep import job_execution


def test_sweep_jobs_never_oversubscribe(monkeypatch):
    import sphval.solver.execution as E

    monkeypatch.setattr(E, "thread_limit", lambda: 64)  # numba's limit on a 64-core machine
    monkeypatch.delenv("SPHVAL_THREADS", raising=False)
    monkeypatch.delenv("SPHVAL_BACKEND", raising=False)
    for cores in (1, 2, 8, 16):
        for jobs in (1, 2, 3, 8, 32):
            ex = job_execution(jobs, cores=cores)
            assert ex.backend == "numba"
            assert ex.threads == max(1, cores // jobs)
            assert jobs * ex.threads <= max(cores, jobs)
    assert job_execution(4, threads=3, cores=8).threads == 3  # an explicit value wins
    assert job_execution(2, backend="numpy", cores=8).n_threads == 1


def test_run_records_execution_in_meta_not_config(tmp_path):
    out = tmp_path / "run"
    rc = main(["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--backend", "numpy",
               "--out", str(out)])
    assert rc == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["execution"]["backend"] == "numpy" and meta["execution"]["threads"] == 1
    config = json.loads((out / "config.json").read_text())
    assert "backend" not in config and "threads" not in config and "execution" not in config


def test_bench_json_rows_compare_backends(capsys):
    rc = main(["bench", "--dx", "0.02", "--steps", "3", "--repeat", "1", "--json"])
    assert rc == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    seen = {(r["backend"], r["threads"]) for r in rows}
    assert ("numpy", 1) in seen and ("numba", 1) in seen
    for r in rows:
        assert r["steps"] == 3 and r["particle_steps_per_s"] > 0 and r["jit_s"] >= 0
        assert r["ratio_vs_numpy"] == pytest.approx(r["particle_steps_per_s"]
                                                    / next(q["particle_steps_per_s"] for q in rows
                                                           if q["backend"] == "numpy"))


def test_bench_profile_accounts_for_the_step(capsys):
    """The per-phase profile: each backend's own phases, non-negative, and with "other" by
    difference they add up to the step time; the pair passes are where numba spends it."""
    from sphval.harness.bench import phase_profile

    rc = main(["bench", "--dx", "0.01", "--steps", "5", "--repeat", "1", "--json"])
    assert rc == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    for r in rows:
        phases = r["phase_ms_per_step"]
        assert all(v >= 0 for v in phases.values())
        assert sum(phases.values()) <= r["step_time_ms"] * (1 + 1e-9)
        expected = ({"neighbours", "rates", "density"} if r["backend"] == "numpy"
                    else {"neighbours", "per-particle", "walls", "strain", "force", "density"})
        assert set(phases) == expected
        shares = [float(part.rsplit("(", 1)[1].rstrip("%)")) for part in phase_profile(r).split(", ")]
        assert sum(shares) == pytest.approx(100.0, abs=0.5 * len(shares) + 1e-9)


def test_bad_backend_is_a_usage_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:  # argparse: one line, status 2
        main(["run", "dry-bed-1", "--backend", "cuda", "--out", "x"])
    assert exc.value.code == 2
    assert not (tmp_path / "x").exists()


def test_bad_thread_count_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:  # argparse, through the bounds table: status 2
        main(["bench", "--threads", "-1"])
    assert exc.value.code == 2
    assert "--threads" in capsys.readouterr().err


def test_bad_thread_environment_exit_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("SPHVAL_THREADS", "lots")
    rc = main(["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--out", str(tmp_path / "r")])
    assert rc == 2
    assert "SPHVAL_THREADS" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_threading_settings_are_recorded_and_shown(tmp_path, capsys):
    """A numba run's meta.json says how its threads wait (the package default: passive, an
    explicit GOMP_SPINCOUNT in the environment recorded as given); bench prints it."""
    import os

    from sphval.harness.bench import threading_line
    from sphval.solver.fast import WAIT_VARIABLES, wait_settings

    out = tmp_path / "run"
    assert main(["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.002", "--backend", "numba",
                 "--threads", "1", "--out", str(out)]) == 0
    threading = json.loads((out / "meta.json").read_text())["execution"]["threading"]
    assert set(threading) == {"layer", *WAIT_VARIABLES}
    assert threading["layer"] and threading["OMP_WAIT_POLICY"] == os.environ["OMP_WAIT_POLICY"]
    assert {k: threading[k] for k in WAIT_VARIABLES} == wait_settings()
    line = threading_line({"layer": "omp", "OMP_WAIT_POLICY": "passive",
                           "GOMP_SPINCOUNT": None})
    assert line == "omp layer; OMP_WAIT_POLICY=passive, GOMP_SPINCOUNT unset"
    numpy_out = tmp_path / "np"
    assert main(["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.002", "--backend", "numpy",
                 "--out", str(numpy_out)]) == 0
    assert "threading" not in json.loads((numpy_out / "meta.json").read_text())["execution"]
    capsys.readouterr()
    assert main(["bench", "--dx", "0.02", "--steps", "2", "--repeat", "1", "--backend", "numba",
                 "--threads", "1"]) == 0
    assert "numba threads: " + threading_line(threading) in capsys.readouterr().out
