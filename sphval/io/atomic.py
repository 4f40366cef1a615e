"""Safe writing: atomic files, folders that appear only when complete, and the one rule
for deleting anything.

* Every result file is written to a temporary name in the same folder and moved into place
  with ``os.replace`` (atomic on POSIX and Windows within one filesystem): a reader sees
  the old file or the complete new one, never half.
* A folder that is built from several files (a run directory, a report) is built in a
  temporary sibling and renamed into place only when complete (:func:`replace_dir`).
* Every path sphval deletes or overwrites is checked by :func:`ensure_inside` against the
  folder the command owns (``--results``, the reports folder, ``--out``); the only tree
  deletion is :func:`safe_rmtree`, which checks first.
* Names that become path components (experiment names, ``report NAME``) must be slugs
  (:func:`check_slug`).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import tempfile
from pathlib import Path
from typing import Callable, TypeVar

T = TypeVar("T")

# a name that is one safe path component: letters, digits, '-', '_' and '.', starting with a
# letter or digit, at most 64 characters ('..', '/', '\\', spaces and control bytes excluded)
SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


class OutputError(Exception):
    """An output location that cannot be used (a file where a folder is needed, not
    writable, full, or outside the folder the command owns): one line, exit status 2."""


class UnsafePathError(OutputError):
    """A path sphval was about to delete or overwrite lies outside the folder it owns."""


def is_slug(name) -> bool:
    return isinstance(name, str) and SLUG.fullmatch(name) is not None and ".." not in name


def check_slug(what: str, name) -> str:
    """Return ``name`` if it is a slug, else raise :class:`OutputError` naming it."""
    if not is_slug(name):
        raise OutputError(f"{what} {name!r} is not a valid name: use 1-64 letters, digits, "
                          "'-', '_' or '.', starting with a letter or digit (no '/', '..' or spaces)")
    return name


def ensure_inside(path, root) -> Path:
    """``path`` if it lies strictly inside ``root`` (both resolved, symlinks followed on
    the parent), else raise :class:`UnsafePathError`. Used before every delete/overwrite."""
    root_r = Path(root).resolve()
    p = Path(path)
    # resolve the parent, not the entry itself: a symlink inside root is removed as a link
    p_r = p.parent.resolve() / p.name
    if p.name in ("", ".", "..") or root_r == p_r or root_r not in p_r.parents:
        raise UnsafePathError(f"refusing to delete or overwrite {str(p)!r}: it is not inside "
                              f"the folder sphval owns here ({str(root)!r})")
    return p


def safe_rmtree(path, root, missing_ok: bool = True) -> None:
    """Delete the tree ``path`` after :func:`ensure_inside` (a symlink is unlinked, never
    followed)."""
    p = ensure_inside(path, root)
    if p.is_symlink() or p.is_file():
        p.unlink(missing_ok=True)
        return
    if not p.exists():
        if missing_ok:
            return
        raise FileNotFoundError(p)
    shutil.rmtree(p)


def os_error_message(exc: OSError) -> str:
    """The command line's one line for an OSError: ``FILENAME: reason`` (``sphval.cli.main``
    prints it after ``sphval: error:``; the API raises it as a SphvalError)."""
    text = str(exc).strip()
    reason = exc.strerror or (text.splitlines()[0] if text else type(exc).__name__)
    return f"{exc.filename}: {reason}" if exc.filename else reason


def _os_error(path, exc: OSError) -> OutputError:
    reason = exc.strerror or type(exc).__name__
    return OutputError(f"cannot write {str(path)!r}: {reason}")


def prepare_dir(path, what: str, create: bool = True) -> Path:
    """Check that ``path`` can be used as an output folder: not a file, writable (created
    with its parents when ``create``). Raises :class:`OutputError` naming ``what`` (e.g.
    ``--results``) before anything else is written."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{what} {str(p)!r} exists and is not a directory")
    if not p.exists():
        # the nearest existing ancestor must be a writable directory
        anc = p
        while not anc.exists():
            anc = anc.parent
        if not anc.is_dir():
            raise OutputError(f"{what} {str(p)!r}: {str(anc)!r} is not a directory")
        if not os.access(anc, os.W_OK | os.X_OK):
            raise OutputError(f"{what} {str(p)!r} cannot be created: {str(anc)!r} is not writable")
        if create:
            try:
                p.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise _os_error(p, exc) from None
        return p
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {str(p)!r} is not writable")
    return p


def write_atomic(path, write: Callable[[str], object]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then move it into place.
    The temporary file is removed if ``write`` raises (a full disk leaves nothing behind)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def write_bytes(path, data: bytes) -> None:
    """Write ``data`` to a new file (one place for every bulk write, so a test can make the
    disk 'full' by patching it)."""
    with open(path, "wb") as fh:
        fh.write(data)


def temp_sibling(target, tag: str) -> Path:
    """A fresh, empty hidden folder beside ``target``: ``.NAME.TAG-HOST-PID-XXXX``."""
    target = Path(target)
    host = socket.gethostname().split(".")[0] or "host"
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.{tag}-{host}-{os.getpid()}-",
                                 dir=target.parent))


def replace_dir(target, build: Callable[[Path], T], root=None,
                replace_ok: Callable[[Path], bool] | None = None) -> T:
    """Build a folder with ``build(tmp)`` in a temporary sibling of ``target`` and swap it in
    only when ``build`` returned: readers see the old folder or the complete new one.

    If ``build`` raises, the temporary folder is removed and ``target`` is untouched. An
    existing ``target`` is replaced only if it is empty or ``replace_ok(target)`` is true
    (else :class:`OutputError`); the old folder is deleted after the swap. ``root`` is the
    folder sphval owns here (default: ``target``'s parent): every delete is checked
    against it. Returns what ``build`` returned.
    """
    target = Path(target)
    root = Path(root) if root is not None else target.parent
    ensure_inside(target, root)
    if target.exists() and not target.is_dir():
        raise OutputError(f"{str(target)!r} exists and is not a directory")
    if target.is_dir() and any(target.iterdir()) and not (replace_ok and replace_ok(target)):
        raise OutputError(f"{str(target)!r} is not empty")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_sibling(target, "building")
    try:
        result = build(tmp)
        os.chmod(tmp, 0o755)
        if target.is_dir():
            old = temp_sibling(target, "old")
            os.rmdir(old)
            os.rename(target, old)
            try:
                os.rename(tmp, target)
            except BaseException:
                os.rename(old, target)  # put the last good folder back
                raise
            safe_rmtree(old, root)
        else:
            os.rename(tmp, target)
    except BaseException:
        safe_rmtree(tmp, root)
        raise
    return result


def pid_alive(pid) -> bool:
    """True when a process with id ``pid`` (a positive int) exists on this host, this one
    included; a process of another user counts as alive."""
    if isinstance(pid, bool) or not isinstance(pid, int) or pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
