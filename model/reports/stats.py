"""Distribution of damage severity by contributing factor, in the layout of the paper's Table 1.

For every factor (damage area, weather, roadway surface, road conditions, lighting, movement, type of
collision, other factors) and every value seen, the count and row percentage of each severity and the row
total. Only accident reports with a severity count; multi-valued fields (one movement per party, several road
conditions or other factors) count once per value, as in the paper's table, whose movement rows sum to more
than its number of reports.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, get_args

from model.reports.schema import (
    SEVERITIES,
    CollisionType,
    DamageArea,
    Lighting,
    Movement,
    OtherFactor,
    Report,
    RoadwayCondition,
    RoadwaySurface,
    Weather,
    label,
)

# (title, vocabulary, values of a report) in the paper's row order.
FACTORS: tuple[tuple[str, Any, Callable[[Report], list[str]]], ...] = (
    ("Damage Area", DamageArea, lambda r: [r.av.damage_area] if r.av and r.av.damage_area else []),
    ("Weather", Weather, lambda r: [r.weather] if r.weather else []),
    ("Roadway", RoadwaySurface, lambda r: [r.roadway_surface] if r.roadway_surface else []),
    ("Road Conditions", RoadwayCondition, lambda r: list(r.roadway_conditions)),
    ("Lighting", Lighting, lambda r: [r.lighting] if r.lighting else []),
    ("Movement", Movement, lambda r: [p.movement for p in r.parties if p.movement]),
    ("Type of collision", CollisionType, lambda r: [r.collision_type] if r.collision_type else []),
    ("Other Factors", OtherFactor, lambda r: list(r.other_factors)),
)


@dataclass
class SeverityTable:
    """Counts per (factor, value, severity).

    :attr rows: ``{factor: {value: {severity: count}}}`` in vocabulary order, values never seen left out
    :attr n_reports: accident reports with a severity (the ones counted)
    :attr n_skipped: reports not counted (non-accident, or no severity)
    """

    rows: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    n_reports: int = 0
    n_skipped: int = 0

    def to_dict(self) -> dict:
        """JSON-ready form: per factor a list of rows ``{value, label, counts, percent, total}``."""
        out: dict = {"n_reports": self.n_reports, "n_skipped": self.n_skipped, "factors": {}}
        for factor, values in self.rows.items():
            out["factors"][factor] = [
                {"value": v, "label": label(v), "counts": c, "total": sum(c.values()),
                 "percent": {s: round(100.0 * n / sum(c.values()), 2) for s, n in c.items()}}
                for v, c in values.items()
            ]
        return out


def severity_table(reports: Iterable[Report]) -> SeverityTable:
    """Count the severity of every accident report by each factor value it carries."""
    table = SeverityTable()
    counted: list[Report] = []
    for r in reports:
        if r.kind == "accident" and r.severity is not None:
            counted.append(r)
        else:
            table.n_skipped += 1
    table.n_reports = len(counted)
    for title, vocabulary, values_of in FACTORS:
        counts: dict[str, dict[str, int]] = {}
        for r in counted:
            for value in values_of(r):
                row = counts.setdefault(value, {s: 0 for s in SEVERITIES})
                row[r.severity] += 1  # type: ignore[index]  # counted reports have a severity
        table.rows[title] = {v: counts[v] for v in get_args(vocabulary) if v in counts}
    return table
