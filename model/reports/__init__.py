"""Accident and non-accident reports: types, derivation from ground truth, narratives, import and statistics."""

from model.reports.derive import (
    ActorEvent,
    accident_report,
    non_accident_report,
    predicted_report,
    report_from_trajectory,
)
from model.reports.schema import Party, Report, label

__all__ = ["ActorEvent", "Party", "Report", "accident_report", "label", "non_accident_report", "predicted_report",
           "report_from_trajectory"]
