"""What a study came to, as the report shows it: its trials, and the Latin-hypercube comparison.

Plain records read back from the study's database (``engine.records``), so the report draws the
same tables and figures whichever run of a continued study wrote them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rhex_mj.studies.optimize.outcome import Outcome
from rhex_mj.studies.optimize.spec import StudySpec


@dataclass
class TrialRecord:
    """One trial as the report shows it (from the study's database)."""

    number: int
    state: str  # COMPLETE, FAIL, RUNNING, WAITING
    params: dict[str, Any]
    values: list[float] | None
    feasible: bool
    constraints: list[float]
    reasons: list[str]
    missions: dict[str, dict]
    interrupted: bool = False
    pareto: bool = False
    wall_s: float | None = None
    shown: dict[str, Any] = field(default_factory=dict)  # "FIELD [mission]" -> value ([report] show)


@dataclass
class Comparison:
    """The Latin-hypercube sweep of the same budget, judged like the trials."""

    points: list[dict]  # overrides of each design
    outcomes: list[Outcome]
    hypervolume: dict[str, float] = field(default_factory=dict)  # "optuna"/"lhs" -> normalised
    low: list[float] = field(default_factory=list)  # the normalisation (minimised objectives)
    high: list[float] = field(default_factory=list)
    reference: list[float] = field(default_factory=list)  # the reference point, minimised units


@dataclass
class StudyResult:
    spec: StudySpec
    out: Path
    storage: str
    sampler: str
    records: list[TrialRecord]
    ran: int  # trials finished by this invocation
    wall_s: float
    seed: int
    workers: int
    comparison: Comparison | None = None

    @property
    def counted(self) -> list[TrialRecord]:
        return [r for r in self.records if r.state in ("COMPLETE", "FAIL") and not r.interrupted]

    @property
    def pareto(self) -> list[TrialRecord]:
        """The trials on the front (a design NSGA-II asked for twice is there twice)."""
        return [r for r in self.records if r.pareto]

    @property
    def pareto_designs(self) -> int:
        """How many different designs the front holds."""
        return len({repr(sorted(r.params.items())) for r in self.pareto})
