"""The compiled cache follows the source (issue 30, item 8): Numba keys a cached function by
its own file only, so the compiled loops are cached in a folder keyed to every file they
inline (``sphval.solver.fast.source_key``). An edit of a term in ``solver/equations.py``
then recompiles, in a copy of the package, where Numba alone would load the old term."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import sphval
from sphval.solver.fast import source_key as S

PACKAGE = Path(sphval.__file__).resolve().parent

# the pressure term of eq. (11) as written, and the same term with a factor 2
TERM = "    return -(p_over_rho2_a + p_over_rho2_b) * F\n"
EDITED = "    return -2.0 * (p_over_rho2_a + p_over_rho2_b) * F\n"


def _copy(tmp_path: Path) -> Path:
    """A copy of the sphval package under ``tmp_path/src`` (no byte-code, no cache)."""
    dst = tmp_path / "src" / "sphval"
    shutil.copytree(PACKAGE, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dst


def _edit_pressure_term(package: Path) -> None:
    path = package / "solver" / "equations.py"
    text = path.read_text()
    assert text.count(TERM) == 1, "the pressure term is no longer written as this test expects"
    path.write_text(text.replace(TERM, EDITED))


def _run(package: Path, cache: Path, code: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(package.parent), "NUMBA_CACHE_DIR": str(cache),
           "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=package.parent, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_key_covers_every_file_a_compiled_function_comes_from():
    """Every function Numba compiles for the backend (each dispatcher of the compiled
    modules, the inlined terms included) is defined in a file of the key, and caches in the
    keyed folder; the import leaves Numba's own setting as it found it."""
    import sphval.solver.fast as F

    files = set(S.source_files())
    names = {p.relative_to(PACKAGE).as_posix() for p in files}
    assert {"solver/equations.py", "solver/turbulence.py", "solver/kernels.py",
            "solver/fast/rates.py", "solver/fast/terms.py"} <= names
    seen = 0
    for module in list(sys.modules.values()):
        if not getattr(module, "__name__", "").startswith(F.__name__ + "."):
            continue
        for value in vars(module).values():
            if isinstance(value, numba.core.dispatcher.Dispatcher):
                seen += 1
                src = Path(value.py_func.__code__.co_filename).resolve()
                assert src in files, (module.__name__, value.py_func.__name__, src)
                assert S.folder_name() in Path(value._cache._cache_path).parts, value
    assert seen > 20
    assert numba.config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")


def test_an_edit_of_any_keyed_file_changes_the_key_and_other_files_do_not(tmp_path):
    copy = _copy(tmp_path)
    key = S.compute_source_key(copy)
    assert key == S.compute_source_key(PACKAGE)  # the same sources anywhere: the same key
    keyed = S.source_files(copy)
    for path in keyed:
        original = path.read_bytes()
        path.write_bytes(original + b"\n# edited\n")
        assert S.compute_source_key(copy) != key, path
        path.write_bytes(original)
    assert S.compute_source_key(copy) == key
    unrelated = copy / "solver" / "config.py"  # read by the backend's glue, not compiled
    assert unrelated not in keyed
    unrelated.write_text(unrelated.read_text() + "\n# edited\n")
    assert S.compute_source_key(copy) == key


def test_a_new_compiled_module_and_what_it_imports_enter_the_key(tmp_path):
    copy = _copy(tmp_path)
    (copy / "solver" / "extra_term.py").write_text("def twice(x):\n    return 2.0 * x\n")
    (copy / "solver" / "fast" / "extra.py").write_text(
        "from numba import njit\n\nfrom .. import extra_term\n\n"
        "f = njit(cache=True)(extra_term.twice)\n")
    assert "extra" in S.compiled_modules(copy)
    assert copy / "solver" / "extra_term.py" in S.source_files(copy)


# a compiled function of its own file that inlines the pressure term of equations.py (through
# fast/terms.py), as the force pass does: its own file never changes below
PROBE_MODULE = '''"""A compiled function added by the test: it inlines eq. (11)'s pressure term."""
from numba import njit

from .terms import pressure_pair


@njit(cache=True)
def pressure_of(a, b, F):
    return pressure_pair(a, b, F)
'''

