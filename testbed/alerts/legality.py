"""Stage 3 of an alert: legality verification of its recommendations against a rule base kept as data.

The rule base (``rules.yaml`` next to this module, or ``--alert-rules FILE``) lists rules; each governs some
recommendation actions and names one of the predicates in :data:`CHECKS` with its parameters. A violating
recommendation is replaced (and the replacement checked again) or dropped, and every check is recorded.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal, get_args

import yaml

from envs.errors import InputError

Action = Literal[
    "brake", "slow_down", "keep_distance", "maintain_speed", "accelerate", "change_lane_left",
    "change_lane_right", "stop_in_lane", "watch_left", "watch_right", "watch_ahead", "watch_behind",
]
ACTIONS: tuple[str, ...] = get_args(Action)
LineType = Literal["solid", "dashed", "unknown"]

DEFAULT_RULES = Path(__file__).with_name("rules.yaml")


@dataclass(frozen=True)
class Recommendation:
    """One concrete driving recommendation.

    :param action: what to do (a code of :data:`ACTIONS`)
    :param target_speed_ms: speed the recommendation aims at [m/s], when it names one
    """

    action: str
    target_speed_ms: float | None = None


@dataclass(frozen=True)
class RoadContext:
    """What the rules need to know about the ego's situation.

    :param ego_speed_ms: ego speed [m/s]
    :param speed_limit_ms: posted limit [m/s]
    :param ego_lane_id: ego lane, 0 = leftmost
    :param lanes_count: lanes of the carriageway, None when unknown
    :param left_line: marking on the ego lane's left edge
    :param right_line: marking on the ego lane's right edge
    :param gap_m: bumper-to-bumper gap to the lead [m]; inf without one
    :param ttc_s: time to collision with the lead [s]; inf when not closing
    """

    ego_speed_ms: float
    speed_limit_ms: float
    ego_lane_id: int
    lanes_count: int | None
    left_line: LineType
    right_line: LineType
    gap_m: float = math.inf
    ttc_s: float = math.inf

    @property
    def headway_s(self) -> float:
        """Following time to the lead [s] (gap over ego speed); inf without a lead or when stopped."""
        return self.gap_m / self.ego_speed_ms if self.ego_speed_ms > 0.1 and math.isfinite(self.gap_m) else math.inf


def _line_not_solid(rec: Recommendation, ctx: RoadContext, params: dict) -> bool:
    line = ctx.left_line if rec.action == "change_lane_left" else ctx.right_line
    return line == "dashed"


def _target_lane_exists(rec: Recommendation, ctx: RoadContext, params: dict) -> bool:
    if rec.action == "change_lane_left":
        return ctx.ego_lane_id >= 1
    return ctx.lanes_count is not None and ctx.ego_lane_id + 1 < ctx.lanes_count


def _within_speed_limit(rec: Recommendation, ctx: RoadContext, params: dict) -> bool:
    limit = ctx.speed_limit_ms + float(params.get("tolerance_ms", 0.0))
    if rec.target_speed_ms is not None:
        return rec.target_speed_ms <= limit
    if rec.action == "accelerate":
        return ctx.ego_speed_ms < limit
    return ctx.ego_speed_ms <= limit


def _min_following_time(rec: Recommendation, ctx: RoadContext, params: dict) -> bool:
    return ctx.headway_s >= float(params["min_headway_s"])


def _stop_only_to_avoid_collision(rec: Recommendation, ctx: RoadContext, params: dict) -> bool:
    return ctx.ttc_s <= float(params["max_ttc_s"])


CHECKS: dict[str, Callable[[Recommendation, RoadContext, dict], bool]] = {
    "line_not_solid": _line_not_solid,
    "target_lane_exists": _target_lane_exists,
    "within_speed_limit": _within_speed_limit,
    "min_following_time": _min_following_time,
    "stop_only_to_avoid_collision": _stop_only_to_avoid_collision,
}
_PARAMS_REQUIRED = {"min_following_time": ("min_headway_s",), "stop_only_to_avoid_collision": ("max_ttc_s",)}


@dataclass(frozen=True)
class Rule:
    """One rule of the base: ``check`` applies to ``actions``; a violation is dropped or replaced."""

    id: str
    text: str
    actions: tuple[str, ...]
    check: str
    params: dict = field(default_factory=dict)
    replace: str | None = None
    sources: tuple[str, ...] = ()


@dataclass(frozen=True)
class CheckRecord:
    """Result of one rule on one recommendation: ``verdict`` is ``ok``, ``replaced`` or ``dropped``."""

    rule: str
    action: str
    verdict: Literal["ok", "replaced", "dropped"]
    replacement: str | None = None


@dataclass(frozen=True)
class LegalityResult:
    """The recommendations that survived and every check made."""

    recommendations: tuple[Recommendation, ...]
    checks: tuple[CheckRecord, ...]

    @property
    def passed(self) -> bool:
        """True when no recommendation had to be replaced or dropped."""
        return all(c.verdict == "ok" for c in self.checks)

    def to_dict(self) -> dict:
        return {"passed": self.passed, "checks": [asdict(c) for c in self.checks]}


@dataclass(frozen=True)
class RuleBase:
    """A loaded rule base.

    :param rules: the rules, in file order
    :param speed_limit_ms: default posted limit [m/s]
    :param action_phrases: free-text phrases per action, for checking messages
    :param name: the base's name (recorded with each alert)
    """

    rules: tuple[Rule, ...]
    speed_limit_ms: float
    action_phrases: dict[str, tuple[str, ...]]
    name: str = "rules"

    @classmethod
    def load(cls, path: str | Path | None = None) -> "RuleBase":  # noqa: C901 - a chain of independent checks
        """Read and validate a rule base YAML (default: the bundled ``rules.yaml``).

        :raises InputError: naming the file and the offending field
        """
        path = Path(path) if path is not None else DEFAULT_RULES
        file = str(path)
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError("no such file", file=file) from None
        except yaml.YAMLError as err:
            raise InputError(f"invalid YAML: {err}".splitlines()[0], file=file) from None
        if not isinstance(data, dict) or not isinstance(data.get("rules"), list) or not data["rules"]:
            raise InputError("must be a mapping with a non-empty 'rules' list", file=file, field="rules")
        rules = []
        for i, raw in enumerate(data["rules"]):
            where = f"rules[{i}]"
            if not isinstance(raw, dict):
                raise InputError("must be a mapping", file=file, field=where)
            unknown = set(raw) - {"id", "text", "sources", "actions", "check", "params", "on_violation"}
            if unknown:
                raise InputError(f"unknown key(s) {', '.join(sorted(unknown))}", file=file, field=where)
            for key in ("id", "actions", "check", "on_violation"):
                if key not in raw:
                    raise InputError("missing", file=file, field=f"{where}.{key}")
            if raw["check"] not in CHECKS:
                raise InputError(f"unknown check {raw['check']!r}; expected one of {', '.join(CHECKS)}",
                                 file=file, field=f"{where}.check")
            actions = raw["actions"] if isinstance(raw["actions"], list) else [raw["actions"]]
            for a in actions:
                if a not in ACTIONS:
                    raise InputError(f"unknown action {a!r}; expected one of {', '.join(ACTIONS)}",
                                     file=file, field=f"{where}.actions")
            params = raw.get("params") or {}
            for key in _PARAMS_REQUIRED.get(raw["check"], ()):
                if not isinstance(params.get(key), (int, float)):
                    raise InputError("required number missing", file=file, field=f"{where}.params.{key}")
            violation = raw["on_violation"]
            if violation == "drop":
                replace = None
            elif isinstance(violation, dict) and set(violation) == {"replace"} and violation["replace"] in ACTIONS:
                replace = violation["replace"]
            else:
                raise InputError("must be 'drop' or {replace: ACTION}", file=file, field=f"{where}.on_violation")
            rules.append(Rule(id=str(raw["id"]), text=str(raw.get("text", "")), actions=tuple(actions),
                              check=raw["check"], params=dict(params), replace=replace,
                              sources=tuple(raw.get("sources") or ())))
        defaults = data.get("defaults") or {}
        limit = defaults.get("speed_limit_ms", 33.3)
        if not isinstance(limit, (int, float)) or limit <= 0:
            raise InputError("must be a number > 0", file=file, field="defaults.speed_limit_ms")
        phrases = data.get("action_phrases") or {}
        for a in phrases:
            if a not in ACTIONS:
                raise InputError(f"unknown action {a!r}", file=file, field="action_phrases")
        return cls(rules=tuple(rules), speed_limit_ms=float(limit),
                   action_phrases={a: tuple(p.lower() for p in v) for a, v in phrases.items()},
                   name=str(data.get("name", path.stem)))

    def mentioned_actions(self, text: str) -> list[str]:
        """Actions whose phrases occur in a free-text message (case-insensitive), in vocabulary order."""
        low = text.lower()
        return [a for a in ACTIONS if any(p in low for p in self.action_phrases.get(a, ()))]

    def _violations(self, rec: Recommendation, ctx: RoadContext) -> list[Rule]:
        return [r for r in self.rules if rec.action in r.actions and not CHECKS[r.check](rec, ctx, r.params)]

    def verify(self, recommendations: Sequence[Recommendation], ctx: RoadContext) -> LegalityResult:
        """Check every recommendation; replace or drop violators; record each rule applied.

        A replacement that violates a rule itself, or repeats a kept recommendation, is dropped.
        """
        kept: list[Recommendation] = []
        checks: list[CheckRecord] = []
        for rec in recommendations:
            governing = [r for r in self.rules if rec.action in r.actions]
            broken = self._violations(rec, ctx)
            for rule in governing:
                if rule not in broken:
                    checks.append(CheckRecord(rule.id, rec.action, "ok"))
            if not broken:
                if rec not in kept:
                    kept.append(rec)
                continue
            replacement = Recommendation(broken[0].replace) if broken[0].replace else None
            if replacement is not None and not self._violations(replacement, ctx) and replacement not in kept:
                kept.append(replacement)
                checks.extend(CheckRecord(r.id, rec.action, "replaced", replacement.action) for r in broken)
            else:
                checks.extend(CheckRecord(r.id, rec.action, "dropped") for r in broken)
        return LegalityResult(recommendations=tuple(kept), checks=tuple(checks))
