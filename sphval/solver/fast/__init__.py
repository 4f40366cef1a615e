"""The compiled, parallel backend (Numba) of the solver: the same equations as
:mod:`sphval.solver.rhs`, as fused per-particle gather loops.

* :mod:`.kernels` - W and F = (1/r) dW/dr per kernel (eqs. (16), (17), Wendland C2);
* :mod:`.pairs` - one scalar function per pair term, named like its NumPy twin;
* :mod:`.cells` - the O(N) cell-linked list and the CSR neighbour list;
* :mod:`.rates` - the parallel gather passes (density, strain/closure, force);
* :mod:`.backend` - :class:`~.backend.NumbaBackend`, the interface the integrator calls.

Compiled code is cached on disk (``cache=True``, in ``__pycache__``): the first run on a
machine compiles (~30 s), later processes load it in about a second.
"""

import os

# Idle OpenMP threads sleep instead of spinning: on a machine shared with other processes a
# spinning worker takes the core the other worker needs, and two threads then ran 5-10x
# slower than one (measured on the 2-core reference VM under load). Set before numba
# starts its threading layer; an explicit setting in the environment wins.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")
