"""A braking policy learned with stable-baselines3 (``--policy sb3:<policy.zip>``), trained by ``testbed train-policy``.

Beside the SB3 zip lies its card, ``<policy>.json`` (:func:`card_path`): how the policy was made — algorithm,
observation spec, anticipator spec and checkpoint digest, ground-truth flag, seed, reward, brake actuator, suites
and the zip's own sha256. Loading checks the card against the zip and the model's observation space; a run refuses,
with one line, an anticipator (:meth:`LearnedPolicy.check_anticipator`) or observation keys that differ from
training.

A policy trained inside a shield (:mod:`policies.shield`, the card's ``shield``) runs inside it: its gate decides
beside it, and while the gate does not brake the learned demand is capped at the shield's cap (0 by default).

Spec: ``sb3:<policy.zip>[,history=..,sensor=..,ground_truth=..]`` (observation keys, optional; each given must
equal the card's), ``shield=`` (a hand-written gate policy's name instead of the card's, or ``none``: without a
shield, for a comparison; recorded in the results) plus the warning keys every policy takes
(``threshold,k,n,hold_s``: its warning, scored as FCW, is the anticipator's operating point; the brake demand is
the model's). The brake actuator is the card's.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.specs import build, parse_spec
from envs.truth import EpisodeInfo, StepTruth
from model.anticipator import OperatingPoint
from policies.base import Decision, Policy
from policies.observation import ObservationBuilder, ObservationSpec
from policies.params import WarningParams, key
from policies.registry import LEARNED_POLICY_PREFIX, make_hand_written_policy
from policies.shield import Shield

CARD_VERSION = 1
ALGORITHMS = {"ppo": "PPO", "sac": "SAC"}
"""``--algo`` names and their stable-baselines3 classes."""


def card_path(policy_zip: str | Path) -> Path:
    """The card beside a policy zip: ``policy.zip`` → ``policy.json``."""
    return Path(policy_zip).with_suffix(".json")


def anticipator_identity(spec: str, source: str = "--anticipator") -> dict[str, Any]:
    """What makes an anticipator the same one: its name, its keywords and the sha256 of the checkpoint it loads
    (``model:<ckpt>``, ``objects``, which is ``model:`` on the shipped reference), never the path it was given by."""
    from model.checkpoint import file_sha256
    from model.registry import LEARNED_PREFIX, OBJECTS_CHECKPOINT, OBJECTS_NAME

    name, positional, keywords = parse_spec(spec, source)
    checkpoint: str | None = None
    if name == OBJECTS_NAME:  # objects[:checkpoint=..] is model:<its checkpoint>: the same anticipator
        checkpoint, name = keywords.pop("checkpoint", str(OBJECTS_CHECKPOINT)), LEARNED_PREFIX
    elif name == LEARNED_PREFIX and positional:
        checkpoint = positional[0]
    digest = None
    if checkpoint is not None:
        if not os.path.isfile(checkpoint):
            raise InputError("checkpoint not found", file=checkpoint, field=source)
        digest = file_sha256(checkpoint)
    return {"spec": spec, "name": name, "keywords": dict(sorted(keywords.items())), "checkpoint_sha256": digest}


def same_anticipator(trained: dict[str, Any], given: dict[str, Any]) -> bool:
    """Whether two :func:`anticipator_identity` records name the same anticipator (the spec strings may differ;
    a record that names ``objects`` is ``model:`` on that checkpoint)."""
    from model.registry import LEARNED_PREFIX, OBJECTS_NAME

    def canonical(record: dict[str, Any]) -> tuple[Any, ...]:
        name = LEARNED_PREFIX if record.get("name") == OBJECTS_NAME else record.get("name")
        return name, record.get("keywords"), record.get("checkpoint_sha256")

    return canonical(trained) == canonical(given)


def read_card(policy_zip: str | Path, source: str = "--policy") -> dict[str, Any]:
    """The card of a policy zip, checked: it exists, it is this version's, and it describes this very zip."""
    from model.checkpoint import file_sha256

    zip_path, card = Path(policy_zip), card_path(policy_zip)
    if not zip_path.is_file():
        raise InputError("policy file not found", file=str(zip_path), field=source)
    if not card.is_file():
        raise InputError(f"no card {card.name} beside the policy (written by testbed train-policy)", file=str(zip_path),
                         field=source)
    try:
        data = json.loads(card.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"unreadable card: {err}", file=str(card)) from None
    if not isinstance(data, dict) or data.get("card_version") != CARD_VERSION:
        raise InputError(f"not a version-{CARD_VERSION} policy card", file=str(card), field="card_version")
    if data.get("policy_sha256") != file_sha256(zip_path):
        raise InputError(f"the card describes another zip (sha256 {str(data.get('policy_sha256'))[:12]}…): "
                         "retrain, or restore the pair", file=str(card), field="policy_sha256")
    return data


@dataclass(frozen=True)
class LearnedParams(WarningParams):
    """``sb3:<policy.zip>``: observation keys that must equal the card's (None = the card's), and the warning keys."""

    history: int | None = key(None, "probability history of the observation [decision steps] (must equal training's)")
    sensor: str | None = key(None, "named sensor of the observation, or none (must equal training's)")
    ground_truth: bool | None = key(None, "ground truth in the observation (must equal training's)")
    shield: str | None = key(None, "the shield's gate policy name instead of the card's, or none: no shield")


