"""Scoring a scorecard from the cache (never runs anything): each cell's value,
uncertainty, order and verdict, each row's runs, the long CSV, the comparison with another
scorecard's CSV (``--against``, checked before any run: :func:`load_against`) and the CI
gate (:func:`check_row`)."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from ...io import rundir
from ...io.atomic import write_text_atomic
from ...solver.config import ConfigError
from ..cache import COMPLETED, FAILED, ResultStore
from .declarations import FAILED_V, MISSING, NA, NEAR, OUTSIDE, VERDICTS, WITHIN, Scorecard, Target
from .metrics import lookup

CSV_COLUMNS = ("variant", "target", "metric", "resolution", "value", "uncertainty", "verdict",
               "source", "order", "threshold", "status", "reason", "run_key")
SCORED = (WITHIN, NEAR, OUTSIDE)  # the verdicts of a cell that has a value
MAX_AGAINST_BYTES = 64 * 2**20  # a scorecard's CSV: ~300 bytes a line, a few thousand lines


@dataclass
class CellResult:
    variant: str
    target: str
    values: list  # (dx, value or None, key, status) coarse to fine
    value: float | None = None
    uncertainty: float | None = None
    order: float | None = None
    verdict: str = MISSING
    reason: str | None = None

    @property
    def key(self) -> str | None:
        return self.values[-1][2] if self.values else None


@dataclass
class RowResult:
    variant: str
    cpu_s: float = 0.0
    n_runs: int = 0
    n_completed: int = 0
    n_failed: int = 0
    n_pending: int = 0
    reasons: list = field(default_factory=list)

    @property
    def state(self) -> str:
        if self.n_failed:
            return "failed"
        return "ran" if not self.n_pending else "incomplete"


def observed_order(dxs, values) -> float | None:
    """Observed order of convergence from three resolutions (Roache 1998):
    p = ln(|f1 - f2| / |f2 - f3|) / ln(r), r = sqrt(dx1 / dx3) the mean refinement ratio."""
    e1, e2 = abs(values[0] - values[1]), abs(values[1] - values[2])
    if e1 == 0 or e2 == 0:
        return None
    return math.log(e1 / e2) / math.log(math.sqrt(dxs[0] / dxs[2]))


def verdict(value: float, uncertainty: float | None, target: Target, near_factor: float) -> str:
    u = uncertainty or 0.0
    if target.better == "higher":
        if value >= target.threshold:
            return WITHIN
        return NEAR if (value >= target.threshold / near_factor or value + u >= target.threshold) \
            else OUTSIDE
    s = abs(value)
    if s <= target.threshold:
        return WITHIN
    return NEAR if (s <= near_factor * target.threshold or s - u <= target.threshold) else OUTSIDE


def cell_value(store: ResultStore, key: str, target: Target) -> tuple[float | None, str | None]:
    """A target's value from one stored run: the metric (relative to its reference, if
    declared), or None with the reason."""
    d = store.run_dir(key)
    metrics = rundir.load_json(d / rundir.METRICS) or {}
    value = lookup(metrics, target.metric, d)
    if value is None:
        return None, f"no {target.metric} in metrics.json"
    rel = target.relative_to
    if rel is None:
        return value, None
    ref = float(rel) if not isinstance(rel, str) else lookup(metrics, rel, d)
    if ref is None or ref == 0:
        return None, f"no {rel} in metrics.json"
    return value / ref - 1.0, None


def evaluate(sc: Scorecard, results) -> tuple[list[CellResult], list[RowResult]]:
    """Every cell and row of the scorecard from the cache (never runs anything)."""
    store = ResultStore(results)
    status: dict[str, str] = {}
    infos: dict[str, dict] = {}

    def st(key):
        if key not in status:
            status[key] = store.status(key)
            infos[key] = store.run_info(key) if status[key] in (COMPLETED, FAILED) else {}
        return status[key]

    cells: list[CellResult] = []
    for v in sc.variants:
        for t in sc.targets:
            cr = sc.cells[(v.name, t.name)]
            res = CellResult(v.name, t.name, [])
            cells.append(res)
            if cr.na_reason is not None:
                res.verdict, res.reason = NA, cr.na_reason
                continue
            why = []
            for dx, r in zip(t.resolutions, cr.runs):
                s = st(r.key)
                value, reason = (cell_value(store, r.key, t) if s == COMPLETED else (None, None))
                if s == FAILED:
                    reason = infos[r.key].get("reason") or "failed"
                elif s != COMPLETED:
                    reason = f"run {s}"
                res.values.append((dx, value, r.key, s))
                if reason:
                    why.append(f"dx={dx:g}: {reason}")
            states = [x[3] for x in res.values]
            if FAILED in states:
                res.verdict, res.reason = FAILED_V, "; ".join(why)
                continue
            vals = [x[1] for x in res.values]
            if any(x is None for x in vals):
                res.verdict, res.reason = MISSING, "; ".join(why)
                continue
            res.value = vals[-1]
            res.uncertainty = abs(vals[-1] - vals[-2])
            if len(vals) == 3:
                res.order = observed_order(t.resolutions, vals)
            res.verdict = verdict(res.value, res.uncertainty, t, sc.near_factor)
    rows = []
    for v in sc.variants:
        row = RowResult(v.name)
        for key in sc.row_keys(v.name):
            s = st(key)
            row.n_runs += 1
            if s == COMPLETED:
                row.n_completed += 1
            elif s == FAILED:
                row.n_failed += 1
                reason = infos[key].get("reason") or "failed"
                if reason not in row.reasons:
                    row.reasons.append(reason)
            else:
                row.n_pending += 1
            meta = rundir.load_json(store.run_dir(key) / rundir.META) or {} \
                if s in (COMPLETED, FAILED) else {}
            cpu = meta.get("cpu_time_s")
            if isinstance(cpu, (int, float)) and math.isfinite(cpu):
                row.cpu_s += float(cpu)
        rows.append(row)
    return cells, rows


# ----------------------------------------------------------------------------- CSV
def _num(v) -> str:
    return "" if v is None else format(v, ".9g")


def csv_text(sc: Scorecard, cells: list[CellResult]) -> str:
    """The long format: one line per (variant, target, resolution); the cell's uncertainty,
    order and verdict on its finest line."""
    targets = {t.name: t for t in sc.targets}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for c in cells:
        t = targets[c.target]
        common = dict(variant=c.variant, target=c.target, metric=t.metric, source=t.source,
                      threshold=_num(t.threshold))
        if not c.values:  # n/a
            w.writerow([{**common, "verdict": c.verdict, "reason": c.reason}.get(k, "")
                        for k in CSV_COLUMNS])
            continue
        for i, (dx, value, key, status) in enumerate(c.values):
            last = i == len(c.values) - 1
            row = {**common, "resolution": _num(dx), "value": _num(value), "status": status,
                   "run_key": key}
            if last:
                row.update(uncertainty=_num(c.uncertainty), order=_num(c.order),
                           verdict=c.verdict, reason=c.reason or "")
            w.writerow([row.get(k, "") for k in CSV_COLUMNS])
    return buf.getvalue()


def read_cells_csv(path) -> dict[tuple[str, str], dict]:
    """(variant, target) -> the cell (its finest line, or its n/a line) of a scorecard.csv
    (as written; :func:`load_against` is the checked reader)."""
    out: dict[tuple[str, str], dict] = {}
    with open(path, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            if row.get("verdict"):
                out[(row["variant"], row["target"])] = row
    return out


def _float(text) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def find_other_csv(other, name: str) -> Path:
    """The scorecard.csv of ``--against``: a CSV file, a results folder (its
    scorecards/NAME.csv) or a report folder (its scorecard.csv)."""
    p = Path(other)
    for candidate in (p, p / "scorecards" / f"{name}.csv", p / "scorecard.csv",
                      p / name / "scorecard.csv"):
        if candidate.is_file():
            return candidate
    raise ConfigError(f"--against {str(other)!r}: no scorecard {name!r} there (looked for "
                      f"scorecards/{name}.csv and scorecard.csv); run `sphval scorecard` with "
                      "--results there first")


def _csv_rows(shown: str, path: Path) -> list[list[str]]:
    try:
        size = path.stat().st_size
        if size > MAX_AGAINST_BYTES:
            raise ConfigError(f"{shown}: {path} is {size / 2**20:.0f} MiB, larger than any "
                              "scorecard's CSV; not a scorecard's results")
        text = path.read_text(encoding="utf-8")
        return list(csv.reader(io.StringIO(text, newline="")))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        why = getattr(exc, "strerror", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{shown}: cannot read {path} as a scorecard's CSV ({why})") from None


def load_against(other, sc: Scorecard) -> tuple[Path, dict[tuple[str, str], dict]]:
    """The cells of ``--against`` (:func:`find_other_csv`), checked before any run: the file
    must be a scorecard's CSV (the header of :data:`CSV_COLUMNS`, every line with its fields,
    known verdicts, finite numbers, one cell per row and target) of the same declared targets
    as ``sc`` (the same names, each with the same metric, threshold and resolutions; the rows
    may differ). ConfigError (one line) otherwise."""
    path = find_other_csv(other, sc.name)
    shown = f"--against {str(other)!r}"
    rows = _csv_rows(shown, path)
    if not rows or tuple(rows[0]) != CSV_COLUMNS:
        raise ConfigError(f"{shown}: {path} is not a scorecard's CSV (its first line is not "
                          f"{','.join(CSV_COLUMNS)})")
    cells: dict[tuple[str, str], dict] = {}
    seen: dict[str, dict[str, set]] = {}
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(CSV_COLUMNS):
            raise ConfigError(f"{shown}: {path} line {n} has {len(row)} fields, not "
                              f"{len(CSV_COLUMNS)}; not a scorecard's CSV")
        d = dict(zip(CSV_COLUMNS, row))
        if not d["variant"] or not d["target"]:
            raise ConfigError(f"{shown}: {path} line {n} names no variant or no target")
        if d["verdict"] and d["verdict"] not in VERDICTS:
            raise ConfigError(f"{shown}: {path} line {n}: verdict {d['verdict']!r} is not one of "
                              + ", ".join(VERDICTS))
        for k in ("resolution", "value", "uncertainty", "order", "threshold"):
            if d[k] and _float(d[k]) is None:
                raise ConfigError(f"{shown}: {path} line {n}: {k}={d[k]!r} is not a finite number")
        s = seen.setdefault(d["target"], {"metric": set(), "threshold": set(), "dx": set()})
        s["metric"].add(d["metric"])
        s["threshold"].add(_float(d["threshold"]))
        if d["resolution"]:
            s["dx"].add(_float(d["resolution"]))
        if d["verdict"]:
            if (d["variant"], d["target"]) in cells:
                raise ConfigError(f"{shown}: {path} line {n}: a second cell for row "
                                  f"{d['variant']!r} and target {d['target']!r}")
            cells[(d["variant"], d["target"])] = d
    if not cells:
        raise ConfigError(f"{shown}: {path} holds no cells")
    declared = {t.name: t for t in sc.targets}
    if set(seen) != set(declared):
        raise ConfigError(f"{shown}: {path} scores other targets ({', '.join(sorted(seen))}) "
                          f"than {sc.name} ({', '.join(sorted(declared))}); compare a "
                          "scorecard with its own earlier results")
    for name, s in seen.items():
        t = declared[name]
        here = {"metric": {t.metric}, "threshold": {_float(_num(t.threshold))},
                "dx": {_float(_num(r)) for r in t.resolutions}}
        for what in ("metric", "threshold"):
            if s[what] != here[what]:
                raise ConfigError(f"{shown}: target {name!r} there has {what} "
                                  f"{', '.join(map(str, sorted(s[what], key=str)))}, here "
                                  f"{', '.join(map(str, here[what]))}; not the same declared "
                                  "targets")
        if not s["dx"] <= here["dx"]:
            raise ConfigError(f"{shown}: target {name!r} there was run at dx = "
                              f"{', '.join(f'{x:g}' for x in sorted(s['dx']))}, here at "
                              f"{', '.join(f'{x:g}' for x in t.resolutions)}; not the same "
                              "declared targets")
    return path, cells


def compare_cells(cells: list[CellResult], other: dict) -> dict[tuple[str, str], dict]:
    """Cell by cell against another scorecard (:func:`load_against`): the other value, the
    change, and ``moved`` when the change exceeds this cell's uncertainty (the other's,
    when this one has none) or the verdict changed."""
    out = {}
    for c in cells:
        o = other.get((c.variant, c.target))
        if o is None:
            out[(c.variant, c.target)] = {"other": None, "delta": None, "moved": False,
                                          "other_verdict": None}
            continue
        ov, ou = _float(o.get("value")), _float(o.get("uncertainty"))
        delta = None if (c.value is None or ov is None) else c.value - ov
        u = c.uncertainty if c.uncertainty is not None else ou
        moved = (o.get("verdict") != c.verdict) or (
            delta is not None and abs(delta) > (u if u is not None else 0.0))
        out[(c.variant, c.target)] = {"other": ov, "delta": delta, "moved": bool(moved),
                                      "other_verdict": o.get("verdict")}
    return out


def check_row(sc: Scorecard, cells: list[CellResult]) -> tuple[bool, list[str]]:
    """The CI gate: the [check] variant's cells, none with a verdict in fail_on, and at
    least one scored (within, near or outside): a row that scored nothing fails."""
    mine = [c for c in cells if c.variant == sc.check["variant"]]
    bad = [f"{c.target}: {c.verdict}" + (f" ({c.reason})" if c.reason else
                                         f" ({c.value:.3g})" if c.value is not None else "")
           for c in mine if c.verdict in sc.check["fail_on"]]
    if not any(c.verdict in SCORED for c in mine):
        bad.append(f"no cell of row {sc.check['variant']!r} was scored (verdicts: "
                   + ", ".join(sorted({c.verdict for c in mine})) + ")")
    return not bad, bad


def write_csv(path, text: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)
    return path
