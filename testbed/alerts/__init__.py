"""Alerts in the paper's three stages (risk assessment, human compatibility, legality verification)."""

from testbed.alerts.backends import BackendFailure, LLMBackend, TemplateBackend
from testbed.alerts.builder import AlertBuilder, make_backend, road_context
from testbed.alerts.legality import Recommendation, RoadContext, RuleBase
from testbed.alerts.risk import RiskAssessment, assess

__all__ = ["AlertBuilder", "BackendFailure", "LLMBackend", "Recommendation", "RiskAssessment", "RoadContext",
           "RuleBase", "TemplateBackend", "assess", "make_backend", "road_context"]
