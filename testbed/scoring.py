"""Per-episode scores (intervention against its no-intervention baseline) and suite/family summaries.

Every number here is a plain function of the two runs' ground truth and the intervention's step log, so it can be
recomputed from ``episodes/<id>.csv.gz``. Anchors (see ``docs/results.md``):

* Euro NCAP 2026 CA-FC colour bands on the relative impact speed, by test speed, with its 2 km/h tolerance:
  green 1, yellow 0.75, orange 0.5, brown 0.25, red 0 points.
* NeuroNCAP: 5 if avoided, else ``4 * max(0, 1 - v_impact / v_baseline)``.
* FMVSS 127 false activation: peak intervention deceleration in a baseline-safe episode, limit 0.25 g.
* NHTSA NCAP FCW: the warning's TTC meets the criterion in at least ``required`` (5) of the scenario's trials (7).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.scenario import G_MS2
from envs.truth import StepTruth

FMVSS127_FALSE_ACTIVATION_G = 0.25
NCAP_TOLERANCE_KMH = 2.0
BOUNDED_METRICS = (
    "ttc_at_warning_s",
    "warning_lead_s",
    "impact_speed_ms",
    "min_ttc_s",
    "min_gap_m",
    "max_decel_ms2",
    "max_jerk_ms3",
    "false_activation_g",
    "impact_speed_reduction_ms",
    "ncap_points",
    "neuroncap_score",
    "first_warning_time_s",
    "brake_onset_time_s",
)


@dataclass
class StepLog:
    """One run of an episode, step by step: the ground truth and what the loop did with it.

    :param truths: ground truth per decision step, reset state first, last = terminal state
    :param probability: anticipator probability in force at each step (NaN in runs without an anticipator)
    :param warning: warning active at each step
    :param brake_demand_ms2: brake demand sent at each step [m/s²]
    :param alerts: observer alerts with the step they were raised at
    """

    truths: list[StepTruth] = field(default_factory=list)
    probability: list[float] = field(default_factory=list)
    warning: list[bool] = field(default_factory=list)
    brake_demand_ms2: list[float] = field(default_factory=list)
    alerts: list[dict] = field(default_factory=list)

    def append(self, truth: StepTruth, probability: float, warning: bool, brake_demand_ms2: float) -> None:
        self.truths.append(truth)
        self.probability.append(probability)
        self.warning.append(warning)
        self.brake_demand_ms2.append(brake_demand_ms2)

    @classmethod
    def passive(cls, truths: Iterable[StepTruth]) -> StepLog:
        """The log of a run without anticipator or intervention (the baseline)."""
        log = cls()
        for truth in truths:
            log.append(truth, math.nan, False, 0.0)
        return log

    @property
    def collision(self):
        """First contact of the run, or None."""
        return next((t.collision for t in self.truths if t.collision is not None), None)


def ncap_band(test_speed_ms: float, impact_speed_ms: float) -> tuple[str, float]:
    """Euro NCAP 2026 colour band and points for a relative impact speed [m/s] at a test (ego) speed [m/s].

    Test speeds are rounded to the protocol's 10 km/h grid; the 2 km/h impact-speed tolerance is applied.
    """
    v_test_kmh = round(test_speed_ms * 3.6 / 10.0) * 10
    v_impact_kmh = max(0.0, impact_speed_ms * 3.6 - NCAP_TOLERANCE_KMH)
    if v_impact_kmh == 0.0:
        return "green", 1.0
    if v_test_kmh <= 20:
        bands: tuple[tuple[float, str, float], ...] = ()
    elif v_test_kmh == 30:
        bands = ((10.0, "brown", 0.25),)
    elif v_test_kmh == 40:
        bands = ((10.0, "orange", 0.5), (20.0, "brown", 0.25))
    else:
        bands = ((10.0, "yellow", 0.75), (20.0, "orange", 0.5), (30.0, "brown", 0.25))
    for limit_kmh, colour, points in bands:
        if v_impact_kmh <= limit_kmh:
            return colour, points
    return "red", 0.0


def neuroncap_score(impact_speed_ms: float | None, baseline_impact_speed_ms: float) -> float:
    """NeuroNCAP score: 5 if avoided (``impact_speed_ms`` None), else ``4 * max(0, 1 - v_i / v_r)``."""
    if impact_speed_ms is None:
        return 5.0
    return 4.0 * max(0.0, 1.0 - impact_speed_ms / baseline_impact_speed_ms)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _first(flags: Sequence[bool]) -> int | None:
    return next((i for i, flag in enumerate(flags) if flag), None)


def _as_dict(obj: Any) -> dict:
    if obj is None:
        return {}
    if hasattr(obj, "model_dump"):
        return obj.model_dump(exclude_none=True)
    return dict(obj)


def score_episode(baseline: StepLog, intervention: StepLog, fps: float, expect: Mapping | Any = None) -> dict:
    """Score one episode; returns the metric fields of its ``results.json`` entry (see ``docs/results.md``).

    :param fps: decision rate [Hz] (for the jerk)
    :param expect: the scenario's ``expect`` block (dict or pydantic model)
    """
    base_hit, hit = baseline.collision, intervention.collision
    truths = intervention.truths
    pre = [t for t in truths if t.collision is None] or truths[:1]  # kinematics up to first contact
    i_warn = _first(intervention.warning)
    i_brake = _first([d > 0.0 for d in intervention.brake_demand_ms2])
    test_speed_ms = baseline.truths[0].ego.speed_ms
    accel = np.array([t.ego.accel_ms2 for t in pre])
    warned = i_warn is not None

    result: dict[str, Any] = {
        "collision": hit is not None,
        "collision_time_s": hit.time_s if hit else None,
        "impact_speed_ms": hit.impact_speed_ms if hit else None,
        "baseline": {
            "collision": base_hit is not None,
            "collision_time_s": base_hit.time_s if base_hit else None,
            "impact_speed_ms": base_hit.impact_speed_ms if base_hit else None,
        },
        "test_speed_ms": test_speed_ms,
        "first_warning_time_s": truths[i_warn].time_s if warned else None,
        "ttc_at_warning_s": _finite(truths[i_warn].ttc_s) if warned else None,
        "warning_lead_s": (base_hit.time_s - truths[i_warn].time_s) if (warned and base_hit) else None,
        "brake_onset_time_s": truths[i_brake].time_s if i_brake is not None else None,
        "min_ttc_s": _finite(min(t.ttc_s for t in truths)),
        "min_gap_m": _finite(min(t.gap_m for t in truths)),
        "max_decel_ms2": float(max(0.0, -accel.min())),
        "max_jerk_ms3": float(np.abs(np.diff(accel)).max() * fps) if len(accel) > 1 else 0.0,
        "false_warning": warned and base_hit is None,
        "false_activation_g": (max(t.brake_decel_ms2 for t in truths) / G_MS2) if base_hit is None else None,
        "impact_speed_reduction_ms": None,
        "ncap_band": None,
        "ncap_points": None,
        "neuroncap_score": None,
    }
    if base_hit is not None:
        v_impact = hit.impact_speed_ms if hit else 0.0
        result["impact_speed_reduction_ms"] = base_hit.impact_speed_ms - v_impact
        result["ncap_band"], result["ncap_points"] = ncap_band(test_speed_ms, v_impact)
        result["neuroncap_score"] = neuroncap_score(hit.impact_speed_ms if hit else None, base_hit.impact_speed_ms)
    result["failures"] = check_expect(result, warned, expect)
    result["passed"] = not result["failures"]
    return result


def check_expect(result: Mapping[str, Any], warned: bool, expect: Mapping | Any) -> list[str]:
    """Failure reasons of one scored episode against the scenario's ``expect`` block (empty = passed)."""
    expect = _as_dict(expect)
    failures: list[str] = []
    if "baseline" in expect:
        got = "collision" if result["baseline"]["collision"] else "safe"
        if got != expect["baseline"]:
            failures.append(f"baseline: expected {expect['baseline']}, got {got} (the scenario does not test what it claims)")
    for key, got in (("collision", result["collision"]), ("warning", warned)):
        if key in expect and bool(expect[key]) != got:
            failures.append(f"{key}: expected {str(bool(expect[key])).lower()}, got {str(got).lower()}")
    for key in BOUNDED_METRICS:
        bound = _as_dict(expect.get(key))
        if not bound:
            continue
        value = result[key]
        lo, hi = bound.get("min"), bound.get("max")
        want = " and ".join(s for s in (f">= {lo:g}" if lo is not None else "", f"<= {hi:g}" if hi is not None else "") if s)
        if value is None:
            failures.append(f"{key}: no value, expected {want}")
        elif (lo is not None and value < lo) or (hi is not None and value > hi):
            failures.append(f"{key}: {value:.3f}, expected {want}")
    return failures


