"""sphval: a validation and benchmark suite for weakly-compressible SPH dam-break flows.

The solver implements Yang & Peng, "Simulation of dam-break flow with SPH method"
(equation numbers as in ``docs/equations.md``) with NumPy arrays, ``scipy.spatial.cKDTree``
neighbour pairs and ``np.bincount`` scatter.
"""

__version__ = "0.1.0"
