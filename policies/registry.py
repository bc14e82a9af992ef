"""Policy specs ``NAME[:key=value,...]`` (grammar in :mod:`envs.specs`) → :class:`policies.base.Policy`.

The names and their keys, defaults and checks are declared once, in :mod:`policies.params`
(:func:`policies.params.spec_help` prints them), e.g. ``ttc-aeb:ttc_s=1.2,latency_s=0`` or ``warning-aeb:k=2,n=3``.
A learned policy is ``sb3:<policy.zip>`` (:mod:`policies.learned`; its keys are in :class:`policies.learned.LearnedParams`).
"""

from __future__ import annotations

from envs.errors import InputError
from envs.specs import build, parse_spec
from policies.base import Policy
from policies.braking import TTCAEB, NonePolicy, Staged, WarningAEB
from policies.driver import HumanDriver

LEARNED_POLICY_PREFIX = "sb3"
"""``sb3:<policy.zip>``: a braking policy trained by ``testbed train-policy`` (:mod:`policies.learned`)."""

POLICIES: dict[str, type[Policy]] = {
    cls.name: cls for cls in (NonePolicy, TTCAEB, WarningAEB, Staged, HumanDriver)
}


def make_policy(spec: str, source: str = "--policy") -> Policy:
    """Build a policy from its spec string; unknown names or keys raise :class:`InputError` listing valid ones."""
    name, positional, keywords = parse_spec(spec, source)
    if name == LEARNED_POLICY_PREFIX:  # a learned policy: sb3:<policy.zip>[,key=value,...]
        from policies.learned import make_learned_policy  # SB3 and torch: only when a spec names one

        return make_learned_policy(positional, keywords, source)
    if name not in POLICIES:
        valid = ", ".join([*POLICIES, f"{LEARNED_POLICY_PREFIX}:<policy.zip>"])
        raise InputError(f"unknown policy {name!r} (valid: {valid})", file=source)
    if positional:
        raise InputError(f"unexpected item {positional[0]!r}: use key=value", file=source)
    cls = POLICIES[name]
    try:
        return cls(build(cls.params_type, keywords, source), source)
    except InputError as err:  # a key's check names the key; the spec names where it came from
        if err.file:
            raise
        raise InputError(err.reason, file=source, field=err.field) from None


def make_hand_written_policy(spec: str, source: str) -> Policy:
    """:func:`make_policy` for a role only a hand-written policy may fill (a warm start's expert, a shield's gate):
    a learned one (``sb3:``) is an :class:`InputError` addressed to ``source``."""
    if spec.split(":", 1)[0] == LEARNED_POLICY_PREFIX:
        raise InputError("must be a hand-written policy, not a learned one", field=source)
    return make_policy(spec, source)
