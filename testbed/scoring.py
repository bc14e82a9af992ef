"""Per-episode scores (intervention against its no-intervention baseline) and suite/family summaries.

Every number here is a plain function of the two runs' ground truth and the intervention's step log, so it can be
recomputed from ``episodes/<id>.csv.gz``. Anchors (see ``docs/results.md``):

* Euro NCAP 2026 Crash Avoidance colour bands, as the official rating code (Euro-NCAP/euroncap_rating_2026)
  computes a test point's measured colour: one KPI per test class (:data:`FAMILY_NCAP_KPI`), green 1, yellow
  0.75, orange 0.5, brown 0.25, red 0 points. The 2 km/h tolerance only decides whether an OEM's *predicted*
  colour is accepted; we have no predictions, so it plays no part.
* NeuroNCAP: 5 if avoided, else ``4 * max(0, 1 - v_impact / v_baseline)``.
* FMVSS 127 false activation: peak deceleration the intervention added to the driver's own braking in a
  baseline-safe episode; it fails at 0.25 g or more.
* NHTSA NCAP FCW: the warning's TTC meets the criterion in at least ``required`` (5) of the scenario's trials (7);
  these scenarios earn no Euro NCAP points.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypedDict

import numpy as np

from envs.scenario import G_MS2, NcapKpi
from envs.truth import StepTruth

FMVSS127_FALSE_ACTIVATION_G = 0.25
"""FMVSS 127 false-activation limit [g]: a peak at or above it fails."""

FAMILY_NCAP_KPI: dict[str, NcapKpi | None] = {
    "ccrs": "v_rel_impact", "ccrm": "v_rel_impact", "ccrb": "v_rel_impact", "ccrb2026": "v_rel_impact",
    "cut-in": "v_rel_impact", "cut-out": "v_rel_impact", "merge": "v_rel_impact", "false-alarm": "v_rel_impact",
    "crossing": "v_impact",
    "nhtsa-fcw": None,
    # Euro NCAP's VRU and motorcycle classes (scenarios/vru.yaml): mitigation or avoidance
    "cpna": "v_rel_impact", "cpfa": "v_rel_impact", "cpnco": "v_rel_impact", "cpla": "v_rel_impact",
    "cbna": "v_rel_impact", "cbnao": "v_rel_impact", "cbfa": "v_rel_impact", "cbla": "v_rel_impact",
    "cmrs": "v_rel_impact", "cmrb": "v_rel_impact",
}
"""Euro NCAP 2026 KPI per scenario family (the official code's KPI per test class; ``expect.ncap.kpi`` overrides):

* ``v_rel_impact`` (mitigation or avoidance: CCRs/m/b, CMR*, CPNA...) for the rear-end families and for cut-in,
  cut-out and merge, whose conflict is a rear-end one; also for ``false-alarm`` and any family not listed (a
  false-alarm look-alike whose baseline collides is scored like a rear-end test);
* ``v_impact`` (avoidance only: CCFtap, CCCscp, CPTA...: green only at 0, else red) for ``crossing``, which holds
  the straight-crossing and turn-across scenarios;
* ``v_rel_impact`` too for the VRU classes crossing or along the road and the motorcycle rear classes
  (CPNA, CPFA, CPNCO, CPLA, CBNA, CBNAO, CBFA, CBLA, CMRs, CMRb: ``scenarios/vru.yaml``); the relative impact
  speed is the norm of the velocity difference, so a pedestrian's walking speed counts;
* ``fcw_ttc`` (warning: the CPLA/CBLA FCW rows, 50-80 km/h) is stated by those scenarios,
  ``expect.ncap: {kpi: fcw_ttc}``, their family staying ``cpla``/``cbla``; ``v_reduction`` (mitigation only:
  CCFhos/hol) has no family of ours; a scenario opts in with ``expect.ncap: {kpi: ...}``;
* None: NHTSA FCW scenarios keep their own criterion (:func:`nhtsa_fcw`) and earn no Euro NCAP points, as does
  any scenario that declares ``expect.nhtsa_fcw`` without ``expect.ncap``.
"""

NCAP_GRID_KMH = (10, 20, 30, 40, 50)
"""Test-speed rows of the v_rel_impact band table [km/h]; the 50 km/h row holds every speed from 50 km/h up."""

_NCAP_V_REL_IMPACT_BANDS: dict[int, tuple[tuple[float, str, float], ...]] = {
    10: ((math.inf, "red", 0.0),),
    20: ((math.inf, "red", 0.0),),
    30: ((10.0, "brown", 0.25), (math.inf, "red", 0.0)),
    40: ((10.0, "orange", 0.5), (20.0, "brown", 0.25), (math.inf, "red", 0.0)),
    50: ((10.0, "yellow", 0.75), (20.0, "orange", 0.5), (30.0, "brown", 0.25), (math.inf, "red", 0.0)),
}
"""Per row: (upper edge [km/h], colour, points) above the green point v = 0; an edge belongs to the band above."""

_NCAP_V_REDUCTION_BANDS: tuple[tuple[float, str, float], ...] = (
    (10.0, "red", 0.0), (20.0, "orange", 0.5), (30.0, "green", 1.0), (math.inf, "red", 0.0))
"""(upper edge [km/h], colour, points) of the speed reduction, an edge belonging to the band below, as coded in
the official rating code (it scores a reduction above 30 km/h red)."""

_EDGE_EPS_KMH = 1e-9
"""A value this close to a band edge [km/h] counts as on it, so an edge survives the km/h → m/s → km/h round trip
(30 km/h comes back as 30.000000000000004, 9.99 as 9.989999999999998)."""

NCAP_FCW_TTC_S = 1.7
"""Euro NCAP 2026 warning band: a TTC at the warning of at least this [s] is green, below it red."""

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
EXCLUSIVE_MAX_METRICS = frozenset({"false_activation_g"})
"""Metrics whose ``expect`` maximum is exclusive: reaching it fails."""

Outcome = Literal["avoided", "mitigated", "collided", "induced", "safe"]
OUTCOMES: tuple[Outcome, ...] = ("avoided", "mitigated", "collided", "induced", "safe")
"""The outcome vocabulary, the same in ``results.json``, the report, ``testbed compare`` and the archive:

* ``avoided`` — the baseline collided, the intervention run did not;
* ``mitigated`` — both collided, the intervention run at a lower impact speed;
* ``collided`` — both collided, the intervention run no slower than the baseline;
* ``induced`` — the baseline was safe, the intervention run collided;
* ``safe`` — neither collided.

A warning in a baseline-safe episode is not an outcome but a flag beside it (``false_warning``).
"""


class BaselineScores(TypedDict, total=False):
    """The ``baseline`` object of an episode entry (``duration_s`` added by the runner)."""

    collision: bool
    collision_time_s: float | None
    impact_speed_ms: float | None
    duration_s: float


class EpisodeScores(TypedDict, total=False):
    """The metric fields of an episode entry of ``results.json`` (see ``docs/results.md``)."""

    outcome: Outcome | None
    collision: bool
    collision_time_s: float | None
    impact_speed_ms: float | None
    baseline: BaselineScores
    test_speed_ms: float
    first_warning_time_s: float | None
    ttc_at_warning_s: float | None
    warning_lead_s: float | None
    brake_onset_time_s: float | None
    min_ttc_s: float | None
    min_gap_m: float | None
    max_decel_ms2: float
    max_jerk_ms3: float
    false_warning: bool
    false_activation_g: float | None
    impact_speed_reduction_ms: float | None
    ncap_kpi: NcapKpi | None
    ncap_row_kmh: int | None
    ncap_band: str | None
    ncap_points: float | None
    neuroncap_score: float | None
    failures: list[str]
    passed: bool


class EpisodeResult(EpisodeScores, total=False):
    """One entry of ``results.json``'s ``episodes``: identity, status, scores, alerts (``docs/results.md``)."""

    episode_id: str
    suite: str
    scenario_id: str
    family: str
    trial: int
    seed: int
    params: dict[str, Any]
    scenario_hash: str
    simulation_hash: str
    expectations_hash: str
    files_sha256: dict[str, str]
    compute: dict[str, Any]
    status: Literal["ok", "error"]
    error: str | None
    traceback: str
    duration_s: float
    alerts: list[dict[str, Any]]
    video: str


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


def ncap_row_kmh(test_speed_ms: float) -> int:
    """The row of the v_rel_impact band table that scores a test speed [m/s]: the grid row at or below it.

    The rule does not depend on parity (45 km/h is scored on the 40 row, 55 on the 50 row, 35 on the 30 row) and
    errs on the strict side: a lower row's bands are never more lenient than a higher one's. Below 10 km/h the
    10 row; from 50 km/h up the 50 row (the official code's rule).
    """
    v_kmh = test_speed_ms * 3.6
    row = 10 * math.floor((v_kmh + _EDGE_EPS_KMH) / 10.0)
    return min(max(row, NCAP_GRID_KMH[0]), NCAP_GRID_KMH[-1])


def ncap_band(test_speed_ms: float, impact_speed_ms: float, kpi: NcapKpi = "v_rel_impact", *,
              ttc_at_warning_s: float | None = None) -> tuple[str, float]:
    """Euro NCAP 2026 measured colour band and points of one test, as the official rating code computes them.

    :param test_speed_ms: the test (ego) speed [m/s]; selects the row of the ``v_rel_impact`` table
        (:func:`ncap_row_kmh`)
    :param impact_speed_ms: ``v_rel_impact``, ``v_impact``: the relative impact speed [m/s], 0 when avoided;
        ``v_reduction``: the ego's speed at impact [m/s] (0 when it stopped), the KPI being the speed reduction
        ``test_speed_ms - impact_speed_ms``; not read for ``fcw_ttc``
    :param kpi: ``v_rel_impact`` (mitigation or avoidance): green only at v = 0; at 10 and 20 km/h any impact is
        red; 30: brown 0 < v < 10 km/h; 40: orange 0 < v < 10, brown 10 <= v < 20; from 50: yellow 0 < v < 10,
        orange 10 <= v < 20, brown 20 <= v < 30; red above (an edge belongs to the band above, so 10.0 km/h is
        orange at 60 km/h). ``v_impact`` (avoidance only): green at 0, else red. ``v_reduction`` (mitigation
        only): red <= 10 km/h, orange <= 20, green <= 30, red above. ``fcw_ttc`` (warning): green when
        ``ttc_at_warning_s >= 1.7`` s, red below or without a warning.
    :param ttc_at_warning_s: ``fcw_ttc`` only: TTC at the warning [s], None when nothing warned
    """
    if kpi == "fcw_ttc":
        return ("green", 1.0) if ttc_at_warning_s is not None and ttc_at_warning_s >= NCAP_FCW_TTC_S else ("red", 0.0)
    if kpi == "v_reduction":
        reduction_kmh = (test_speed_ms - impact_speed_ms) * 3.6
        return next((c, p) for edge, c, p in _NCAP_V_REDUCTION_BANDS if reduction_kmh <= edge + _EDGE_EPS_KMH)
    if kpi not in ("v_rel_impact", "v_impact"):
        raise ValueError(f"unknown Euro NCAP KPI {kpi!r} (expected v_rel_impact, v_impact, v_reduction or fcw_ttc)")
    if impact_speed_ms <= 0.0:
        return "green", 1.0
    v_kmh = impact_speed_ms * 3.6
    bands = _NCAP_V_REL_IMPACT_BANDS[ncap_row_kmh(test_speed_ms)] if kpi == "v_rel_impact" else ((math.inf, "red", 0.0),)
    return next((c, p) for edge, c, p in bands if v_kmh < edge - _EDGE_EPS_KMH)


def ncap_kpi(family: str | None, expect: Mapping | Any = None) -> NcapKpi | None:
    """The Euro NCAP KPI that scores a scenario: ``expect.ncap.kpi`` if stated, else None for a scenario that
    declares ``expect.nhtsa_fcw``, else its family's (:data:`FAMILY_NCAP_KPI`, ``v_rel_impact`` if not listed)."""
    expect = _as_dict(expect)
    stated = _as_dict(expect.get("ncap")).get("kpi")
    if stated is not None:
        return stated
    if expect.get("nhtsa_fcw") is not None:
        return None
    return FAMILY_NCAP_KPI.get(family or "", "v_rel_impact")


def classify_outcome(baseline_impact_speed_ms: float | None, impact_speed_ms: float | None) -> Outcome:
    """The :data:`OUTCOMES` word of an episode from its two runs' impact speeds [m/s] (None: no contact)."""
    if baseline_impact_speed_ms is not None:
        if impact_speed_ms is None:
            return "avoided"
        return "mitigated" if impact_speed_ms < baseline_impact_speed_ms else "collided"
    return "safe" if impact_speed_ms is None else "induced"


def outcome_of(entry: Mapping[str, Any]) -> Outcome | None:
    """An episode entry's outcome: its ``outcome`` field (schema 2), else derived from its collisions (schema 1
    files, written before the field existed); None for an errored episode."""
    if entry.get("status", "ok") != "ok":
        return None
    if entry.get("outcome") is not None:
        return entry["outcome"]
    base = entry["baseline"]
    return classify_outcome(base.get("impact_speed_ms") or 0.0 if base["collision"] else None,
                            entry.get("impact_speed_ms") or 0.0 if entry["collision"] else None)


def outcome_label(entry: Mapping[str, Any] | None) -> str:
    """An episode's outcome for people: ``missing`` (no entry), ``error``, or the outcome with the impact speed of
    a collision, e.g. ``mitigated 3.2 m/s``."""
    if entry is None:
        return "missing"
    outcome = outcome_of(entry)
    if outcome is None:
        return "error"
    return f"{outcome} {entry['impact_speed_ms']:.1f} m/s" if entry["collision"] else outcome


def neuroncap_score(impact_speed_ms: float | None, baseline_impact_speed_ms: float) -> float:
    """NeuroNCAP score: 5 if avoided (``impact_speed_ms`` None), else ``4 * max(0, 1 - v_i / v_r)``.

    A contact against a baseline contact at ``v_r = 0`` (touching) scores 0: it reduced nothing, the formula's
    value for any ``v_i >= v_r``.
    """
    if impact_speed_ms is None:
        return 5.0
    if baseline_impact_speed_ms <= 0.0:
        return 0.0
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


def false_activation_g(truths: Sequence[StepTruth]) -> float:
    """Peak deceleration the intervention added to the driver's own braking, in g: the maximum over the steps of
    ``max(0, brake_decel_ms2 - driver_decel_ms2) / g`` (a brake that only matches a braking driver adds nothing)."""
    return max((max(0.0, t.brake_decel_ms2 - t.driver_decel_ms2) for t in truths), default=0.0) / G_MS2


def score_episode(baseline: StepLog, intervention: StepLog, fps: float, expect: Mapping | Any = None, *,
                  family: str | None = None, ncap_test_speed_ms: float | None = None) -> EpisodeScores:
    """Score one episode; returns the metric fields of its ``results.json`` entry (see ``docs/results.md``).

    :param fps: decision rate [Hz] (for the jerk)
    :param expect: the scenario's ``expect`` block (dict or pydantic model)
    :param family: the scenario family; with ``expect`` it picks the Euro NCAP KPI (:func:`ncap_kpi`)
    :param ncap_test_speed_ms: the speed whose row of the Euro NCAP table scores the episode [m/s]: for a
        perturbation variant its nominal scenario's (the runner passes it); None = the ego's speed at reset
    """
    base_hit, hit = baseline.collision, intervention.collision
    truths = intervention.truths
    pre = [t for t in truths if t.collision is None] or truths[:1]  # kinematics up to first contact
    i_warn = _first(intervention.warning)
    i_brake = _first([d > 0.0 for d in intervention.brake_demand_ms2])
    test_speed_ms = baseline.truths[0].ego.speed_ms
    accel = np.array([t.ego.accel_ms2 for t in pre])
    warned = i_warn is not None
    kpi = ncap_kpi(family, expect)

    result: EpisodeScores = {
        "outcome": classify_outcome(base_hit.impact_speed_ms if base_hit else None,
                                    hit.impact_speed_ms if hit else None),
        "collision": hit is not None,
        "collision_time_s": hit.time_s if hit else None,
        "impact_speed_ms": hit.impact_speed_ms if hit else None,
        "baseline": {
            "collision": base_hit is not None,
            "collision_time_s": base_hit.time_s if base_hit else None,
            "impact_speed_ms": base_hit.impact_speed_ms if base_hit else None,
        },
        "test_speed_ms": test_speed_ms,
        "first_warning_time_s": truths[i_warn].time_s if i_warn is not None else None,
        "ttc_at_warning_s": _finite(truths[i_warn].ttc_s) if i_warn is not None else None,
        "warning_lead_s": (base_hit.time_s - truths[i_warn].time_s) if (i_warn is not None and base_hit) else None,
        "brake_onset_time_s": truths[i_brake].time_s if i_brake is not None else None,
        "min_ttc_s": _finite(min(t.ttc_s for t in truths)),
        "min_gap_m": _finite(min(t.gap_m for t in truths)),
        "max_decel_ms2": float(max(0.0, -accel.min())),
        "max_jerk_ms3": float(np.abs(np.diff(accel)).max() * fps) if len(accel) > 1 else 0.0,
        "false_warning": warned and base_hit is None,
        "false_activation_g": false_activation_g(truths) if base_hit is None else None,
        "impact_speed_reduction_ms": None,
        "ncap_kpi": kpi,
        "ncap_row_kmh": None,
        "ncap_band": None,
        "ncap_points": None,
        "neuroncap_score": None,
    }
    if base_hit is not None:
        v_impact = hit.impact_speed_ms if hit else 0.0
        result["impact_speed_reduction_ms"] = base_hit.impact_speed_ms - v_impact
        result["neuroncap_score"] = neuroncap_score(hit.impact_speed_ms if hit else None, base_hit.impact_speed_ms)
        if kpi is not None:
            speed_ms, measured = test_speed_ms, v_impact
            if kpi == "v_rel_impact":
                speed_ms = test_speed_ms if ncap_test_speed_ms is None else ncap_test_speed_ms
                result["ncap_row_kmh"] = ncap_row_kmh(speed_ms)
            elif kpi == "v_reduction":
                measured = hit.ego_speed_ms if hit else 0.0
            result["ncap_band"], result["ncap_points"] = ncap_band(speed_ms, measured, kpi,
                                                                   ttc_at_warning_s=result["ttc_at_warning_s"])
    result["failures"] = check_expect(result, warned, expect)
    result["passed"] = not result["failures"]
    return result


def check_expect(result: Mapping[str, Any], warned: bool, expect: Mapping | Any) -> list[str]:
    """Failure reasons of one scored episode against the scenario's ``expect`` block (empty = passed).

    A bound is ``min <= value <= max``, except for the metrics in :data:`EXCLUSIVE_MAX_METRICS`, whose ``max`` is a
    limit the value must stay below (``false_activation_g: {max: 0.25}`` fails at 0.25 g, as FMVSS 127 and the
    summary's ``false_activations`` count do).
    """
    expect = _as_dict(expect)
    failures: list[str] = []
    if "baseline" in expect:
        base = "collision" if result["baseline"]["collision"] else "safe"
        if base != expect["baseline"]:
            failures.append(f"baseline: expected {expect['baseline']}, got {base} (the scenario does not test what it claims)")
    for key, got in (("collision", result["collision"]), ("warning", warned)):
        if key in expect and bool(expect[key]) != got:
            failures.append(f"{key}: expected {str(bool(expect[key])).lower()}, got {str(got).lower()}")
    for key in BOUNDED_METRICS:
        bound = _as_dict(expect.get(key))
        if not bound:
            continue
        value = result[key]
        lo, hi = bound.get("min"), bound.get("max")
        below = key in EXCLUSIVE_MAX_METRICS
        want = " and ".join(s for s in (f">= {lo:g}" if lo is not None else "",
                                        f"{'<' if below else '<='} {hi:g}" if hi is not None else "") if s)
        if value is None:
            failures.append(f"{key}: no value, expected {want}")
        elif (lo is not None and value < lo) or (hi is not None and (value >= hi if below else value > hi)):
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
    avoided = [e for e in base_hit if outcome_of(e) == "avoided"]
    false_warnings = [e for e in base_safe if e["false_warning"]]
    false_act = [e for e in base_safe if e["false_activation_g"] >= FMVSS127_FALSE_ACTIVATION_G]
    ncap = [e["ncap_points"] for e in base_hit if e.get("ncap_points") is not None]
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

