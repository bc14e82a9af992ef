"""Warning and braking policies, driver models and SB3 drivers.

``make_policy("warning-aeb:k=2,n=3")`` builds a :class:`Policy`; :mod:`policies.params` declares the names and keys.
Learned braking policies: ``gymnasium.make("testbed/BrakingDecision-v0", suites=[...], anticipator=...)`` (after
``import policies``) is their training environment (:mod:`policies.decision_env`), :mod:`policies.training` trains them and
``make_policy("sb3:policy.zip")`` runs one (:mod:`policies.learned`).
"""

from __future__ import annotations

import importlib
from typing import Any

from envs import register_env

DECISION_ENV_ID = "testbed/BrakingDecision-v0"
"""The braking decision of a learned policy (:class:`policies.decision_env.BrakingDecisionEnv`)."""


register_env(DECISION_ENV_ID, "policies.decision_env:BrakingDecisionEnv")  # gymnasium is imported on first use

__all__ = ["Decision", "POLICIES", "Policy", "make_policy"]

_LAZY = {"Decision": "policies.base", "Policy": "policies.base", "POLICIES": "policies.registry",
         "make_policy": "policies.registry"}
"""Names loaded on first use, so that :mod:`policies.params` (the CLI's help text) loads alone."""


def __getattr__(name: str) -> Any:
    """The public names of :mod:`policies.base` and :mod:`policies.registry`, imported when first asked for."""
    if name not in _LAZY:
        raise AttributeError(f"module 'policies' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)
