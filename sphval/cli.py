"""Command line: ``python -m sphval COMMAND`` (or the ``sphval`` console script).

Commands: run, list, compare, bench, sweep, analyse, report, check. Bad input gives a one-line
error naming the value and the allowed range, exit status 2, and writes nothing.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

from .harness import cli as harness_cli
from .harness.bench import DEFAULT_CASES, bench_case
from .harness.cli import UsageError
from .harness.experiments import available_experiments, load_experiment
from .io.runner import run_to_directory
from .solver.cases import CASES
from .solver.config import ConfigError, field_docs, parse_set, resolve
from .solver.fronts import FRONT_ESTIMATORS
from .solver.kernels import KERNELS, make_kernel
from .solver.turbulence import TURBULENCE_MODELS
from .validation.compare import compare_run, format_table, main_compare
from .validation.reference import REFERENCES


def _fail(message: str) -> int:
    print(f"sphval: error: {message}", file=sys.stderr)
    return 2


def cmd_run(args) -> int:
    overrides = parse_set(args.set)
    for key, value in (("dx", args.dx), ("kernel", args.kernel), ("cs", args.cs), ("t_end", args.t_end)):
        if value is not None:
            overrides[key] = value
    cfg = resolve(args.case, overrides)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a directory")
    meta = run_to_directory(cfg, out, progress=None)
    print(f"{cfg.case}: {meta['status']} - {meta['n_fluid']} fluid + {meta['n_wall']} wall particles, "
          f"{meta['n_steps']} steps in {meta['wall_time_s']:.1f} s "
          f"({meta['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s) -> {out}")
    if meta["status"] != "completed":
        print(f"run failed: {meta['reason']}", file=sys.stderr)
    try:
        print(format_table(compare_run(out)))
    except Exception as exc:  # the run itself is complete; a comparison problem is reported
        print(f"compare: {exc}", file=sys.stderr)
    return 0 if meta["status"] == "completed" else 1


def cmd_list(args) -> int:
    print("cases:")
    for c in CASES.values():
        print(f"  {c.name:22s} {c.description}")
    print("kernels:")
    for name in KERNELS:
        print(f"  {name:22s} {make_kernel(name, 2).description}")
    print("turbulence models:")
    for m in TURBULENCE_MODELS.values():
        print(f"  {m.name:22s} {m.description}")
    print("density diffusion:")
    print(f"  {'none':22s} the paper as written")
    print(f"  {'delta-sph':22s} Molteni-Colagrossi delta-SPH (remedy for the pressure noise; default)")
    print("front estimators:")
    for name, (_, doc) in FRONT_ESTIMATORS.items():
        print(f"  {name:22s} {doc}")
    print("reference data:")
    for name, spec in REFERENCES.items():
        print(f"  {name:26s} {spec.description}")
    print("experiments (sphval sweep NAME):")
    for name in available_experiments():
        exp = load_experiment(name)
        first = exp.description.splitlines()[0] if exp.description else ""
        print(f"  {name:22s} {len(exp.runs)} runs. {first}")
    print("configuration keys (--set KEY=VALUE):")
    for key, doc in field_docs().items():
        print(f"  {key:22s} {doc}")
    return 0


def cmd_compare(args) -> int:
    return main_compare(args.run_dir, args.reference)


def cmd_bench(args) -> int:
    cases = DEFAULT_CASES if not args.dx else [(args.case, dx) for dx in args.dx]
    overrides = parse_set(args.set)
    resolve(args.case if args.dx else DEFAULT_CASES[0][0], overrides)  # validate early
    for case, dx in cases:
        row = bench_case(case, dx, steps=args.steps, overrides=overrides)
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(f"{row['case']} dx={row['dx']:g} m: {row['n_particles']} particles, "
                  f"{row['step_time_ms']:.1f} ms/step, "
                  f"{row['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s, "
                  f"peak RSS {row['peak_rss_mb']:.0f} MB", flush=True)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphval", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one case into a directory")
    r.add_argument("case", help="case preset (see `sphval list`)")
    r.add_argument("--dx", type=float, help="particle spacing [m]")
    r.add_argument("--kernel", help="smoothing kernel")
    r.add_argument("--cs", type=float, help="Smagorinsky coefficient Cs, in [0, 1]")
    r.add_argument("--t-end", type=float, dest="t_end", help="end time [s], > 0")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any configuration field (repeatable)")
    r.add_argument("--out", required=True, help="output directory")
    r.set_defaults(func=cmd_run)

    ls = sub.add_parser("list", help="cases, kernels, models, estimators and configuration keys")
    ls.set_defaults(func=cmd_list)

    c = sub.add_parser("compare", help="compare a finished run with the reference data")
    c.add_argument("run_dir")
    c.add_argument("--reference", help="one reference series (default: all applicable)")
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("bench", help="time full steps (particle-steps/s, peak memory)")
    b.add_argument("--case", default="dry-bed-1")
    b.add_argument("--dx", type=float, action="append", help="spacing(s) [m] (default: 0.0025 and 0.001)")
    b.add_argument("--steps", type=int, default=50)
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    b.add_argument("--json", action="store_true", help="one JSON object per line")
    b.set_defaults(func=cmd_bench)

    harness_cli.add_commands(sub)
    return p


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM stops a command the way Ctrl-C does: sweep workers are stopped, and nothing
    # that did not finish is marked complete
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return args.func(args)
    except (ConfigError, UsageError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print("sphval: interrupted; unfinished runs stay pending", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
