"""Choosing a checkpoint's operating point in the closed loop, on a validation campaign of its own.

Open-loop AP does not say when a warning comes early enough to brake, nor how many look-alikes it fires on. So the
operating point a checkpoint ships with — threshold, k-of-n debounce, latch — is chosen where it will be used:
closed-loop, with ``warning-aeb``, on the validation suites (``scenarios/val/``: parameters disjoint from the
demo, training and test suites; selection never reads those). It maximises crashes avoided subject to at most
``max_false_warnings`` warnings on the campaign's baseline-safe episodes.

Two stages keep that affordable:

1. **Stream.** One run with the ``none`` policy per read-out (the paper's P(accident), and any look-ahead head
   "contact within h s" the grid names) records its probability at every step of every episode. Until the first
   warning an intervention run is the baseline step for step, so each grid point's first-warning time follows
   exactly from the stream: its false warnings exactly, its warning lead before each baseline contact exactly.
2. **Closed loop.** The ``finalists`` feasible warning rules (read-out, threshold, k-of-n) with the longest mean lead
   (an unwarned crash counts 0, a lead is counted up to ``lead_cap_s``) are run with ``warning-aeb``, each at every
   latch time of the grid: a latch acts only after the first warning, so stage 1 cannot tell latch times apart and
   ranking them there would spend finalists on one rule twice. Only the baseline's crashes run again: a false
   warning is the first warning of a baseline-safe episode, which stage 1 already has exactly, so the safe episodes
   (most of a campaign that holds enough of them to measure a rate) cost one stream each and nothing more. The most
   crashes avoided wins, then fewer false warnings, then the longer mean lead, then the earlier finalist (stage-1
   rank; a shorter latch first).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from envs.suite import load_suites
from model.anticipator import OperatingPoint
from policies.warning import WarningLogic
from testbed.results import file_stem, read_episode_csv
from testbed.runner import RunConfig, RunPlan, plan_run, run_plan, run_suites


@dataclass(frozen=True)
class SelectionGrid:
    """The operating points to try and the rule that picks one.

    :param readouts: which of the checkpoint's probabilities the warnings may read
        (:data:`model.dual_branch.READOUTS`)
    :param thresholds: probability thresholds
    :param debounce: (k, n) pairs: k warning frames among the last n
    :param hold_s: latch times [s]
    :param max_false_warnings: most warnings allowed on the campaign's baseline-safe episodes
    :param finalists: warning rules (read-out, threshold, k, n) run closed-loop, each at every ``hold_s``
    :param lead_cap_s: a warning lead counts at most this much in the ranking of stage 1 [s]
    """

    thresholds: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98)
    debounce: tuple[tuple[int, int], ...] = ((1, 1), (2, 3), (3, 5))
    hold_s: tuple[float, ...] = (0.0, 1.0)
    max_false_warnings: int = 1
    finalists: int = 3
    lead_cap_s: float = 3.0
    readouts: tuple[str, ...] = ("accident",)

    def points(self) -> list[OperatingPoint]:
        return [OperatingPoint(t, k, n, h) for t, (k, n), h in
                itertools.product(sorted(self.thresholds, reverse=True), self.debounce, self.hold_s)]


@dataclass
class Stream:
    """One episode's ``none``-policy run: times [s], probabilities, and the baseline's contact time (None = safe)."""

    episode_id: str
    family: str
    time_s: list[float]
    probability: list[float]
    contact_s: float | None


def first_warning_s(stream: Stream, point: OperatingPoint) -> float | None:
    """When the warning logic at ``point`` first raises a warning on the stream (None = never)."""
    logic = WarningLogic(point.threshold, point.k, point.n, point.hold_s)
    for t, p in zip(stream.time_s, stream.probability):
        if stream.contact_s is not None and t > stream.contact_s:
            break
        if logic.update(t, p):
            return t
    return None


def stream_score(streams: Sequence[Stream], point: OperatingPoint, lead_cap_s: float) -> dict:
    """Stage 1 numbers of a point: false warnings, mean lead over crashes (capped, unwarned = 0), warned crashes."""
    false_warnings, leads, warned = 0, [], 0
    for s in streams:
        onset = first_warning_s(s, point)
        if s.contact_s is None:
            false_warnings += onset is not None
        else:
            lead = 0.0 if onset is None else max(0.0, s.contact_s - onset)
            warned += onset is not None
            leads.append(min(lead, lead_cap_s))
    return {"false_warnings": false_warnings, "mean_lead_s": sum(leads) / len(leads) if leads else 0.0,
            "warned_crashes": warned, "crashes": len(leads)}


def read_streams(results: dict, out: Path) -> list[Stream]:
    """The per-step probabilities of a ``none``-policy run's episodes (from their step CSVs)."""
    streams = []
    for ep in results["episodes"]:
        if ep.get("error"):
            raise RuntimeError(f"validation episode {ep['episode_id']} failed: {ep['error']}")
        rows = read_episode_csv(out / "episodes" / f"{file_stem(ep['episode_id'])}.csv.gz")
        base = [r for r in rows if r["run"] == "baseline"]
        hit = next((float(r["time_s"]) for r in base if r["collided"] in ("1", "True", "true")), None)
        inter = [r for r in rows if r["run"] == "intervention"]
        streams.append(Stream(ep["episode_id"], ep.get("family", ""), [float(r["time_s"]) for r in inter],
                              [float(r["probability"]) for r in inter], hit))
    return streams


