"""A corpus of reports → the text classes of a text bank (``model.textbank.build_text_bank``)."""

from __future__ import annotations

from collections.abc import Iterable

from envs.errors import InputError
from model.reports.schema import Report


def text_classes(reports: Iterable[Report], *, per_type: bool = False,
                 include_predicted: bool = False) -> dict[str, list[str]]:
    """Narratives grouped by class: ``non_accident``, ``accident`` and, with ``per_type``, one
    ``accident:<collision_type>`` class per collision type present (in the form's order of first appearance).

    Exact duplicate narratives are kept once (the paper's review removes duplication); reports without a narrative
    are skipped. Predicted accidents (warnings, which may be false alarms) are left out unless
    ``include_predicted``, so a bank grows only from accidents that happened.

    :raises InputError: when a required class ends up empty
    """
    classes: dict[str, list[str]] = {"non_accident": [], "accident": []}
    seen: dict[str, set[str]] = {}
    for r in reports:
        text = r.narrative.strip()
        if not text or (r.predicted and not include_predicted):
            continue
        names: list[str] = [r.kind]
        if per_type and r.kind == "accident" and r.collision_type:
            names.append(f"accident:{r.collision_type}")
        for name in names:
            if text not in seen.setdefault(name, set()):
                seen[name].add(text)
                classes.setdefault(name, []).append(text)
    for name in ("non_accident", "accident"):
        if not classes[name]:
            raise InputError(f"the corpus has no {name.replace('_', '-')} narratives", field="corpus")
    return classes