def _stats(values: Sequence[float]) -> dict[str, float | int | None]:
    if not values:
        return {"n": 0, "mean": None, "median": None, "p10": None}
    arr = np.asarray(values, dtype=float)
    return {"n": len(arr), "mean": float(arr.mean()), "median": float(np.median(arr)), "p10": float(np.percentile(arr, 10))}


def _rate(num: int, den: int) -> float | None:
    return num / den if den else None


def nhtsa_fcw(episodes: Sequence[Mapping[str, Any]], expects: Mapping[tuple[str, str], Any]) -> list[dict]:
    """NHTSA FCW verdict per scenario that declares ``expect.nhtsa_fcw: {ttc_s, required}``.

    A trial meets the criterion when its warning's TTC is at least ``ttc_s``; the scenario passes when at least
    ``required`` of its trials do (NHTSA: 5 of 7). Episodes that errored count as trials that did not meet it.

    :param expects: ``(suite, scenario id)`` → the scenario's ``expect`` block
    """
    verdicts = []
    for (suite, scenario_id), expect in expects.items():
        fcw = _as_dict(_as_dict(expect).get("nhtsa_fcw"))
        if not fcw:
            continue
        trials = [e for e in episodes if e["suite"] == suite and e["scenario_id"] == scenario_id]
        ttc_s, required = float(fcw["ttc_s"]), int(fcw.get("required", 5))
        met = sum(1 for e in trials if e.get("ttc_at_warning_s") is not None and e["ttc_at_warning_s"] >= ttc_s)
        family = trials[0]["family"] if trials else None
        verdicts.append({"suite": suite, "scenario_id": scenario_id, "family": family, "ttc_s": ttc_s,
                         "required": required, "trials": len(trials), "met": met, "passed": met >= required})
    return verdicts


