"""Policy parameters: one frozen dataclass per policy, each key declared once with its default, unit, rule and doc.

This module is the single source of the policy keys:

* **validation** — a key's :class:`Rule` is checked once, when the dataclass is built (:meth:`Params.__post_init__`
  raises :class:`envs.errors.InputError` naming the key); rules that relate several keys are
  :meth:`Params.check_together`. The warning keys are checked where they meet the anticipator's operating point
  (:class:`policies.warning.WarningLogic`), the brake actuator keys by the actuator's own contract
  (:class:`envs.brake.BrakeConfig`); neither is checked again here.
* **documentation** — :func:`spec_help` (``testbed run --help``), :func:`spec_markdown` (the README's table) and
  the registry's docstring are generated from the dataclasses.

It imports nothing heavy, so the command line can build its help text from it at start-up.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

from envs.errors import InputError


@dataclass(frozen=True)
class Rule:
    """A check on one key's value: ``test(value)`` must hold, else ``reason``."""

    test: Callable[[Any], bool]
    reason: str


POSITIVE = Rule(lambda v: v > 0, "must be > 0")
NON_NEGATIVE = Rule(lambda v: v >= 0, "must be >= 0")
PROBABILITY = Rule(lambda v: 0.0 <= v <= 1.0, "must be in [0, 1]")


def key(default: Any, doc: str, rule: Rule | None = None, note: str | None = None) -> Any:
    """A policy key: its default, its doc (with the unit), the rule its value must meet and a short note for the
    help text (e.g. ``inf = step``)."""
    return field(default=default, metadata={"doc": doc, "rule": rule, "note": note})


@dataclass(frozen=True)
class Params:
    """Base of the policy parameter dataclasses: checks every key's rule at construction."""

    def __post_init__(self) -> None:
        for f in fields(self):
            rule, value = f.metadata.get("rule"), getattr(self, f.name)
            if rule is not None and value is not None and not rule.test(value):
                raise InputError(f"{rule.reason} (got {value})", field=f.name)
        self.check_together()

    def check_together(self) -> None:
        """Rules that relate several keys (none by default)."""


@dataclass(frozen=True)
class WarningParams(Params):
    """Warning keys every policy accepts. Each left None takes the anticipator's operating point (a learned
    checkpoint's stored one; else the anticipator's threshold, 1 of 1, no latch)."""

    threshold: float | None = key(None, "probability threshold")
    k: int | None = key(None, "debounce: warning frames needed among the last n")
    n: int | None = key(None, "debounce window [frames]")
    hold_s: float | None = key(None, "latch time [s]")


@dataclass(frozen=True)
class BrakingParams(WarningParams):
    """Keys every braking policy accepts (``latency_s`` and ``jerk_ms3`` become its :class:`envs.brake.BrakeConfig`,
    which checks them)."""

    decel_ms2: float = key(8.0, "full braking deceleration [m/s²] (the friction cap mu*g still applies)", POSITIVE)
    latency_s: float = key(0.1, "brake actuator dead time [s]")
    jerk_ms3: float = key(40.0, "brake actuator jerk limit [m/s³]", note="inf = step")


@dataclass(frozen=True)
class TTCAEBParams(BrakingParams):
    """``ttc-aeb``: the reference AEB on perfect state."""

    ttc_s: float = key(1.5, "brake when the ground-truth TTC to the in-path lead is at or below this [s]", POSITIVE)


@dataclass(frozen=True)
class StagedParams(BrakingParams):
    """``staged``: warning first, partial braking, then full braking."""

    decel1_ms2: float = key(4.0, "partial braking [m/s²] from t1_s after the warning")
    t1_s: float = key(0.6, "warning-only phase [s]")
    t2_s: float = key(1.2, "time after the warning at which full braking decel_ms2 starts [s]")

    def check_together(self) -> None:
        """``0 <= t1_s <= t2_s`` and ``0 < decel1_ms2 <= decel_ms2``."""
        if not 0 <= self.t1_s <= self.t2_s:
            raise InputError(f"need 0 <= t1_s <= t2_s (got {self.t1_s}, {self.t2_s})", field="t1_s")
        if not 0 < self.decel1_ms2 <= self.decel_ms2:
            raise InputError(f"need 0 < decel1_ms2 <= decel_ms2 (got {self.decel1_ms2})", field="decel1_ms2")


@dataclass(frozen=True)
class DriverParams(BrakingParams):
    """``driver``: a human driver reacting to the warning."""

    reaction_s: float = key(1.2, "time from the warning's onset to the first brake-pedal input [s]", NON_NEGATIVE)
    ramp_ms3: float = key(25.0, "rate at which the driver's demand builds up to decel_ms2 [m/s³]", POSITIVE)
    miss_prob: float = key(0.0, "probability that the driver misses a warning event (drawn once per event)",
                           PROBABILITY)
    seed: int = key(0, "mixed with the episode seed for the miss draws")


POLICY_PARAMS: dict[str, type[WarningParams]] = {
    "none": WarningParams, "ttc-aeb": TTCAEBParams, "warning-aeb": BrakingParams, "staged": StagedParams,
    "driver": DriverParams,
}
"""Every policy name and its parameters (the policy classes in :mod:`policies.registry` take theirs from here)."""


def _value(v: Any) -> str:
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:g}"
    return str(v)


def own_keys(params: type[Params]) -> list[Any]:
    """The keys a parameter class adds to :class:`BrakingParams` (a braking policy) or :class:`WarningParams`."""
    base = BrakingParams if issubclass(params, BrakingParams) else WarningParams
    inherited = {f.name for f in fields(base)}
    return [f for f in fields(params) if f.name not in inherited]


def spec_of(name: str) -> str:
    """``NAME[:key=default,...]`` of one policy: its own keys with their defaults."""
    own = own_keys(POLICY_PARAMS[name])
    return name + ("[:" + ",".join(f"{f.name}={_value(f.default)}" for f in own) + "]" if own else "")


def _shared(quote: str = "") -> str:
    """The keys every policy and every braking policy take, e.g. ``decel_ms2 (8)``."""
    warning = [f.name for f in fields(WarningParams)]
    braking = [f"{quote}{f.name}{quote} ({_value(f.default)}" + (f", {f.metadata['note']}" if f.metadata["note"] else "")
               + ")" for f in fields(BrakingParams) if f.name not in warning]
    return f"all take {quote}{','.join(warning)}{quote}; braking ones {', '.join(braking)}"


LEARNED_SPEC = "sb3:<policy.zip>"
"""A learned policy (:mod:`policies.learned`, trained by ``testbed train-policy``): its card fixes its keys."""


def spec_help(width: int = 100) -> str:
    """The policies' part of ``testbed run --help``: every spec with its own keys, then the shared keys."""
    names = " | ".join(spec_of(name) for name in POLICY_PARAMS)
    return textwrap.fill(f"{names}; {_shared()}", width, break_on_hyphens=False) + (
        f"\n{LEARNED_SPEC}: a policy trained by testbed train-policy")


def spec_markdown() -> str:
    """The ``--policy`` row of the README's spec table."""
    names = [f"`{spec_of(name)}`" for name in POLICY_PARAMS] + [f"`{LEARNED_SPEC}` (`testbed train-policy`)"]
    return f"| `--policy` | {', '.join(names)}; {_shared('`')} |"