def policy_spec(point: OperatingPoint, policy: str = "warning-aeb") -> str:
    """``policy`` with the point's warning keys."""
    return f"{policy}:threshold={point.threshold:g},k={point.k},n={point.n},hold_s={point.hold_s:g}"


@dataclass
class Selection:
    """The chosen point and read-out, and the evidence: every grid point's stage-1 numbers, the finalists'
    closed-loop ones."""

    point: OperatingPoint
    readout: str = "accident"
    grid: list[dict] = field(default_factory=list)
    finalists: list[dict] = field(default_factory=list)
    suites: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"operating_point": asdict(self.point), "readout": self.readout, "grid": self.grid, "finalists": self.finalists,
                "suites": self.suites, "rule": "max avoided s.t. false warnings <= max_false_warnings on the "
                                               "validation campaign; then fewer false warnings, longer lead"}


def select_operating_point(checkpoint: str | Path, suite_paths: Sequence[str], out: Path,
                           grid: SelectionGrid = SelectionGrid(), workers: int = 1, console=None) -> Selection:
    """Run the two stages (module docstring) for ``checkpoint`` on the suites; work files go under ``out``."""
    suites = load_suites(list(suite_paths))
    cache = Path(out) / "baselines"  # every run of the campaign shares its baselines
    rows = []
    crash_ids: set[str] = set()  # the baseline's crashes (the same in every read-out's stream)
    safe = 0
    for readout in grid.readouts:
        stream_out = Path(out) / ("stream" if readout == "accident" else f"stream-{readout}")
        results = run_suites(suites, RunConfig(policy="none", anticipator=anticipator_spec(checkpoint, readout),
                                               cache_dir=cache), stream_out, workers=workers)
        streams = read_streams(results, stream_out)
        crash_ids = {s.episode_id for s in streams if s.contact_s is not None}
        safe = len(streams) - len(crash_ids)
        for point in grid.points():
            rows.append({"readout": readout, **asdict(point), **stream_score(streams, point, grid.lead_cap_s)})
    feasible = [r for r in rows if r["false_warnings"] <= grid.max_false_warnings]
    if not feasible:  # nothing quiet enough: the quietest points go to the closed loop
        least = min(r["false_warnings"] for r in rows)
        feasible = [r for r in rows if r["false_warnings"] == least]
    ranked = finalist_rows(feasible, grid)
    finalists = []
    for i, row in enumerate(ranked):
        point = OperatingPoint(row["threshold"], row["k"], row["n"], row["hold_s"])
        spec = anticipator_spec(checkpoint, row["readout"])
        plan = plan_run(suites, RunConfig(policy=policy_spec(point), anticipator=spec, cache_dir=cache))
        crashes = RunPlan(plan.suites, plan.config, [j for j in plan.jobs if j.episode_id in crash_ids])
        s = run_plan(crashes, Path(out) / f"final{i}", workers=workers)["summary"]["overall"]
        finalists.append({"readout": row["readout"], **asdict(point), "avoided": s["avoided"],
                          "baseline_collisions": s["baseline_collisions"],
                          "false_warnings": row["false_warnings"], "baseline_safe": safe,
                          "warning_lead_mean_s": (s.get("warning_lead_s") or {}).get("mean"),
                          "stream_mean_lead_s": row["mean_lead_s"]})
        if console is not None:
            console.print(f"  finalist {spec} {policy_spec(point)}: avoided {s['avoided']}/{s['baseline_collisions']}, "
                          f"false warnings {row['false_warnings']}/{safe}")
    best = max(finalists, key=lambda f: (f["avoided"], -f["false_warnings"], _num(f["warning_lead_mean_s"]),
                                         -finalists.index(f)))
    return Selection(OperatingPoint(best["threshold"], best["k"], best["n"], best["hold_s"]), best["readout"], rows,
                     finalists, [str(p) for p in suite_paths])


def finalist_rows(feasible: Sequence[dict], grid: SelectionGrid) -> list[dict]:
    """The stage-1 rows that go to the closed loop: the ``grid.finalists`` distinct warning rules (read-out,
    threshold, k, n) of the longest mean lead (fewer false warnings, then the grid order, breaking ties), each with
    all its latch times in grid order. Stage 1 scores a rule the same at every latch time."""
    ranked = sorted(feasible, key=lambda r: (-r["mean_lead_s"], r["false_warnings"]))
    rules: list[tuple] = []
    for row in ranked:
        rule = (row["readout"], row["threshold"], row["k"], row["n"])
        if rule not in rules:
            rules.append(rule)
    chosen = rules[: grid.finalists]
    return [row for rule in chosen for row in feasible if (row["readout"], row["threshold"], row["k"], row["n"]) == rule]


def anticipator_spec(checkpoint: str | Path, readout: str = "accident") -> str:
    """``model:<checkpoint>`` reading ``readout``, always spelled out: left out, a checkpoint would read its stored
    read-out, which after a selection need not be P(accident)."""
    return f"model:{checkpoint},readout={readout}"


def _num(value: float | None) -> float:
    return -math.inf if value is None else float(value)
