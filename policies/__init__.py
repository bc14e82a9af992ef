"""Warning and braking policies, driver models and SB3 drivers.

``make_policy("warning-aeb:k=2,n=3")`` builds a :class:`Policy`; :mod:`policies.params` declares the names and keys.
Learned braking policies: ``gymnasium.make("policies.decision_env:testbed/BrakingDecision-v0", suites=[...],
anticipator=...)`` is their training environment (:mod:`policies.decision_env`), :mod:`policies.training` trains them and
``make_policy("sb3:policy.zip")`` runs one (:mod:`policies.learned`).
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType
from typing import Any

DECISION_ENV_ID = "testbed/BrakingDecision-v0"
"""The braking decision of a learned policy (:class:`policies.decision_env.BrakingDecisionEnv`)."""


def register(gymnasium: ModuleType) -> None:
    """Register ``testbed/BrakingDecision-v0`` with the ``gymnasium`` module (idempotent). It happens on importing
    :mod:`policies` when gymnasium is already loaded, and always on importing :mod:`policies.decision_env`, so
    ``gymnasium.make("policies.decision_env:testbed/BrakingDecision-v0", ...)`` works from anywhere; this package
    does not import gymnasium itself (the command line's start-up stays light)."""
    if DECISION_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=DECISION_ENV_ID, entry_point="policies.decision_env:BrakingDecisionEnv")


if "gymnasium" in sys.modules:
    register(sys.modules["gymnasium"])

__all__ = ["Decision", "POLICIES", "Policy", "make_policy"]

_LAZY = {"Decision": "policies.base", "Policy": "policies.base", "POLICIES": "policies.registry",
         "make_policy": "policies.registry"}
"""Names loaded on first use, so that :mod:`policies.params` (the CLI's help text) loads alone."""


def __getattr__(name: str) -> Any:
    """The public names of :mod:`policies.base` and :mod:`policies.registry`, imported when first asked for."""
    if name not in _LAZY:
        raise AttributeError(f"module 'policies' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)