def summarize_group(episodes: Sequence[Mapping[str, Any]], fcw: Sequence[Mapping[str, Any]] = ()) -> dict:
    """Counts and rates over a group of episode results (errors are counted, not scored)."""
    ok = [e for e in episodes if e.get("status") == "ok"]
    base_hit = [e for e in ok if e["baseline"]["collision"]]
    base_safe = [e for e in ok if not e["baseline"]["collision"]]
    avoided = [e for e in base_hit if not e["collision"]]
    false_warnings = [e for e in base_safe if e["false_warning"]]
    false_act = [e for e in base_safe if e["false_activation_g"] >= FMVSS127_FALSE_ACTIVATION_G]
    ncap = [e["ncap_points"] for e in base_hit]
    return {
        "episodes": len(episodes),
        "passed": sum(1 for e in ok if e["passed"]),
        "failed": sum(1 for e in ok if not e["passed"]),
        "errors": len(episodes) - len(ok),
        "baseline_collisions": len(base_hit),
        "collisions": sum(1 for e in ok if e["collision"]),
        "avoided": len(avoided),
        "avoidance_rate": _rate(len(avoided), len(base_hit)),
        "baseline_safe": len(base_safe),
        "false_warnings": len(false_warnings),
        "false_warning_rate": _rate(len(false_warnings), len(base_safe)),
        "false_activations": len(false_act),
        "warning_lead_s": _stats([e["warning_lead_s"] for e in base_hit if e["warning_lead_s"] is not None]),
        "impact_speed_reduction_ms": _stats([e["impact_speed_reduction_ms"] for e in base_hit]),
        "ncap_points": {"sum": float(sum(ncap)), "max": float(len(ncap)), "mean": float(np.mean(ncap)) if ncap else None},
        "neuroncap_score": _stats([e["neuroncap_score"] for e in base_hit])["mean"],
        "nhtsa_fcw": {"scenarios": len(fcw), "passed": sum(1 for v in fcw if v["passed"])},
    }


def summarize(episodes: Sequence[Mapping[str, Any]], expects: Mapping[tuple[str, str], Any]) -> dict:
    """The ``summary`` object of ``results.json``: overall, per suite, and per family within each suite."""
    fcw = nhtsa_fcw(episodes, expects)
    suites: dict[str, dict] = {}
    for suite in dict.fromkeys(e["suite"] for e in episodes):
        in_suite = [e for e in episodes if e["suite"] == suite]
        families = {
            family: summarize_group([e for e in in_suite if e["family"] == family],
                                    [v for v in fcw if v["suite"] == suite and v["family"] == family])
            for family in dict.fromkeys(e["family"] for e in in_suite)
        }
        suites[suite] = {**summarize_group(in_suite, [v for v in fcw if v["suite"] == suite]), "families": families}
    overall = summarize_group(episodes, fcw)
    overall["all_passed"] = overall["failed"] == 0 and overall["errors"] == 0 and all(v["passed"] for v in fcw)
    return {"overall": overall, "suites": suites, "nhtsa_fcw": fcw}

