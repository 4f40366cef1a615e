"""Loader for the experimental reference data shipped inside the package (``sphval/data/``).

Each CSV starts with ``#`` comment lines (provenance, definitions, caveats) followed by a
header row and numeric rows.  :func:`load_reference` returns a :class:`ReferenceSeries`
holding the two axes used for comparison plus every header comment line verbatim.

The data folder is the package resource ``sphval/data`` (read through
:mod:`importlib.resources`, so it is found in an installed wheel as in a checkout) unless
the environment variable ``SPHVAL_DATA`` names another folder.

Conventions are checked explicitly: :func:`check_conventions` raises
:class:`ReferenceMismatchError` when a run's aspect ratio n^2 = H0/a differs from the
series' n^2 -- comparing an n^2 = 1 run with n^2 = 2 data is an error, not a plot.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

try:
    from importlib.resources.abc import Traversable
except ImportError:  # Python 3.10
    from importlib.abc import Traversable

__all__ = [
    "DATA_ENV_VAR",
    "FRONT_REFERENCES",
    "HEIGHT_REFERENCE",
    "PRIMARY_FRONT_REFERENCE",
    "REFERENCES",
    "ReferenceMismatchError",
    "ReferenceSeries",
    "ReferenceSpec",
    "UnknownReferenceError",
    "check_conventions",
    "citation",
    "data_dir",
    "list_references",
    "load_reference",
]

DATA_ENV_VAR = "SPHVAL_DATA"
#: The package and folder holding the reference data (package data, see pyproject.toml).
DATA_PACKAGE, DATA_FOLDER = "sphval", "data"

#: Martin & Moyce (1952) column width a = 2.25 in, in metres.
MARTIN_MOYCE_A_M = 2.25 * 0.0254


class ReferenceMismatchError(ValueError):
    """A run and a reference series use incompatible conventions (e.g. different n^2)."""


class UnknownReferenceError(KeyError):
    """No reference series is registered under the requested name."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class ReferenceSpec:
    """How to read one registered series from its CSV file."""

    filename: str  # relative to the data folder
    quantity: str  # "front", "height", "force" or "velocity"
    x_col: str
    y_col: str
    n2: float | None  # aspect ratio H0/a of the experiment; None if not a column collapse
    a_m: float | None  # experiment's column width a [m]; None if not applicable
    description: str
    select: tuple | None = None  # (column, value): only the rows of a long-format file with it


@dataclass
class ReferenceSeries:
    """One reference curve y(x) on its own (normally dimensionless) axes."""

    name: str
    quantity: str
    x: np.ndarray
    y: np.ndarray
    x_name: str
    y_name: str
    n2: float | None
    a_m: float | None
    source: str
    header: list[str] = field(default_factory=list)
    path: Traversable | None = None  # a Path for a package on disk
    description: str = ""

    def __len__(self) -> int:
        return int(self.x.size)


_MM = "martin_moyce_1952"
_YP = "yeh_petroff"
_LB = "lobovsky_2014"
_KL = "spheric_test2/kleefsman2005_pressures_heights.csv"

#: Lobovsky et al. (2014): water column a = 0.600 m, H = 0.300 m (n^2 = 0.5).
LOBOVSKY_A_M = 0.600
LOBOVSKY_H_M = 0.300
#: Lobovsky et al. (2014) Table 2 (the peak statistics of the repetitions).
LOBOVSKY_PEAKS_FILE = f"{_LB}/peak_pressure_H300_table2.csv"
#: Kleefsman et al. (2005), SPHERIC Test 2: water 1.228 m long, 0.55 m deep.
SPHERIC_A_M = 1.228
SPHERIC_H_M = 0.55

