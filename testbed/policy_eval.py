"""Closed-loop evaluation of braking policies, learned or hand-written: the numbers ``testbed train-policy``
records per snapshot and ``bench/learned_braking.py`` compares.

:func:`policy_metrics` reads them from a results document (``results.json`` of ``testbed run``):
avoidance, mean impact-speed reduction, Euro NCAP points, false activations (>= 0.25 g in a baseline-safe
episode, FMVSS 127), and the braking: the mean over braking episodes of each one's peak deceleration, and the
peak over all. :func:`evaluate_policy` runs suites through the runner (:func:`testbed.runner.run_suites`) and
returns them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

BRAKING_MS2 = 0.5
"""An episode counts as braking when its peak deceleration exceeds this [m/s²]."""


def policy_metrics(doc: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison metrics of one run's results document."""
    overall = doc["summary"]["overall"]
    ok = [e for e in doc["episodes"] if e.get("status") == "ok"]
    peaks = [float(e["max_decel_ms2"]) for e in ok if float(e["max_decel_ms2"]) > BRAKING_MS2]
    return {
        "episodes": overall["episodes"],
        "errors": overall["errors"],
        "baseline_collisions": overall["baseline_collisions"],
        "avoided": overall["avoided"],
        "avoidance_rate": overall["avoidance_rate"],
        "impact_speed_reduction_ms": overall["impact_speed_reduction_ms"]["mean"],
        "ncap_points": overall["ncap_points"]["sum"],
        "ncap_max": overall["ncap_points"]["max"],
        "baseline_safe": overall["baseline_safe"],
        "false_activations": overall["false_activations"],
        "false_warnings": overall["false_warnings"],
        "mean_peak_decel_ms2": sum(peaks) / len(peaks) if peaks else 0.0,
        "peak_decel_ms2": max(peaks, default=0.0),
    }


def evaluate_policy(suites: Sequence[str | Path], policy: str, anticipator: str, out: Path, *, workers: int = 1,
                    cache_dir: Path | None = None) -> dict[str, Any]:
    """Run ``suites`` closed-loop with ``policy`` and ``anticipator`` (results under ``out``); its
    :func:`policy_metrics`."""
    from envs.suite import load_suites
    from testbed.runner import RunConfig, run_suites

    doc = run_suites(load_suites([str(s) for s in suites]),
                     RunConfig(policy=policy, anticipator=anticipator, cache_dir=cache_dir), Path(out), workers=workers)
    return policy_metrics(doc)
