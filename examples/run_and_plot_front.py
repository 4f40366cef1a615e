# %% [markdown]
# # Run a dam break and plot its surge front
#
# Runs Yang & Peng's dry bed I (`dry-bed-1`: a 0.1 m wide, 0.2 m tall column, Martin &
# Moyce's n² = 2), compares it with the experiment and draws the front Z = x_front/a
# against T = n t√(g/a) with Martin & Moyce (1952) and Ritter's shallow-water front.
#
# Settings: `python examples/run_and_plot_front.py [--tiny] [--out DIR]`, or the
# environment variables `SPHVAL_EXAMPLE_TINY=1` and `SPHVAL_EXAMPLE_OUT=DIR`. The full
# settings (dx = 5 mm to t = 0.4 s) take about half a minute; `--tiny` a second or two.

# %%
import os
import sys
from pathlib import Path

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
DX, T_END = (0.02, 0.05) if TINY else (0.005, 0.4)  # particle spacing [m], end time [s]
if OUT.exists() and not OUT.is_dir():
    fail(f"--out {str(OUT)!r} exists and is not a directory")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# `sphval.run` resolves the case preset with the overrides, simulates it into a run
# directory (see `docs/run-format.md`), writes its metrics and returns the loaded run.
# `replace=True` lets the script be rerun into the same folder (an earlier run there is
# replaced only by one that completed).

# %%
run = sphval.run("dry-bed-1", dx=DX, t_end=T_END, out=OUT / "dry-bed-1", replace=True)
print(run)
if not run.completed:  # a failed run's numbers are not results
    fail(f"the run failed: {run.reason}")
print(f"{run.meta['n_fluid']} fluid particles, {run.meta['n_steps']} steps")

# %% [markdown]
# The time series is a DataFrame with the units in its column names; the snapshots are
# read when used.

# %%
print(run.timeseries[["t_s", "x_front_m", "column_height_m"]].tail(3).to_string(index=False))
last = run.snapshots[-1]
print(f"last snapshot: t = {last.t:g} s, {int(last.fluid.sum())} fluid particles, "
      f"front particle at x = {last.position[0][last.fluid].max():.4f} m")

# %% [markdown]
# The headline errors against Martin & Moyce's Table 2 (RMS of ΔZ, and after the best
# single time shift, which removes the experiment's gate-opening delay).

# %%
for name in ("front_rms_Z", "front_rms_Z_shifted", "best_shift_T"):
    print(f"{name} = {run.summary[name]:.4f}")

# %%
fig = sphval.plot_front(run)
fig.savefig(OUT / "front.png", dpi=120)
print(f"wrote {OUT / 'front.png'}")