#: Registry of named reference series.
REFERENCES: dict[str, ReferenceSpec] = {
    "martin-moyce-table2": ReferenceSpec(
        f"{_MM}/front_n2-2_table2.csv", "front", "T", "Z", 2.0, MARTIN_MOYCE_A_M,
        "Martin & Moyce (1952) surge front, Table 2 (primary anchor, T <= 3.33)",
    ),
    "martin-moyce-fig3-long": ReferenceSpec(
        f"{_MM}/front_n2-2_a2.25in_fig3_long.csv", "front", "T", "Z", 2.0, MARTIN_MOYCE_A_M,
        "Martin & Moyce (1952) surge front digitised from Fig. 3 (to Z ~ 14)",
    ),
    "martin-moyce-lethe": ReferenceSpec(
        f"{_MM}/front_n2-2_lethe_transcription.csv", "front", "T", "Z", 2.0, MARTIN_MOYCE_A_M,
        "Martin & Moyce (1952) surge front, independent transcription (Lethe)",
    ),
    "martin-moyce-koshizuka-oka": ReferenceSpec(
        f"{_MM}/front_n2-2_via_koshizuka_oka_1996.csv", "front", "T", "Z", 2.0,
        MARTIN_MOYCE_A_M,
        "Martin & Moyce (1952) surge front as re-plotted by Koshizuka & Oka (1996); "
        "dimensional columns of the file are for a = 1 m, T/Z derived",
    ),
    "martin-moyce-table6-height": ReferenceSpec(
        f"{_MM}/height_n2-2_table6.csv", "height", "tau", "H", 2.0, MARTIN_MOYCE_A_M,
        "Martin & Moyce (1952) residual column height at the back wall, Table 6",
    ),
    "yeh-petroff-force": ReferenceSpec(
        f"{_YP}/force_on_column.csv", "force", "t_s", "F_N", None, None,
        "Yeh & Petroff: streamwise force on the square column [N] vs t [s]",
    ),
    "yeh-petroff-velocity": ReferenceSpec(
        f"{_YP}/velocity_probe.csv", "velocity", "t_s", "u_m_per_s", None, None,
        "Yeh & Petroff: streamwise velocity at x = 0.814 m [m/s] vs t [s] "
        "(t = 0 ~ bore arrival)",
    ),
    # Lobovsky et al. (2014), H = 300 mm: T = t sqrt(g/H), p/(rho g H)
    "lobovsky-sensor2-p025": ReferenceSpec(
        f"{_LB}/pressure_H300_sensor2_percentiles.csv", "pressure", "T", "p025",
        LOBOVSKY_H_M / LOBOVSKY_A_M, LOBOVSKY_A_M,
        "Lobovsky et al. (2014) sensor 2 (z = 15 mm): 2.5 % percentile of the repeats, "
        "p/(rho g H) vs T = t sqrt(g/H)",
    ),
    "lobovsky-sensor2-median": ReferenceSpec(
        f"{_LB}/pressure_H300_sensor2_percentiles.csv", "pressure", "T", "p50",
        LOBOVSKY_H_M / LOBOVSKY_A_M, LOBOVSKY_A_M,
        "Lobovsky et al. (2014) sensor 2 (z = 15 mm): median of the repeats, "
        "p/(rho g H) vs T = t sqrt(g/H)",
    ),
    "lobovsky-sensor2-p975": ReferenceSpec(
        f"{_LB}/pressure_H300_sensor2_percentiles.csv", "pressure", "T", "p975",
        LOBOVSKY_H_M / LOBOVSKY_A_M, LOBOVSKY_A_M,
        "Lobovsky et al. (2014) sensor 2 (z = 15 mm): 97.5 % percentile of the repeats, "
        "p/(rho g H) vs T = t sqrt(g/H)",
    ),
    **{f"lobovsky-sensor{k}": ReferenceSpec(
        f"{_LB}/pressure_H300_sensors_1_3_4_digitised.csv", "pressure", "T", "p",
        LOBOVSKY_H_M / LOBOVSKY_A_M, LOBOVSKY_A_M,
        f"Lobovsky et al. (2014) sensor {k} (z = {z} mm): one digitised curve, "
        "p/(rho g H) vs T = t sqrt(g/H)", select=("sensor", k),
    ) for k, z in ((1, 3), (3, 30), (4, 80))},
    # Lobovsky et al. (2014) Table 2: per sensor, the statistics of the first-impact peak
    # over 100 repetitions, p/(rho g H) (x = the sensor's number 1-4)
    **{f"lobovsky-peaks-{stat}": ReferenceSpec(
        LOBOVSKY_PEAKS_FILE, "peak", "sensor", f"{stat}_rhogH",
        LOBOVSKY_H_M / LOBOVSKY_A_M, LOBOVSKY_A_M,
        f"Lobovsky et al. (2014) Table 2: {what} of the first-impact peak over 100 repetitions, "
        "p/(rho g H) (rho = 1000) vs sensor number 1-4",
    ) for stat, what in (("median", "median"), ("p025", "2.5 % percentile"),
                         ("p975", "97.5 % percentile"))},
    # Kleefsman et al. (2005), SPHERIC Test 2: t [s], p [Pa], heights [m]
    **{f"spheric-{name}": ReferenceSpec(
        _KL, "pressure", "t_s", name, SPHERIC_H_M / SPHERIC_A_M, SPHERIC_A_M,
        f"SPHERIC Test 2 (Kleefsman et al. 2005): pressure {name} on the box [Pa] vs t [s]",
    ) for name in ("P1", "P3", "P5", "P7")},
    **{f"spheric-{name}": ReferenceSpec(
        _KL, "level", "t_s", name, SPHERIC_H_M / SPHERIC_A_M, SPHERIC_A_M,
        f"SPHERIC Test 2 (Kleefsman et al. 2005): water height {name} [m] vs t [s] "
        "(the file's numbering: H2 at x_header = 0.992 m, H4 at x_header = 2.638 m, in the reservoir)",
    ) for name in ("H2", "H4")},
}

PRIMARY_FRONT_REFERENCE = "martin-moyce-table2"
FRONT_REFERENCES: tuple[str, ...] = (
    "martin-moyce-table2",
    "martin-moyce-fig3-long",
    "martin-moyce-lethe",
    "martin-moyce-koshizuka-oka",
)
HEIGHT_REFERENCE = "martin-moyce-table6-height"


