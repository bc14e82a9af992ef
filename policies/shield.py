"""A shield for learned braking: full authority only while a hand-written policy brakes, pre-braking below 0.25 g
otherwise.

Shielding (Alshiekh et al., "Safe Reinforcement Learning via Shielding", AAAI 2018) puts a simple, verifiable rule
between a learned policy and the actuator. Here the rule is a hand-written braking policy (the *gate*, e.g.
``warning-aeb`` at the anticipator's operating point) deciding beside the learned one in the same loop: while the
gate brakes, the learned demand goes to the brake as it is (harder, softer or later than the gate's own); while it
does not, the learned demand is capped at :attr:`Shield.cap_ms2`, below FMVSS 127's false-activation level of
0.25 g. The brake never delivers more than its demand, so **a shielded policy's false activations happen only in
episodes where the gate brakes**, whatever was learned, while it may still pre-brake gently on an early, uncertain
warning and shape the braking once the gate has fired. The gate decides on the shielded run's own trajectory: a
gentle pre-brake changes what the camera sees next, so the gate can fire in an episode where it would not have fired
driving alone (or not fire where it would have); the bound is exact per trajectory, and measured, not assumed, per
suite (``bench/learned_braking.py``).

Used in training (``testbed train-policy --shield SPEC``: the decision env applies it, so PPO learns inside it) and
recorded in the policy's card, which ``sb3:`` applies at run time (its ``shield`` key overrides the card's, or
``shield=none`` lifts it, for a comparison).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from envs.errors import InputError
from envs.scenario import G_MS2
from policies.registry import make_hand_written_policy

DEFAULT_CAP_MS2 = 0.2 * G_MS2
"""The demand cap while the gate does not brake: 0.2 g [m/s²], a fifth below FMVSS 127's 0.25 g."""

FALSE_ACTIVATION_MS2 = 0.25 * G_MS2
"""FMVSS 127's false-activation level [m/s²]: a cap must stay below it."""


@dataclass(frozen=True)
class Shield:
    """The gate's policy spec and the cap on the learned demand while the gate does not brake.

    :param gate: a hand-written braking policy spec (``warning-aeb``, ``staged``, ...)
    :param cap_ms2: the demand cap while the gate's demand is 0 [m/s²], in [0, 0.25 g)
    """

    gate: str
    cap_ms2: float = DEFAULT_CAP_MS2

    def __post_init__(self) -> None:
        if not 0.0 <= self.cap_ms2 < FALSE_ACTIVATION_MS2:
            raise InputError(f"must be in [0, {FALSE_ACTIVATION_MS2:.4f}) m/s², below 0.25 g (got {self.cap_ms2})",
                             field="--shield-cap")
        make_hand_written_policy(self.gate, "--shield")  # the spec parses, its keys exist, and it is hand-written

    def apply(self, demand_ms2: float, gate_demand_ms2: float) -> float:
        """The demand the brake gets: ``demand_ms2`` while the gate brakes, else at most :attr:`cap_ms2`."""
        return demand_ms2 if gate_demand_ms2 > 0.0 else min(demand_ms2, self.cap_ms2)

    def to_dict(self) -> dict[str, Any]:
        """The card's record."""
        return {"gate": self.gate, "cap_ms2": self.cap_ms2}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> Shield | None:
        """A card's record (None: no shield)."""
        return None if data is None else cls(str(data["gate"]), float(data["cap_ms2"]))

