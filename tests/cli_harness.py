"""The command-line harness of the hostile tests: run ``sphval ARGV`` in this process and
look at what a user would see (exit status, stdout, stderr), and at what it wrote.

Used by tests/harness/test_hostile*.py and tests/report/test_paper_hostile.py.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import signal
import traceback
from dataclasses import dataclass
from pathlib import Path

from sphval.cli import main

CALL_LIMIT_S = 90  # no case needs more than a few seconds; a hang fails the case


@dataclass
class Result:
    rc: object  # the exit status, or "raised" when an exception escaped main
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return [ln for ln in self.err.splitlines() if ln.strip()]


class Hung(BaseException):
    """A command ran past its time limit (not an Exception: nothing may catch it)."""


def cli(*argv, limit_s: int = CALL_LIMIT_S) -> Result:
    """``sphval ARGV`` in this process; an exception escaping main is recorded as the
    traceback it would print; a call running past ``limit_s`` raises :class:`Hung`."""
    def alarm(signum, frame):
        raise Hung(f"still running after {limit_s} s")

    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(limit_s)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code
        except BaseException:  # noqa: BLE001 - recorded as the traceback it would print
            rc = "raised"
            err.write(traceback.format_exc())
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)
    return Result(rc, out.getvalue(), err.getvalue())


def tree(root: Path) -> dict:
    """Every path under ``root``: ("file", sha256), ("link", target) or ("dir",)."""
    out: dict = {}
    if not root.exists():
        return out
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if p.is_symlink():
            out[rel] = ("link", os.readlink(p))
        elif p.is_file():
            out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
        else:
            out[rel] = ("dir",)
    return out


def one_line(r: Result, rc: int, *names) -> str:
    """Exit status ``rc``, one line on stderr naming every one of ``names``, no traceback;
    returns the line."""
    assert "Traceback" not in r.err and r.rc != "raised", r.err
    assert r.rc == rc, (r.rc, r.err, r.out[-500:])
    assert len(r.err_lines) == 1, r.err
    for n in names:
        assert str(n) in r.err_lines[0], (n, r.err)
    return r.err_lines[0]


ERROR_LINE = re.compile(r"^sphval( [a-z]+)?: error: ")  # "sphval: error:", "sphval run: error:"


def assert_refused(r: Result, *names) -> None:
    """Refused input: exit 2, one ``sphval[ COMMAND]: error:`` line naming every one of
    ``names``."""
    line = one_line(r, 2, *names)
    assert ERROR_LINE.match(line), r.err
