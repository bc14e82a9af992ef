"""The Anticipation Testbed: runner, metrics, reports and the ``testbed`` command line.

``testbed.run_campaign(suites, testbed.RunConfig(...), out)`` does what ``testbed run`` does
(:mod:`testbed.campaign`).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_LAZY = {"run_campaign": "testbed.campaign", "RunConfig": "testbed.runner"}
"""Names exported on first use: importing them loads the model stack (torch), which `testbed --help` must not."""


def __getattr__(name: str) -> Any:
    """``testbed.run_campaign`` and ``testbed.RunConfig``, imported when first asked for."""
    if name not in _LAZY:
        raise AttributeError(f"module 'testbed' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name]), name)