def data_dir() -> Traversable:
    """The reference data folder: ``$SPHVAL_DATA`` if set, else the package's ``sphval/data``
    (a :class:`pathlib.Path` for an installed or editable package)."""
    override = os.environ.get(DATA_ENV_VAR)
    if override:
        return Path(override).expanduser().resolve()
    return resources.files(DATA_PACKAGE).joinpath(DATA_FOLDER)


def list_references() -> list[str]:
    """Names of all registered reference series, in registry order."""
    return list(REFERENCES)


def _spec(name: str) -> ReferenceSpec:
    try:
        return REFERENCES[name]
    except KeyError:
        known = ", ".join(REFERENCES)
        raise UnknownReferenceError(
            f"unknown reference {name!r}; known references: {known}"
        ) from None


def _split_csv(path: Traversable) -> tuple[list[str], str]:
    """Split a data file into its '#' comment lines (verbatim) and the CSV body."""
    header: list[str] = []
    body: list[str] = []
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("#"):
                header.append(line.rstrip("\r\n"))
            elif line.strip():
                body.append(line)
    return header, "".join(body)


def _source_from_header(header: list[str]) -> str:
    """Compose a citation string from the publication and 'Found in' header lines."""
    pubs: list[str] = []
    found: list[str] = []
    for line in header:
        text = line.lstrip("#").strip()
        low = text.lower()
        if low.startswith(("original publication", "publication", "experiment:")):
            pubs.append(text.split(":", 1)[1].strip())
        elif low.startswith("found in"):
            found.append(text.split(":", 1)[1].strip())
    parts = pubs[:]
    if found:
        parts.append("digitisation found in " + "; ".join(found))
    return " | ".join(parts)


def load_reference(name: str) -> ReferenceSeries:
    """Load the registered series ``name`` (see :func:`list_references`)."""
    spec = _spec(name)
    path = data_dir().joinpath(*spec.filename.split("/"))
    if not path.is_file():
        raise FileNotFoundError(f"reference data file for {name!r} not found: {path}")
    header, body = _split_csv(path)
    frame = pd.read_csv(io.StringIO(body))
    if spec.select is not None:
        col, value = spec.select
        if col not in frame.columns:
            raise ValueError(f"{path}: column {col!r} missing (have {list(frame.columns)})")
        frame = frame[frame[col] == value]
    for col in (spec.x_col, spec.y_col):
        if col not in frame.columns:
            raise ValueError(f"{path}: column {col!r} missing (have {list(frame.columns)})")
    x = frame[spec.x_col].to_numpy(dtype=float)
    y = frame[spec.y_col].to_numpy(dtype=float)
    return ReferenceSeries(
        name=name,
        quantity=spec.quantity,
        x=x,
        y=y,
        x_name=spec.x_col,
        y_name=spec.y_col,
        n2=spec.n2,
        a_m=spec.a_m,
        source=_source_from_header(header),
        header=header,
        path=path,
        description=spec.description,
    )


def citation(name: str) -> str:
    """Citation/provenance string of the registered series ``name``."""
    return load_reference(name).source


def check_conventions(series: ReferenceSeries, n2_run: float, tol: float = 0.05,
                      downstream_depth: float = 0.0) -> None:
    """Raise :class:`ReferenceMismatchError` unless the run's n^2 matches the series' n^2
    and the run is, like every column-collapse series, a dry bed.

    The test is on the relative difference |n2_run - n2_ref| / n2_ref <= ``tol``.  A series
    without an n^2 convention (not a column collapse) cannot be compared with a
    column-collapse run either, nor can a wet-bed run (``downstream_depth`` > 0: the
    front is a bore over still water, not a surge over a dry bed).
    """
    n2_run = float(n2_run)
    depth = float(downstream_depth or 0.0)
    if series.n2 is not None and (depth > 0 or not np.isfinite(depth)):
        raise ReferenceMismatchError(
            f"run has water downstream (downstream_depth = {depth:g} m) but reference "
            f"{series.name!r} is a dry-bed column collapse; not comparable")
    if series.n2 is None:
        raise ReferenceMismatchError(
            f"reference {series.name!r} ({series.quantity}) has no n^2 = H0/a convention; "
            "it cannot be compared with a column-collapse run"
        )
    if not np.isfinite(n2_run) or n2_run <= 0:
        raise ReferenceMismatchError(f"run aspect ratio n^2 = {n2_run!r} is not valid")
    rel = abs(n2_run - series.n2) / series.n2
    if rel > tol:
        raise ReferenceMismatchError(
            f"run has n^2 = H0/a = {n2_run:g} but reference {series.name!r} is for "
            f"n^2 = {series.n2:g} (relative difference {rel:.3g} > tol {tol:g}); "
            "the dimensionless curves are not comparable"
        )
