"""The default scheme on the numba backend tracks the NumPy reference on the CI experiment's
front metrics (experiments/ci.toml, shortened to its two coarser resolutions)."""

import json

import pytest

from sphval.harness.experiments import load_experiment
from sphval.io.runner import run_to_directory
from sphval.solver.execution import Execution
from sphval.validation.compare import compare_run


@pytest.mark.slow
def test_ci_front_errors_match_between_backends(tmp_path):
    exp = load_experiment("ci")
    runs = sorted(exp.runs, key=lambda r: -r.cfg.dx)[:2]  # dx = a/10, a/20 (a/40: see docs/fast-backend.md)
    assert [r.cfg.dx for r in runs] == [0.01, 0.005]
    for run in runs:
        summary = {}
        for backend in ("numpy", "numba"):
            d = tmp_path / f"{backend}-{run.cfg.dx}"
            meta = run_to_directory(run.cfg, d, progress=False, execution=Execution(backend, 2))
            assert meta["status"] == "completed"
            assert json.loads((d / "meta.json").read_text())["execution"]["backend"] == backend
            summary[backend] = compare_run(d)["summary"]
        for key in ("front_rms_Z", "front_rms_Z_shifted"):
            assert summary["numba"][key] == pytest.approx(summary["numpy"][key], abs=0.002), key
