"""Command line: ``python -m sphval COMMAND`` (or the ``sphval`` console script).

Commands: run, list, compare, bench, sweep, analyse, report, check. Bad input gives a one-line
error naming the value and the allowed range, exit status 2, and writes nothing.
"""

from __future__ import annotations

import argparse
import os
import json
import signal
import sys
import threading

from . import api
from .harness import cli as harness_cli
from .harness.bench import (DEFAULT_CASES, REFERENCE_RUNS, bench_compare, bench_executions,
                            bench_reference_runs, format_reference_rows,
                            format_rows)
from .harness.cost import particle_limit
from .harness.cli import UsageError, add_max_particles
from .harness.experiments import available_experiments, load_experiment
from .io.atomic import OutputError
from .io.runner import collect_warnings, warnings_note
from .solver.bounds import argtype, bound
from .solver.cases import CASES
from .solver.config import ConfigError, field_docs, parse_set
from .solver.setup import PAPER_AS_WRITTEN, SCHEMES, resolve
from .solver.execution import env_threads
from .solver.fronts import FRONT_ESTIMATORS
from .solver.geometry import ParticleLimitError, check_particle_limit
from .solver.models import REGISTRIES
from .validation.compare import compare_run, format_table
from .validation.reference import REFERENCES


def _fail(message: str) -> int:
    print(f"sphval: error: {message}", file=sys.stderr)
    return 2


def _limit(args) -> int:
    return particle_limit(getattr(args, "max_particles", None))


def _check_size(cfg, args) -> None:
    try:
        check_particle_limit(cfg, _limit(args))
    except ParticleLimitError as exc:
        raise UsageError(str(exc)) from None


def cmd_run(args) -> int:
    overrides = parse_set(args.set)
    for key, value in (("kernel", args.kernel), ("cs", args.cs), ("t_end", args.t_end)):
        if value is not None:
            overrides[key] = value
    try:
        run = api.run(args.case, dx=args.dx, out=args.out, replace=args.replace,
                      scheme=args.scheme, backend=args.backend, threads=args.threads,
                      max_particles=getattr(args, "max_particles", None), progress=None,
                      compare=False, resume=args.resume, checkpoint_s=args.checkpoint_s,
                      **overrides)
    except api.FailedRunError as exc:  # --replace whose new run failed: the earlier run is kept
        print(f"sphval: run failed: {exc}", file=sys.stderr)
        return 1
    cfg, meta, out = run.config, run.meta, run.path
    resumed = ((meta.get("execution") or {}).get("checkpoints") or {}).get("resumed_from_step")
    print(f"{cfg['case']}: {meta['status']} - {meta['n_fluid']} fluid + {meta['n_wall']} wall particles, "
          f"{meta['n_steps']} steps in {meta['wall_time_s']:.1f} s "
          f"({meta['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s) -> {args.out}"
          + (f" (resumed at step {resumed[-1]})" if resumed else ""))
    if meta["status"] != "completed":
        print(f"run failed: {meta['reason']}", file=sys.stderr)
        return 1  # a failed run's numbers are not results: no comparison table
    try:
        with collect_warnings() as caught:
            table = format_table(compare_run(out))
        print(table)
        if caught and meta["status"] == "completed":
            print(f"compare: {warnings_note(caught)}", file=sys.stderr)
    except Exception as exc:  # the run itself is complete; a comparison problem is reported
        print(f"compare: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
              file=sys.stderr)
    return 0 if meta["status"] == "completed" else 1


