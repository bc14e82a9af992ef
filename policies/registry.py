"""Policy specs ``NAME[:key=value,...]`` → :class:`policies.base.Policy`.

Examples: ``none``, ``ttc-aeb:ttc_s=1.2,latency_s=0``, ``warning-aeb:k=2,n=3``, ``staged:decel1_ms2=3``,
``driver:reaction_s=1.5,miss_prob=0.1``. Every policy takes the warning keys (``threshold k n hold_s``); braking
policies also ``decel_ms2 latency_s jerk_ms3``.
"""

from __future__ import annotations

from envs.errors import InputError
from envs.specs import build, parse_spec
from policies.base import Policy
from policies.braking import TTCAEB, NonePolicy, Staged, WarningAEB
from policies.driver import HumanDriver

POLICIES: dict[str, type[Policy]] = {
    cls.name: cls for cls in (NonePolicy, TTCAEB, WarningAEB, Staged, HumanDriver)
}


def make_policy(spec: str, source: str = "--policy") -> Policy:
    """Build a policy from its spec string; unknown names or keys raise :class:`InputError` listing valid ones."""
    name, positional, keywords = parse_spec(spec, source)
    if name not in POLICIES:
        raise InputError(f"unknown policy {name!r} (valid: {', '.join(POLICIES)})", file=source)
    if positional:
        raise InputError(f"unexpected item {positional[0]!r}: use key=value", file=source)
    cls = POLICIES[name]
    return cls(build(cls.params_type, keywords, source), source)
