"""The compiled, parallel backend (Numba) of the solver: the same equations as
:mod:`sphval.solver.rhs`, as fused per-particle gather loops.

* :mod:`.kernels` - W and F = (1/r) dW/dr per kernel (eqs. (16), (17), Wendland C2);
* :mod:`.terms` - the pair terms and closures of the reference, compiled for scalars;
* :mod:`.cells` - the O(N) cell-linked list and the CSR neighbour list;
* :mod:`.rates` - the parallel gather passes (density, strain/closure, force);
* :mod:`.backend` - :class:`~.backend.NumbaBackend`, the interface the integrator calls.

Compiled code is cached on disk (``cache=True``): the first run on a machine compiles
(~30 s), later processes load it in about a second. The cache folder is keyed to the
sources the loops are compiled from (:mod:`.source_key`: this package's compiled modules
and every file whose functions they inline, such as :mod:`sphval.solver.equations`): an
edit of any of them gives a new folder ``sphval-KEY16`` and a new compilation, where Numba
alone would load the loops compiled from the old term. The folder lies inside the one
Numba would use (``NUMBA_CACHE_DIR`` when set, else ``__pycache__`` beside these sources,
else Numba's user cache folder); where none of them is writable (a read-only install, HOME
unset: ``cache=True`` would fail at import) inside a folder of this user under the
system's temporary directory (:func:`keyed_cache_folder`), with a warning naming it.
Importing this package defines the compiled functions (nothing is compiled before a run
needs it).
"""

import importlib
import os
import sys
import tempfile

from .source_key import compiled_modules, folder_name

# Idle OpenMP threads sleep instead of spinning: on a machine shared with other processes a
# spinning worker takes the core the other worker needs, and two threads then ran 5-10x
# slower than one (measured on the 2-core reference VM under load). Set before numba
# starts its threading layer; an explicit setting in the environment wins.
#
# The price on an otherwise idle machine: each parallel region of a step wakes its sleeping
# worker (5 regions a step: .rates, "Chunks"). With the 12 regions a step had before the
# passes were merged, on the 2-core VM, dry-bed-1 at 1 mm on 2 threads took 10.9 ms per
# step with this default and 8.75 ms with GOMP_SPINCOUNT=10000000 (libgomp spins ~0.1 s
# before it sleeps; medians of 13 interleaved pairs, the machine otherwise idle), but
# 18-22 ms against 53-61 ms when three other single-thread runs shared the two cores. So
# spinning is an opt-in for a dedicated machine: set GOMP_SPINCOUNT (libgomp honours it
# under the passive policy too). Either way the results are bit-identical: only the
# waiting differs. Each run records the settings in meta.json (execution.threading).
#
# A bounded spin (issue 27): where the machine is idle when the package is imported (1-minute
# load average below IDLE_LOAD) and neither variable is set, idle workers spin
# BOUNDED_SPINCOUNT rounds (libgomp's own default for an unset policy, well under a
# millisecond) before they sleep, which saves the wake-up at each region when nothing else
# wants the core. On a loaded machine they never spin: measured on the 2-core VM with the
# load average at 3-7 (other runs and tests beside it), dry-bed-1 at 1 mm on 2 threads took
# 60 ms per step passive, 108 ms with GOMP_SPINCOUNT=30000 and 176 ms with 300000 (medians
# of 3, interleaved). A single-thread run (every run of a sweep with as many jobs as cores)
# has no worker to spin.
IDLE_LOAD = 0.5
BOUNDED_SPINCOUNT = 300_000


def _bounded_spin_where_idle() -> None:
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        return  # an explicit setting wins
    try:
        idle = os.getloadavg()[0] < IDLE_LOAD
    except OSError:  # no load average on this platform: do not spin
        idle = False
    if idle:
        os.environ["GOMP_SPINCOUNT"] = str(BOUNDED_SPINCOUNT)


_bounded_spin_where_idle()
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

# the environment variables that set how idle threads wait (recorded with each run)
WAIT_VARIABLES = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")


def wait_settings() -> dict:
    """The idle-thread wait settings in effect (unset variables as None)."""
    return {name: os.environ.get(name) for name in WAIT_VARIABLES}


def _numba_default_folder(config, caching) -> str | None:
    """The folder Numba would cache this package's code in by itself: ``NUMBA_CACHE_DIR``
    when set, else ``__pycache__`` beside these sources when writable, else Numba's user
    cache folder when writable; None when none of them is (or a locator cannot decide)."""
    if config.CACHE_DIR:  # type: ignore[attr-defined]  # set from the environment when numba.config is imported
        return str(config.CACHE_DIR)  # type: ignore[attr-defined]

    def probe():  # a function of this package's folder, as the compiled ones
        pass

    classes = getattr(caching, "CacheImpl", getattr(caching, "_CacheImpl", None))
    if classes is None:
        return None
    path = probe.__code__.co_filename
    try:
        for cls in classes._locator_classes:
            locator = cls.from_function(probe, path)
            if locator is not None:
                return str(locator.get_cache_path())
    except Exception:  # noqa: BLE001 - a locator that cannot decide: none found
        return None
    return None


def _writable_folder(folder: str) -> bool:
    """Create ``folder`` (0700 where new) and tell whether this user may write in it."""
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _temp_folder() -> str:
    """``TMPDIR/sphval-numba-cache-UID`` (created 0700; a folder of that name that is not
    this user's is not used: a fresh temporary folder then)."""
    folder = os.path.join(tempfile.gettempdir(), f"sphval-numba-cache-{os.getuid()}")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        st = os.stat(folder)
        if st.st_uid != os.getuid() or not os.access(folder, os.W_OK):
            raise PermissionError
    except OSError:
        folder = tempfile.mkdtemp(prefix="sphval-numba-cache-")
    return folder


def keyed_cache_folder() -> str:
    """The folder the compiled code is cached in: ``sphval-KEY16`` (KEY the
    :func:`~.source_key.source_key` of the sources it is compiled from) inside the folder
    Numba would use by itself (an explicit ``NUMBA_CACHE_DIR``, ``__pycache__`` beside these
    sources, Numba's user cache folder). Where none of them is writable (a read-only
    install, HOME unset) inside ``TMPDIR/sphval-numba-cache-UID``, with a warning naming it."""
    from numba.core import caching, config

    base = _numba_default_folder(config, caching)
    if base is not None:
        folder = os.path.join(base, folder_name())
        if _writable_folder(folder):
            return folder
    folder = os.path.join(_temp_folder(), folder_name())
    if not _writable_folder(folder):
        folder = tempfile.mkdtemp(prefix="sphval-numba-cache-")
    sys.stderr.write(f"sphval: warning: no writable Numba cache folder (sources read-only, no "
                     f"home folder); caching compiled code in {folder} (set NUMBA_CACHE_DIR "
                     "to choose)\n")
    return folder


def _define_compiled_modules() -> None:
    """Import every compiled module (:func:`~.source_key.compiled_modules`) with Numba's
    cache folder set to :func:`keyed_cache_folder`: each function fixes its cache folder
    when it is defined, so every one of them caches under the key. Numba's setting is
    restored afterwards (other packages' compiled functions cache where they did)."""
    from numba.core import config

    previous = config.CACHE_DIR  # type: ignore[attr-defined]  # set from the environment when numba.config is imported
    config.CACHE_DIR = keyed_cache_folder()  # type: ignore[attr-defined]
    try:
        for name in compiled_modules():
            importlib.import_module(f"{__name__}.{name}")
    finally:
        config.CACHE_DIR = previous  # type: ignore[attr-defined]


_define_compiled_modules()
