"""The API's errors and the checks of its arguments that the command line makes in argparse.

Every stage raises its own exception for bad input (:class:`~sphval.solver.config.ConfigError`,
:class:`~sphval.harness.cli.UsageError`, :class:`~sphval.io.atomic.OutputError`,
:class:`~sphval.io.rundir.RunDirError`, ...); :func:`input_errors` turns each into a
:class:`SphvalError` with the same first line, which is what ``sphval: error:`` prints.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..harness.cli import UsageError, add_max_particles
from ..io.atomic import OutputError, os_error_message
from ..io.rundir import RunDirError
from ..solver.config import ConfigError
from ..solver.execution import check_execution as solver_check_execution
from ..solver.geometry import ParticleLimitError
from ..validation.reference import ReferenceMismatchError, UnknownReferenceError


class SphvalError(UsageError, ConfigError):
    """Bad input to a sphval function: an unknown case or setting, a value out of range, an
    unusable output folder, a missing, corrupt or unverifiable run. Its message is the one
    line the command line prints after ``sphval: error:`` (exit status 2). Nothing was
    written.

    It is a :class:`~sphval.harness.cli.UsageError` and a
    :class:`~sphval.solver.config.ConfigError` (so also a ``ValueError``)."""


class FailedRunError(SphvalError):
    """A run that failed (its status is ``"failed"``: a blow-up, the sanity gate, the
    density-error limit) where a completed run is needed: :func:`compare` without
    ``show_failed=True``, or :func:`run` with ``replace=True`` whose new run failed (the
    earlier run was kept byte for byte). ``path`` is the run's folder, ``reason`` why it
    failed. The command line prints the message and exits with status 1, as for any
    failed run."""

    def __init__(self, message: str, path=None, reason: str | None = None):
        super().__init__(message)
        self.path = None if path is None else Path(path)
        self.reason = reason


# what the stages raise for bad input; each becomes a SphvalError with the same first line
INPUT_ERRORS = (ConfigError, UsageError, OutputError, RunDirError, UnknownReferenceError,
                ReferenceMismatchError, ParticleLimitError)


def first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


@contextmanager
def input_errors():
    """Inside: the stages' input errors re-raised as :class:`SphvalError` (first line kept),
    and an unusable output (``OSError``: a path under /proc, no permission, a full disk) as
    the command line's one line (``PATH: reason``)."""
    try:
        yield
    except SphvalError:
        raise
    except INPUT_ERRORS as exc:
        raise SphvalError(first_line(exc)) from exc
    except OSError as exc:
        raise SphvalError(os_error_message(exc)) from exc


def _option_type(add: Callable[[argparse.ArgumentParser], None], flag: str):
    """The ``type`` the command line parses ``flag`` with (the option ``add`` declares)."""
    parser = argparse.ArgumentParser(add_help=False)
    add(parser)
    return parser._option_string_actions[flag].type  # noqa: SLF001 - the parser's own table


_MAX_PARTICLES = _option_type(add_max_particles, "--max-particles")


def check_max_particles(value: Any) -> int | None:
    """``max_particles`` as ``--max-particles`` reads it (an integer in its range; None:
    the environment or the default), else :class:`SphvalError` with its message."""
    if value is None:
        return None
    try:  # as typed: 'abc', 'nan', '5.0' and 'True' are refused as on the command line
        return _MAX_PARTICLES(str(value))
    except argparse.ArgumentTypeError as exc:
        raise SphvalError(f"--max-particles: {exc}") from None


def check_flag(name: str, value: Any, none_ok: bool = False) -> None:
    """``value`` must be True or False (or None, when ``none_ok``)."""
    if not (isinstance(value, bool) or (none_ok and value is None)):
        allowed = "True, False or None" if none_ok else "True or False"
        raise SphvalError(f"{name}={value!r}: expected {allowed}")


def check_execution(backend: Any, threads: Any) -> None:
    """``backend`` and ``threads`` (None: ``SPHVAL_BACKEND``, ``SPHVAL_THREADS``) checked as
    the command line checks them (:func:`sphval.solver.execution.check_execution`), before
    anything is written; :class:`SphvalError` with its message."""
    with input_errors():
        solver_check_execution(backend, threads)
