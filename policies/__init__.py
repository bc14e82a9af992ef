"""Warning and braking policies, driver models and SB3 drivers.

``make_policy("warning-aeb:k=2,n=3")`` builds a :class:`Policy`; :mod:`policies.params` declares the names and keys.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Decision", "POLICIES", "Policy", "make_policy"]

_LAZY = {"Decision": "policies.base", "Policy": "policies.base", "POLICIES": "policies.registry",
         "make_policy": "policies.registry"}
"""Names loaded on first use, so that :mod:`policies.params` (the CLI's help text) loads alone."""


def __getattr__(name: str) -> Any:
    """The public names of :mod:`policies.base` and :mod:`policies.registry`, imported when first asked for."""
    if name not in _LAZY:
        raise AttributeError(f"module 'policies' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)
