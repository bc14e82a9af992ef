"""A shield for learned braking: authority only while a hand-written policy brakes.

Shielding (Alshiekh et al., "Safe Reinforcement Learning via Shielding", AAAI 2018) puts a simple, verifiable rule
between a learned policy and the actuator. Here the rule is a hand-written braking policy (the *gate*, e.g.
``warning-aeb`` at the anticipator's operating point) deciding beside the learned one in the same loop: while the
gate brakes, the learned demand goes to the brake as it is (harder, softer, or released); while it does not, the
learned demand is capped at :attr:`Shield.cap_ms2`.

With the default cap of 0 the shielded run *is* the gate's own run until the gate first brakes (the same commands
in a deterministic simulator), so **the shielded policy brakes only in episodes where the gate alone would have
braked, and has at most the gate's false activations**, whatever was learned; what it learns is how to brake once
the gate has fired (harder in a crash, not at all on a look-alike the gate mistook). A cap above 0 (below FMVSS
127's 0.25 g) lets it pre-brake gently before the gate fires, but then the gate decides on another trajectory: on
``scenarios/val/`` a 0.2 g pre-brake slowed the approach enough that the anticipator's warning, and with it the
gate, never came in crashes that still happened (``bench/RESULTS-learned-braking.md``), so the bound holds per
trajectory only.

Used in training (``testbed train-policy --shield SPEC``: the decision env applies it, so PPO learns inside it) and
recorded in the policy's card, which ``sb3:`` applies at run time (its ``shield`` key swaps the gate, or
``shield=none`` lifts it, for a comparison).

With ``floor`` (``--shield-floor``) the gate's demand is also a floor while it brakes: the brake gets the larger of
the two demands, so learning can only add braking to the gate's, never release it early or brake softer. With a
cap of 0 the shielded run is then the gate's own run in every episode where the learned policy never asks for more
than the gate, and in any episode at least as much braking, from the same onset, as the gate's; what is left to
learn is how much harder to brake once the gate has fired (the gate's ``decel_ms2`` is below what the brake and
the tyres can give), and where not to. Without the floor, the learned policy decided alone once the gate fired
and, in 160,000 PPO steps, braked a little softer and let go sooner than the gate (``bench/RESULTS-learned-braking.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from envs.errors import InputError
from envs.scenario import G_MS2
from policies.registry import make_hand_written_policy

DEFAULT_CAP_MS2 = 0.0
"""The demand cap while the gate does not brake [m/s²]: 0, no braking before the gate's (the exact bound above)."""

FALSE_ACTIVATION_MS2 = 0.25 * G_MS2
"""FMVSS 127's false-activation level, 0.25 g [m/s²]: a cap stays below it, and the decision env's reward charges
a false activation at it."""


@dataclass(frozen=True)
class Shield:
    """The gate's policy spec and the cap on the learned demand while the gate does not brake.

    :param gate: a hand-written braking policy spec (``warning-aeb``, ``staged``, ...)
    :param cap_ms2: the demand cap while the gate's demand is 0 [m/s²], in [0, 0.25 g)
    :param floor: while the gate brakes, the brake gets at least the gate's demand (learning can only add)
    """

    gate: str
    cap_ms2: float = DEFAULT_CAP_MS2
    floor: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.cap_ms2 < FALSE_ACTIVATION_MS2:
            raise InputError(f"must be in [0, {FALSE_ACTIVATION_MS2:.4f}) m/s², below 0.25 g (got {self.cap_ms2})",
                             field="--shield-cap")
        if not isinstance(self.floor, bool):
            raise InputError(f"must be true or false (got {self.floor!r})", field="--shield-floor")
        make_hand_written_policy(self.gate, "--shield")  # the spec parses, its keys exist, and it is hand-written

    def apply(self, demand_ms2: float, gate_demand_ms2: float) -> float:
        """The demand the brake gets: while the gate brakes ``demand_ms2`` (with :attr:`floor`, at least the gate's
        demand), else at most :attr:`cap_ms2`."""
        if gate_demand_ms2 > 0.0:
            return max(demand_ms2, gate_demand_ms2) if self.floor else demand_ms2
        return min(demand_ms2, self.cap_ms2)

    def with_gate(self, gate: str) -> Shield:
        """The same cap and floor around another gate (``sb3:<zip>,shield=NAME``)."""
        return Shield(gate, self.cap_ms2, self.floor)

    def to_dict(self) -> dict[str, Any]:
        """The card's record."""
        return {"gate": self.gate, "cap_ms2": self.cap_ms2, "floor": self.floor}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> Shield | None:
        """A card's record (None: no shield; a card from before the floor: none)."""
        return None if data is None else cls(str(data["gate"]), float(data["cap_ms2"]), bool(data.get("floor", False)))


def beside_agent(shield: Shield | None, expert: str | None) -> str | None:
    """The one hand-written policy that decides beside a learning agent: the warm start's expert, the shield's gate,
    or both when they are the same spec (:class:`InputError` when they differ: a loop has one policy beside the
    agent)."""
    if shield is None:
        return expert
    if expert is not None and expert != shield.gate:
        raise InputError(f"the shield's gate {shield.gate!r} and the warm start's expert {expert!r} must be the same "
                         "policy: one decides beside the agent", field="--shield")
    return shield.gate
