"""The harness side of the report layouts that need an experiment's declaration.

The report stage sits below the harness and does not read experiment files: this module
turns an experiment's runs into the plain records the paper's layout takes
(:class:`sphval.report.paper.DeclaredRun`), and names each run's role in the figures.
"""

from __future__ import annotations

from pathlib import Path

from .cache import SOLVER_SCHEMA
from .experiments import RunSpec, load_experiment

__all__ = ["paper_report", "scheme_of"]


def scheme_of(spec: RunSpec) -> str:
    """The named scheme of a declared run: its swept ``scheme`` value, else its group's
    (the ``paper-scheme...`` groups set ``scheme = "paper"`` in their base)."""
    swept = spec.params.get("scheme")
    if swept:
        return str(swept)
    return "paper" if spec.group.startswith("paper-scheme") else "default"


def paper_report(results, out, experiment: str = "paper", allow_missing: bool = False) -> Path:
    """Build the paper's gallery ``OUT/paper/`` for ``experiment`` (a shipped name or a TOML
    path with the paper's groups): :func:`sphval.report.paper.build_paper_report`."""
    from ..report.paper import DeclaredRun, build_paper_report

    exp = load_experiment(experiment)
    declared = [DeclaredRun(key=r.key, label=r.label, group=r.group, case=r.cfg.case,
                            scheme=scheme_of(r), kernel=r.cfg.kernel) for r in exp.runs]
    target = exp.name if exp.path is None or exp.name == str(experiment) else str(experiment)
    return build_paper_report(declared, exp.name, target, results, out, SOLVER_SCHEMA,
                              allow_missing=allow_missing)