def cmd_list(args) -> int:
    print("cases:")
    for c in CASES.values():
        print(f"  {c.name:22s} {c.description}")
    print("schemes (sphval run --scheme NAME; scheme = NAME in an experiment):")
    for name, preset in SCHEMES.items():
        what = ", ".join(f"{k}={v}" for k, v in preset.items()) or "the field defaults"
        extra = " (dt: the paper's, scaled with dx)" if preset is PAPER_AS_WRITTEN else ""
        print(f"  {name:22s} {what}{extra}")
    for selector, (title, registry) in REGISTRIES.items():
        print(f"{title} ({selector}):")
        for m in registry.values():
            params = f" [{', '.join(m.params)}]" if m.params else ""
            print(f"  {m.name:22s} {m.description}{params}")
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
    """``sphval compare``: verify the run, then compare it. Exit status 0 for a completed
    run, 1 for a failed run (said first; with ``--show-failed`` its table follows, headed by
    the failure), 2 for a run that does not verify or a bad reference."""
    try:
        metrics = api.compare(args.run_dir, args.reference, show_failed=args.show_failed)
    except api.FailedRunError as exc:
        print(f"sphval compare: {exc}", file=sys.stderr)
        return 1
    except api.SphvalError as exc:
        print(f"sphval compare: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(metrics))
    return 0 if metrics.get("status") == "completed" else 1


def cmd_bench(args) -> int:
    if args.case is not None and args.case not in CASES:
        raise UsageError(f"--case {args.case!r} is not known; allowed: {', '.join(CASES)}")
    if args.reference_runs:
        return _bench_reference_runs(args)
    if args.dx:
        cases = [(args.case or DEFAULT_CASES[0][0], dx) for dx in args.dx]
    elif args.case is not None:
        cases = [(args.case, CASES[args.case].defaults["dx"])]  # the preset's spacing
    else:
        cases = list(DEFAULT_CASES)
    overrides = parse_set(args.set)
    if args.scheme is not None:  # resolve() takes the named scheme first, then the --set values
        overrides = {"scheme": args.scheme, **overrides}
    steps = args.steps if args.steps is not None else 50
    for case, dx in cases:  # validate every case (and its size) before timing any
        values = {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}
        _check_size(resolve(case, {**values, **overrides}), args)
    backends = [args.backend] if args.backend else None
    # the thread count checked, and clamped with run's warning, before anything runs
    executions = bench_executions(backends, args.threads)
    for case, dx in cases:
        rows = bench_compare(case, dx, steps=steps, overrides=overrides,
                             executions=executions, repeat=args.repeat, isolate=args.isolate,
                             t_end=args.t_end)
        if args.json:
            for row in rows:
                print(json.dumps(row), flush=True)
        else:
            print(format_rows(rows, args.isolate), flush=True)
    return 0


def _bench_reference_runs(args) -> int:
    """``sphval bench --reference-runs``: the paper's reference runs at their own spacing,
    each timed for a few steps and projected to its end (sphval.harness.bench)."""
    for flag, given in (("--case", args.case is not None), ("--dx", bool(args.dx)),
                        ("--t-end", args.t_end is not None)):
        if given:
            raise UsageError(f"{flag} does not apply to --reference-runs (each run has its own "
                             "case, spacing and end)")
    overrides = parse_set(args.set)
    if args.scheme is not None:
        overrides = {"scheme": args.scheme, **overrides}
    for ref in REFERENCE_RUNS:  # validate every run (and its size) before timing any
        _check_size(resolve(ref.case, {"dx": ref.dx, "t_end": ref.t_end_s, **overrides}), args)
    # numba on every core (0) unless --backend, --threads or SPHVAL_THREADS narrow it: the
    # reference runs are long runs' rates
    threads = args.threads if args.threads is not None or env_threads() is not None else 0
    executions = bench_executions([args.backend or "numba"], threads)
    rows = bench_reference_runs(executions, repeat=args.repeat, steps=args.steps,
                                overrides=overrides, isolate=args.isolate)
    if args.json:
        for row in rows:
            print(json.dumps(row), flush=True)
    else:
        print(format_reference_rows(rows), flush=True)
    return 0


MAX_BENCH_STEPS = int(bound("steps").hi)  # the bounds table's row (sphval.solver.bounds)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage block): ``sphval: error: ...``, exit 2."""

    def error(self, message):
        self.exit(2, f"sphval: error: {self.prog.split(' ', 1)[-1] + ': ' if ' ' in self.prog else ''}"
                     f"{message.splitlines()[0]}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sphval", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one case into a directory")
    r.add_argument("case", help="case preset (see `sphval list`)")
    r.add_argument("--dx", type=float, help="particle spacing [m]")
    r.add_argument("--kernel", help="smoothing kernel")
    r.add_argument("--cs", type=float, help="Smagorinsky coefficient Cs, in [0, 1]")
    r.add_argument("--t-end", type=float, dest="t_end", help="end time [s], > 0")
    r.add_argument("--scheme", help="named scheme: 'default' or 'paper' (the paper's scheme, "
                   "with its fixed dt scaled with dx); --set values override it")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any configuration field (repeatable)")
    r.add_argument("--out", required=True,
                   help="output directory: new or empty (it appears only when the run is complete)")
    r.add_argument("--replace", action="store_true",
                   help="replace the earlier run in --out (only a folder holding a sphval run)")
    r.add_argument("--resume", action="store_true",
                   help="continue the interrupted run of --out from its last checkpoint "
                        "(the same case and settings; docs/run-format.md)")
    r.add_argument("--checkpoint-s", type=float, dest="checkpoint_s", default=None,
                   metavar="SECONDS",
                   help="wall seconds between checkpoints (default: SPHVAL_CHECKPOINT_S, "
                        "else 300; 0 = never)")
    add_max_particles(r)
    _execution_options(r)
    r.set_defaults(func=cmd_run)

    ls = sub.add_parser("list", help="cases, kernels, models, estimators and configuration keys")
    ls.set_defaults(func=cmd_list)

    c = sub.add_parser("compare", help="compare a finished run with the reference data")
    c.add_argument("run_dir")
    c.add_argument("--reference", help="one reference series (default: all applicable)")
    c.add_argument("--show-failed", action="store_true", dest="show_failed",
                   help="compare a failed run anyway: its table is headed by the failure "
                        "(exit status 1 all the same)")
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("bench", help="time full steps (particle-steps/s, peak memory)")
    b.add_argument("--case", default=None,
                   help="case to time (default: dry-bed-1 at 0.0025 and 0.001 m; a case "
                        "without --dx is timed at its preset spacing)")
    b.add_argument("--dx", type=float, action="append",
                   help="spacing(s) [m] (default: 0.0025 and 0.001)")
    b.add_argument("--steps", type=argtype("steps"), default=None,
                   help=f"time steps to time, 1 to {MAX_BENCH_STEPS} (default 50; with "
                        "--reference-runs each run's own)")
    b.add_argument("--t-end", type=argtype("t_end"), dest="t_end", default=None, metavar="SECONDS",
                   help="physical time the time to solution is projected to (default: the "
                        "case's t_end, e.g. dry-bed-1 0.25 s = T 3.5)")
    b.add_argument("--reference-runs", action="store_true", dest="reference_runs",
                   help="time a short stretch of each reference run (dry bed I at 1 mm to "
                        "T = 3.5, Lobovsky H/200 to T = 7.15, column-3d at 0.01 m to 1 s) "
                        "and project its wall time (numba on every core unless --backend/"
                        "--threads)")
    b.add_argument("--scheme", help="named scheme: 'default' or 'paper' (the paper's scheme, "
                   "with its fixed dt scaled with dx); --set values override it")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    b.add_argument("--json", action="store_true", help="one JSON object per line")
    add_max_particles(b)
    b.add_argument("--repeat", type=argtype("repeat"), default=3,
                   help=f"interleaved repeats per combination, 1 to {bound('repeat').hi:g}; "
                        "medians are reported (default 3)")
    b.add_argument("--isolate", action="store_true",
                   help="each run in its own process (its own peak RSS and JIT load time)")
    b.add_argument("--backend", choices=("numba", "numpy"), default=None,
                   help="only this backend (default: both, side by side)")
    b.add_argument("--threads", type=argtype("threads"), default=None,
                   help="only this thread count for numba (default: 1 and all cores; 0 = all)")
    b.set_defaults(func=cmd_bench)

    harness_cli.add_commands(sub)
    return p


def _execution_options(parser) -> None:
    harness_cli.add_execution_options(parser)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


# what an interrupted command leaves (the guarantees of docs/guarantees.md)
_INTERRUPTED = {
    "cmd_sweep": "unfinished runs stay pending",
    "cmd_check": "unfinished runs stay pending",
    "cmd_run": "no run directory was written (an earlier one given to --replace is kept; "
               "a checkpoint written before the interrupt continues it with --resume)",
    "cmd_report": "the last complete report is kept",
    "cmd_analyse": "metrics recomputed so far are kept; run analyse again for the rest",
}


def main(argv=None) -> int:
    """Run a command. Every refused input and every unusable output (a file where a folder
    is needed, no permission, a full disk) ends in one line on stderr and exit status 2;
    failed runs give 1; an interrupt 130. ``SPHVAL_TRACEBACK=1`` shows the traceback of an
    unexpected error (otherwise one line and exit status 3)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM stops a command the way Ctrl-C does: sweep workers are stopped, and nothing
    # that did not finish is marked complete
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return args.func(args)
    except (ConfigError, UsageError, OutputError) as exc:
        return _fail(_one_line(exc))
    except OSError as exc:  # unwritable, read-only or full output, unreadable input
        name = exc.filename if exc.filename is not None else ""
        what = f"{name}: " if name else ""
        return _fail(f"{what}{exc.strerror or _one_line(exc)}")
    except KeyboardInterrupt:
        print(f"sphval: interrupted; {_INTERRUPTED.get(args.func.__name__, 'nothing was left half-written')}",
              file=sys.stderr)
        return 130
    except MemoryError:
        return _fail("out of memory; use a coarser dx or a smaller --max-particles")
    except Exception as exc:  # a bug: one line, unless asked for the traceback
        if os.environ.get("SPHVAL_TRACEBACK"):
            raise
        print(f"sphval: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(set SPHVAL_TRACEBACK=1 for the traceback)", file=sys.stderr)
        return 3
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
