"""``testbed compare``: what changed between two runs, and whether it is a regression (the CI gate).

Episodes are matched by ``episode_id``. A regression is an overall avoidance-rate drop larger than
``max_avoidance_drop``, a false-warning-rate rise larger than ``max_false_warning_rise`` (both as fractions,
0.05 = 5 percentage points), an episode that ran in BASE and errors in NEW, or an NHTSA FCW verdict that turns
from pass to fail (unless ``allow_verdict_flips``). Unless a flag allows them, these are regressions too:

* ``allow_missing``: an episode of BASE that NEW lacks (and a suite of BASE that NEW did not run at all);
* ``allow_verdict_flips``: an episode whose expectations passed in BASE and fail in NEW;
* ``allow_changed_scenarios``: an episode whose scenario simulates something else in NEW (its simulation hash
  changed: the two results are not of the same test). A change of the expectations alone is reported, not
  gated; for a BASE written before the split (``scenario_hash`` only), a changed ``scenario_hash`` counts as a
  changed scenario, since it cannot tell the two apart.

A regression a flag allows is listed in :attr:`Comparison.allowed` instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from testbed.scoring import outcome_label, outcome_of

LEAD_CHANGE_S = 0.05  # warning-lead differences below this are not reported (one step at 20 Hz is 0.05 s)
IMPACT_CHANGE_MS = 0.1


@dataclass
class Comparison:
    """Result of comparing BASE with NEW.

    :param changes: per-episode changes (``episode_id``, ``kind``, ``base``, ``new``, ``worse``)
    :param rates: metric → (base, new) for the overall summary
    :param regressions: reasons the gate fails (empty = pass), each naming its episode, suite or rate
    :param allowed: (flag, reason) of the regressions that a flag let pass
    """

    changes: list[dict] = field(default_factory=list)
    rates: dict[str, tuple[Any, Any]] = field(default_factory=dict)
    regressions: list[str] = field(default_factory=list)
    allowed: list[tuple[str, str]] = field(default_factory=list)

    def gate(self, reason: str, allow: str | None = None, allowed: bool = False) -> None:
        """Record a regression, or, when the flag ``allow`` lets it pass, an allowed one."""
        if allowed:
            self.allowed.append((allow or "", reason))
        else:
            self.regressions.append(reason)


def _scenario_change(b: Mapping[str, Any], n: Mapping[str, Any]) -> tuple[str, Any, Any] | None:
    """How the scenario of an episode differs between BASE and NEW: (what, base hash, new hash), or None.

    ``what`` is ``simulation``, or ``scenario`` when one side predates the simulation hash and its
    ``scenario_hash`` (all of the scenario) changed.
    """
    if b.get("simulation_hash") and n.get("simulation_hash"):
        if b["simulation_hash"] != n["simulation_hash"]:
            return "simulation", b["simulation_hash"], n["simulation_hash"]
        return None
    if b.get("scenario_hash") != n.get("scenario_hash"):
        return "scenario", b.get("scenario_hash"), n.get("scenario_hash")
    return None


def compare_results(  # noqa: C901 - one gate per kind of regression, in the order they are reported
    base: Mapping[str, Any],
    new: Mapping[str, Any],
    max_avoidance_drop: float = 0.0,
    max_false_warning_rise: float = 0.0,
    *,
    allow_missing: bool = False,
    allow_verdict_flips: bool = False,
    allow_changed_scenarios: bool = False,
) -> Comparison:
    """Compare two results documents (see :func:`testbed.results.load_results`); the module docstring says
    what the gate fails on and what each ``allow_*`` flag lets pass."""
    cmp = Comparison()
    base_eps = {e["episode_id"]: e for e in base["episodes"]}
    new_eps = {e["episode_id"]: e for e in new["episodes"]}
    for episode_id in [*base_eps, *(k for k in new_eps if k not in base_eps)]:
        b, n = base_eps.get(episode_id), new_eps.get(episode_id)

        def change(kind: str, old: Any, now: Any, worse: bool, episode_id: str = episode_id) -> None:
            cmp.changes.append({"episode_id": episode_id, "kind": kind, "base": old, "new": now, "worse": worse})

        if b is not None and n is None:
            change("status", outcome_label(b), "missing", True)
            cmp.gate(f"{episode_id}: in BASE, missing from NEW", "--allow-missing", allow_missing)
            continue
        if b is not None and n is not None:
            scenario = _scenario_change(b, n)
            if scenario is not None:
                what, old_hash, new_hash = scenario
                change(f"{what} hash", old_hash, new_hash, True)
                cmp.gate(f"{episode_id}: the scenario changed ({what} hash {old_hash} → {new_hash}), so BASE and NEW "
                         "are not the same test", "--allow-changed-scenarios", allow_changed_scenarios)
            eb, en = b.get("expectations_hash"), n.get("expectations_hash")
            if eb and en and eb != en:
                change("expectations hash", eb, en, False)  # reported: the verdicts are judged by other expectations
        if b is None or n is None or b.get("status") != "ok" or n.get("status") != "ok":
            if outcome_label(b) != outcome_label(n):
                change("status", outcome_label(b), outcome_label(n), n is not None and n.get("status") != "ok")
            if b is not None and b.get("status") == "ok" and n is not None and n.get("status") != "ok":
                cmp.regressions.append(f"{episode_id}: errors in NEW ({n.get('error')})")
            continue
        if outcome_of(b) != outcome_of(n) or b["collision"] != n["collision"] or (
            b["collision"] and abs(b["impact_speed_ms"] - n["impact_speed_ms"]) >= IMPACT_CHANGE_MS
        ):
            worse = (n["impact_speed_ms"] or 0.0) > (b["impact_speed_ms"] or 0.0)
            change("outcome", outcome_label(b), outcome_label(n), worse)
        if b["passed"] != n["passed"]:
            change("verdict", "pass" if b["passed"] else "fail", "pass" if n["passed"] else "fail", not n["passed"])
            if b["passed"]:
                cmp.gate(f"{episode_id}: verdict pass → fail ({'; '.join(n.get('failures') or []) or 'no reason given'})",
                         "--allow-verdict-flips", allow_verdict_flips)
        if b["false_warning"] != n["false_warning"]:
            change("false warning", b["false_warning"], n["false_warning"], n["false_warning"])
        lb, ln = b["warning_lead_s"], n["warning_lead_s"]
        if (lb is None) != (ln is None) or (lb is not None and abs(lb - ln) >= LEAD_CHANGE_S):
            change("warning lead [s]", lb, ln, ln is None or (lb is not None and ln < lb))

    new_suites = {s["suite"] for s in new.get("suites") or []} | {e["suite"] for e in new["episodes"]}
    for s in base.get("suites") or []:
        if s["suite"] not in new_suites:
            cmp.gate(f"suite {s['suite']}: in BASE, not run in NEW ({s['episodes']} episodes missing)",
                     "--allow-missing", allow_missing)

    base_fcw = {(v["suite"], v["scenario_id"]): v for v in base["summary"]["nhtsa_fcw"]}
    for v in new["summary"]["nhtsa_fcw"]:
        b = base_fcw.get((v["suite"], v["scenario_id"]))
        if b is not None and b["passed"] != v["passed"]:
            name = f"{v['suite']}/{v['scenario_id']}"
            cmp.changes.append({"episode_id": name, "kind": "NHTSA FCW", "base": f"{b['met']}/{b['trials']}",
                                "new": f"{v['met']}/{v['trials']}", "worse": not v["passed"]})
            if not v["passed"]:
                cmp.gate(f"{name}: NHTSA FCW verdict pass → fail ({v['met']}/{v['trials']} trials, need {v['required']})",
                         "--allow-verdict-flips", allow_verdict_flips)

    bs, ns = base["summary"]["overall"], new["summary"]["overall"]
    for key in ("avoidance_rate", "false_warning_rate", "passed", "failed", "errors"):
        cmp.rates[key] = (bs[key], ns[key])
    cmp.rates["warning_lead_s.median"] = (bs["warning_lead_s"]["median"], ns["warning_lead_s"]["median"])
    cmp.rates["ncap_points.sum"] = (bs["ncap_points"]["sum"], ns["ncap_points"]["sum"])
    ab, an = bs["avoidance_rate"], ns["avoidance_rate"]
    if ab is not None and an is not None and ab - an > max_avoidance_drop + 1e-12:
        cmp.regressions.append(f"avoidance rate dropped {ab:.1%} → {an:.1%} (limit {max_avoidance_drop:.1%})")
    fb, fn = bs["false_warning_rate"], ns["false_warning_rate"]
    if fb is not None and fn is not None and fn - fb > max_false_warning_rise + 1e-12:
        cmp.regressions.append(f"false-warning rate rose {fb:.1%} → {fn:.1%} (limit {max_false_warning_rise:.1%})")
    return cmp
