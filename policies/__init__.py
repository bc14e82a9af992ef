"""Warning and braking policies, driver models and SB3 drivers.

``make_policy("warning-aeb:k=2,n=3")`` builds a :class:`Policy`; see :mod:`policies.registry` for the names and keys.
"""

from policies.base import Decision, Policy
from policies.registry import POLICIES, make_policy

__all__ = ["Decision", "POLICIES", "Policy", "make_policy"]
