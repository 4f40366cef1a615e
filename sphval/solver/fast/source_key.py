"""The key of the compiled code: a SHA-256 over every source file the compiled loops are
built from, so that Numba's on-disk cache follows an edit of any of them.

Numba keys each cached function by the contents of the one file that defines it. The
passes of :mod:`.rates` inline functions defined in other files - the pair terms of
:mod:`sphval.solver.equations`, the closures of :mod:`sphval.solver.turbulence`, the kernel
formulas of :mod:`sphval.solver.kernels` (through :mod:`.terms` and :mod:`.kernels`) - so
on its own Numba would load a force pass compiled from the old pressure term after that
term was edited. :mod:`sphval.solver.fast` therefore caches in a folder named after
:func:`source_key` (``.../sphval-KEY16/``): an edit of any file listed by
:func:`source_files` changes the key, hence the folder, and the loops are compiled again.

The list is derived, not written down: the *compiled modules* are the modules of this
package that import ``njit`` from numba (:func:`compiled_modules`); :func:`source_files`
adds, transitively, every module of the ``sphval`` package they import (read from their
``import`` statements with :mod:`ast`, nothing is imported). A new compiled module, or a
new file a term is taken from, enters the key without anyone updating a list.

This module imports neither numba nor the compiled modules: the key is computed before
their functions are defined (a few milliseconds).
"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

FAST = Path(__file__).resolve().parent  # sphval/solver/fast
PACKAGE = FAST.parents[1]  # sphval/
#: the names a module imports from numba that make it a compiled module
COMPILERS = frozenset({"njit", "jit", "vectorize", "guvectorize", "cfunc", "stencil"})
#: characters of the key in the cache folder's name (64 bits: collisions are not a concern)
FOLDER_KEY_LENGTH = 16


def _module_name(path: Path, package: Path) -> list[str]:
    """['sphval', 'solver', 'fast', 'rates'] for PACKAGE/solver/fast/rates.py (a package's
    ``__init__.py`` is named by its package)."""
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _file_of(parts: list[str], package: Path) -> Path | None:
    """The source file of module ``parts`` inside the sphval package at ``package``, or None."""
    if not parts or parts[0] != package.name:
        return None
    base = package.parent.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _tree(path: Path) -> ast.AST:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def imported_files(path: Path, root: Path = PACKAGE) -> list[Path]:
    """The source files of the sphval modules ``path`` imports, anywhere in the file
    (relative imports resolved; ``from pkg import name`` is the module ``pkg.name`` where
    that is a module, else the package ``pkg``); ``root`` is the sphval package's folder."""
    me = _module_name(path, root)
    package = me if path.name == "__init__.py" else me[:-1]
    out: list[Path] = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            targets = [a.name.split(".") for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
            else:
                base = []
            mod = base + (node.module.split(".") if node.module else [])
            targets = [mod + [a.name] if _file_of(mod + [a.name], root) else mod
                       for a in node.names]
        else:
            continue
        for parts in targets:
            found = _file_of(parts, root)
            if found is not None and found != path and found not in out:
                out.append(found)
    return out


def _imports_a_compiler(path: Path) -> bool:
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.ImportFrom) and node.module == "numba" and not node.level:
            if any(a.name in COMPILERS for a in node.names):
                return True
    return False


def compiled_modules(root: Path = PACKAGE) -> list[str]:
    """The modules of this package whose functions Numba compiles (they import ``njit``,
    or another of :data:`COMPILERS`, from numba), by name, sorted; ``root`` is the sphval
    package's folder (default: this one)."""
    fast = root / FAST.relative_to(PACKAGE)
    return sorted(p.stem for p in fast.glob("*.py")
                  if p.name != "__init__.py" and _imports_a_compiler(p))


def source_files(root: Path = PACKAGE) -> list[Path]:
    """Every file the compiled code is built from: the compiled modules and, transitively,
    every sphval module they import, sorted by path."""
    fast = root / FAST.relative_to(PACKAGE)
    todo = [fast / f"{name}.py" for name in compiled_modules(root)]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo.extend(p for p in imported_files(path, root) if p not in seen)
    return sorted(seen)


def compute_source_key(root: Path = PACKAGE) -> str:
    """SHA-256 (hex) over the files of :func:`source_files`, each as its path inside the
    package and its bytes, read now (the same sources anywhere give the same key)."""
    digest = hashlib.sha256()
    for path in source_files(root):
        rel = path.relative_to(root.parent).as_posix().encode()
        data = path.read_bytes()
        digest.update(b"%d:%s\0%d:" % (len(rel), rel, len(data)))
        digest.update(data)
    return digest.hexdigest()


@functools.cache
def source_key() -> str:
    """:func:`compute_source_key` as this process first computed it: the key of the sources
    its compiled code was built from (the one :mod:`sphval.solver.fast` caches under, and
    the one a run records)."""
    return compute_source_key()


def folder_name(key: str | None = None) -> str:
    """The name of the cache folder of ``key`` (default: :func:`source_key`)."""
    return f"sphval-{(key or source_key())[:FOLDER_KEY_LENGTH]}"