class LearnedPolicy(Policy):
    """A stable-baselines3 model choosing the brake demand from the :mod:`policies.observation` vector.

    :param params: the spec's keys
    :param path: the policy zip
    :param source: where the spec came from
    """

    name = LEARNED_POLICY_PREFIX
    params_type = LearnedParams
    params: LearnedParams

    def __init__(self, params: LearnedParams, path: str, source: str = "--policy") -> None:
        self.path = path
        self.card = read_card(path, source)
        self.observation = ObservationSpec.from_dict(self.card["observation"])
        for field in ("history", "sensor", "ground_truth"):
            given, trained = getattr(params, field), getattr(self.observation, field)
            if field == "sensor" and given == "none":
                given = None
            if getattr(params, field) is not None and given != trained:
                raise InputError(f"the policy was trained with {field}={trained} (observation "
                                 f"{self.observation.describe()}), the spec gives {given}", file=source, field=field)
        brake = self.card["brake"]
        self._brake = BrakeConfig(latency_s=float(brake["latency_s"]), jerk_ms3=float(brake["jerk_ms3"]))
        super().__init__(params, source)
        self.model = _load_model(path, self.card["algo"], source)
        if tuple(self.model.observation_space.shape) != (self.observation.dim,):
            raise InputError(f"model observes shape {self.model.observation_space.shape}, the card's observation "
                             f"{self.observation.describe()} has {self.observation.dim} entries", file=path,
                             field="observation")
        self.builder = ObservationBuilder(self.observation)
        self.high_ms2 = float(self.model.action_space.high[0])
        self.shield = _shield(Shield.from_dict(self.card.get("shield")), params.shield, source)
        self.gate = None if self.shield is None else make_hand_written_policy(self.shield.gate, source)

    @property
    def latency_s(self) -> float:
        """The trained brake actuator's dead time [s]."""
        return self._brake.latency_s

    @property
    def jerk_ms3(self) -> float:
        """The trained brake actuator's jerk limit [m/s³]."""
        return self._brake.jerk_ms3

    def check_anticipator(self, spec: str) -> None:
        """Refuse (one line) an anticipator other than the one the policy was trained with."""
        trained = self.card["anticipator"]
        if not same_anticipator(trained, anticipator_identity(spec)):
            digest = trained.get("checkpoint_sha256")
            raise InputError(f"the policy was trained with anticipator {trained['spec']!r}"
                             + (f" (checkpoint sha256 {digest[:12]}…)" if digest else "")
                             + f", the run gives {spec!r}", file=self.source, field="--anticipator")

    def record(self) -> dict[str, Any]:
        """What results record of this policy: its card's identity fields."""
        keys = ("algo", "observation", "anticipator", "ground_truth", "seed", "steps", "envs", "policy_sha256")
        return {"policy": LEARNED_POLICY_PREFIX, **{k: self.card.get(k) for k in keys},
                "shield": None if self.shield is None else self.shield.to_dict()}

    def reset(self, episode: EpisodeInfo, anticipator: OperatingPoint | float) -> None:
        super().reset(episode, anticipator)
        self.builder.reset(episode)
        self._probability = 0.0
        if self.gate is not None:
            self.gate.reset(episode, anticipator)

    def step(self, truth: StepTruth, probability: float | None) -> Decision:
        if probability is not None:
            self._probability = float(probability)
        obs = self.builder.observe(truth, self._probability)
        action, _ = self.model.predict(obs, deterministic=True)
        demand = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], 0.0, self.high_ms2))
        demand = demand if math.isfinite(demand) else 0.0
        if self.shield is not None and self.gate is not None:
            demand = self.shield.apply(demand, self.gate.step(truth, probability).brake_demand_ms2)
        return Decision(warning=self.warning.update(truth.time_s, probability), brake_demand_ms2=demand)


def _shield(trained: Shield | None, given: str | None, source: str) -> Shield | None:
    """The shield a run applies: the card's, or the spec's ``shield=`` gate (with the card's cap and floor, else
    the defaults), or none for ``shield=none``."""
    if given is None:
        return trained
    if given == "none":
        return None
    try:
        return Shield(given) if trained is None else trained.with_gate(given)
    except InputError as err:
        raise InputError(err.reason, file=source, field="shield") from None


def _load_model(path: str, algo: str, source: str) -> Any:
    """The SB3 model of a zip, on the CPU."""
    import stable_baselines3

    if algo not in ALGORITHMS:
        raise InputError(f"unknown algorithm {algo!r} (valid: {', '.join(ALGORITHMS)})", file=card_path(path).name,
                         field="algo")
    try:
        return getattr(stable_baselines3, ALGORITHMS[algo]).load(path, device="cpu")
    except (ValueError, KeyError, RuntimeError, OSError) as err:
        raise InputError(f"cannot load as {ALGORITHMS[algo]}: {err}", file=path, field=source) from None


def make_learned_policy(positional: list[str], keywords: dict[str, str], source: str = "--policy") -> LearnedPolicy:
    """The policy of ``sb3:<policy.zip>[,key=value...]`` (already split by :func:`envs.specs.parse_spec`)."""
    if len(positional) != 1:
        raise InputError("expected sb3:<policy.zip>[,key=value,...]", file=source)
    params = build(LearnedParams, keywords, source)
    return LearnedPolicy(params, positional[0], source)
