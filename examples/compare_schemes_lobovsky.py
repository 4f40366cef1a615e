# %% [markdown]
# # Two schemes on Lobovský's pressure sensor 2
#
# Runs the Lobovský et al. (2014) dam break (`lobovsky-2d`: H = 0.3 m, pressure sensors on
# the downstream wall) with sphval's default scheme and with the paper's scheme as written,
# then draws sensor 2 (z = 15 mm) of both against the experiment's 2.5-97.5 % band.
#
# Settings: `python examples/compare_schemes_lobovsky.py [--tiny] [--out DIR]`, or
# `SPHVAL_EXAMPLE_TINY=1` and `SPHVAL_EXAMPLE_OUT=DIR`. The full settings are the preset
# (dx = 12 mm to t = 1.25 s, T = 7.15: a few CPU-minutes per scheme); `--tiny` runs a
# coarse 0.05 s (the water has not reached the sensor yet: a smoke test of the script).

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
if OUT.exists() and not OUT.is_dir():
    fail(f"--out {str(OUT)!r} exists and is not a directory")
OUT.mkdir(parents=True, exist_ok=True)
SETTINGS = dict(dx=0.05, t_end=0.05) if TINY else {}  # empty: the preset's dx and t_end

# %%
runs = {scheme: sphval.run("lobovsky-2d", scheme=scheme, out=OUT / f"lobovsky-{scheme}",
                           replace=True, **SETTINGS)
        for scheme in ("default", "paper")}
for scheme, run in runs.items():
    if not run.completed:  # a failed run's numbers are not results
        fail(f"the {scheme} run failed: {run.reason}")
    print(f"{scheme}: {run.status}, {run.meta['n_steps']} steps, "
          f"probe columns {', '.join(c for c in run.probes.columns if c != 't_s')}")

# %% [markdown]
# The sensor-2 metrics (on T = t√(g/H) and p/(ρ₀gH), low-passed as in the report): the
# peak, its time and the fraction of the record inside the experiment's band.

# %%
for scheme, run in runs.items():
    s2 = run.metrics["pressure"]["sensors"]["sensor2"]["filtered"]
    peak = "none" if s2["peak"] is None else f"{s2['peak']:.3f} at T = {s2['peak_time']:.3f}"
    inside = s2["band"]["fraction"]
    print(f"{scheme}: sensor 2 peak {peak}; in the band: "
          f"{'n/a' if inside is None else f'{inside:.0%}'}")

# %%
fig = sphval.plot_sensor(list(runs.values()), sensor=2)
fig.savefig(OUT / "sensor2.png", dpi=120)
print(f"wrote {OUT / 'sensor2.png'}")