PROBE = r"""
import json
import numba
from sphval.solver.fast import probe_term as P
from sphval.solver.fast.source_key import folder_name
value = P.pressure_of(1.0, 2.0, 0.5)
print(json.dumps({"value": value, "hits": sum(P.pressure_of.stats.cache_hits.values()),
                  "misses": sum(P.pressure_of.stats.cache_misses.values()),
                  "folder": folder_name(), "path": P.pressure_of._cache._cache_path,
                  "numba_cache_dir": numba.config.CACHE_DIR}))
"""


def test_an_edited_term_is_compiled_again_not_loaded_from_the_cache(tmp_path):
    copy = _copy(tmp_path)
    (copy / "solver" / "fast" / "probe_term.py").write_text(PROBE_MODULE)
    cache = tmp_path / "cache"
    first = _run(copy, cache, PROBE)
    assert first["value"] == -(1.0 + 2.0) * 0.5 and first["misses"] == 1
    assert Path(first["path"]).is_relative_to(cache / first["folder"])  # inside NUMBA_CACHE_DIR
    assert first["numba_cache_dir"] == str(cache)  # Numba's setting restored after the import
    again = _run(copy, cache, PROBE)  # nothing edited: loaded from the cache
    assert again["value"] == first["value"] and again["hits"] == 1 and again["misses"] == 0
    _edit_pressure_term(copy)
    edited = _run(copy, cache, PROBE)  # probe_term.py is unchanged, equations.py is not
    assert edited["folder"] != first["folder"]
    assert edited["misses"] == 1 and edited["hits"] == 0
    assert edited["value"] == -2.0 * (1.0 + 2.0) * 0.5


BACKENDS = r"""
import json
import numpy as np
from sphval.solver.backends import make_backend
from sphval.solver.execution import Execution
from sphval.solver.fast.backend import NumbaBackend
from sphval.solver.geometry import initial_state
from sphval.solver.kernels import make_kernel
from sphval.solver.setup import resolve
from sphval.solver.simulation import wall_context
NumbaBackend._warm.add(2)  # compile only what one evaluation of the rates needs
# without turbulence: the strain pass is not compiled (the force pass holds eq. (11))
cfg = resolve("hydrostatic-tank", {"dx": 0.02, "column_width": 0.08, "column_height": 0.08,
                                   "tank_length": 0.08, "turbulence": "none"})
init = initial_state(cfg)
kernel = make_kernel(cfg.kernel, cfg.dim)
out = {}
for name in ("numba", "numpy"):
    b = make_backend(cfg, kernel, init.mass, init.n_fluid, Execution(name, 1),
                     walls=wall_context(cfg, init))
    pairs = b.build_pairs(init.position)
    r = b.compute_rates(pairs, init.position, np.zeros_like(init.position), init.density.copy())
    out[name] = np.concatenate([a[:init.n_fluid] for a in r.acceleration]).tolist()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_the_compiled_backend_follows_an_edit_of_the_pressure_term(tmp_path):
    """End to end, on the real passes: the force pass is compiled and cached, the pressure
    term is edited, and the next process's compiled accelerations are the NumPy backend's
    with the edited term, not the cached ones (15-20 s per process on the 2-core VM: each
    compiles the passes one evaluation needs)."""
    copy = _copy(tmp_path)
    cache = tmp_path / "cache"
    before = {k: np.array(v) for k, v in _run(copy, cache, BACKENDS).items()}
    np.testing.assert_allclose(before["numba"], before["numpy"], rtol=0, atol=1e-12)
    _edit_pressure_term(copy)
    after = {k: np.array(v) for k, v in _run(copy, cache, BACKENDS).items()}
    assert np.max(np.abs(after["numpy"] - before["numpy"])) > 0.1  # the edit matters
    np.testing.assert_allclose(after["numba"], after["numpy"], rtol=0, atol=1e-12)
