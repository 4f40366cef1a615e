# %% [markdown]
# # A sweep's front error against the particle spacing
#
# Sweeps dry bed I over three spacings (the shipped `ci` experiment: dx = 10, 5 and
# 2.5 mm to t = 0.22 s, about a minute and a half of CPU), then reads the result cache
# back and plots the front error against Martin & Moyce's Table 2 against dx. Runs already
# in the cache are reused, so a second execution only reads.
#
# Settings: `python examples/sweep_error_vs_dx.py [--tiny] [--out DIR]`, or
# `SPHVAL_EXAMPLE_TINY=1` and `SPHVAL_EXAMPLE_OUT=DIR`. `--tiny` sweeps two coarse
# spacings to t = 0.05 s (seconds). To plot an existing cache instead, set
# `SPHVAL_EXAMPLE_RESULTS=path/to/results` (and the experiment name in
# `SPHVAL_EXAMPLE_EXPERIMENT`, default `ci`).

# %%
import os
import sys
from pathlib import Path

from matplotlib.figure import Figure

import sphval


def fail(message: str):
    """A problem the user can fix: one line on stderr, exit status 2 (no traceback)."""
    print(f"{Path(sys.argv[0]).name}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def one_line(kind, exc, tb):
    """sphval's refusals and unusable paths end the script in one line (exit status 2)."""
    if issubclass(kind, (sphval.SphvalError, OSError)):
        fail(str(exc).splitlines()[0] if str(exc).strip() else kind.__name__)
    sys.__excepthook__(kind, exc, tb)


sys.excepthook = one_line  # a script's hook; a notebook shows the exception as usual


TINY = "--tiny" in sys.argv or os.environ.get("SPHVAL_EXAMPLE_TINY") == "1"
OUT = Path(sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv
           else os.environ.get("SPHVAL_EXAMPLE_OUT", "example-output"))
if OUT.exists() and not OUT.is_dir():
    fail(f"--out {str(OUT)!r} exists and is not a directory")
OUT.mkdir(parents=True, exist_ok=True)
RESULTS = os.environ.get("SPHVAL_EXAMPLE_RESULTS")
NAME = os.environ.get("SPHVAL_EXAMPLE_EXPERIMENT", "ci")

# %% [markdown]
# An experiment is a TOML file (or a shipped name): a base configuration and the values
# swept. `sphval.sweep` runs what is not cached yet.

# %%
if RESULTS is None:
    RESULTS = OUT / "results"
    experiment = NAME
    if TINY:
        NAME = "tiny-dx"
        experiment = OUT / "tiny-dx.toml"
        experiment.write_text('name = "tiny-dx"\n'
                              'product = { dx = [0.025, 0.02] }\n'
                              '[base]\ncase = "dry-bed-1"\nt_end = 0.05\n')
    done = sphval.sweep(experiment, results=RESULTS, jobs=1)
    print(f"sweep {done.experiment.name}: {done.counts}")

# %% [markdown]
# `sphval.Results` reads the cache: `table()` is its index (one row per run: the
# configuration, the headline metrics and the cost) and `experiment(name)` the runs
# themselves.

# %%
results = sphval.Results(RESULTS)
runs = results.experiment(NAME)  # an experiment never swept into RESULTS: one line
if not runs:
    fail(f"experiment {NAME!r} has no finished runs in {str(RESULTS)!r}; run the sweep first")
table = results.table(experiment=NAME).sort_values("dx")
print(table[["label", "dx", "front_rms_Z", "front_rms_Z_shifted", "wall_time_s"]]
      .to_string(index=False))
finest = min(runs, key=lambda r: r.dx)
print(f"{len(runs)} runs loaded; the finest (dx = {finest.dx:g} m) has "
      f"{finest.meta['n_fluid']} fluid particles")

# %%
fig = Figure(figsize=(5.0, 3.6), layout="constrained")
ax = fig.subplots()
for column, label in (("front_rms_Z", "RMS ΔZ"), ("front_rms_Z_shifted", "RMS ΔZ, best time shift")):
    ax.loglog(table["dx"], table[column], "o-", label=label)
ax.set_xlabel("dx [m]")
ax.set_ylabel("front error vs Martin & Moyce Table 2 [-]")
ax.legend()
fig.savefig(OUT / "error_vs_dx.png", dpi=120)
print(f"wrote {OUT / 'error_vs_dx.png'}")
