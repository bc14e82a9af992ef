"""The braking decision as a gymnasium environment (``testbed/BrakingDecision-v0``), for learned braking policies.

Each episode is a scenario of the given suites at one of its trial seeds, drawn with the env's own generator.
It runs through the one episode loop (:func:`envs.loop.episode_steps`) with the anticipator online, exactly as
in ``testbed run``; the agent is the policy: it sees each decision step's observation and sends the brake
demand (``send`` into the loop), which the brake actuator (latency, jerk limit, friction cap) delivers.

* **Observation**: :class:`policies.observation.ObservationSpec` (anticipator probability history, ego speed and
  acceleration, the brake level, optionally a named sensor; the simulator's gap and TTC only with
  ``ground_truth=True``).
* **Action**: the brake demand, a Box of one value in [0, :data:`MAX_BRAKE_MS2`] m/s².
* **Reward**, counterfactual (:class:`RewardConfig`): each scenario's baseline (no intervention, the same seed) is
  rolled out once per scenario and seed and cached (:func:`baseline_outcome`). Per decision step:

  - a collision costs ``collision_cost + impact_cost_per_ms * v`` once, ``v`` the relative impact speed [m/s]
    (an avoided crash is the best an episode can score: 0 for it);
  - braking in an episode whose baseline is safe costs ``false_brake_cost * (a / 0.25 g) * dt`` for the
    delivered deceleration ``a`` (FMVSS 127's 0.25 g is the scale of a false activation), and the first step whose
    delivered deceleration reaches 0.25 g there costs ``false_activation_cost`` once: the false activation itself,
    the event the scoring counts. Without it, braking hard from the first step is a stable point: it avoids every
    crash, and in a look-alike the stop ends the episode, so the per-second cost stops with it (a 50,000-step SAC
    run found exactly that policy, ``bench/RESULTS-learned-braking.md``);
  - jerk costs ``jerk_cost * |Δdemand| / 10 m/s²`` per step (small: smooth demands);
  - ending stopped with the in-path lead more than ``short_margin_m`` ahead costs
    ``short_cost * min((gap - short_margin_m) / 20 m, 1)`` once (small: stopping far short of an obstacle).

  Ground truth is used for the reward only, never for the observation (unless opted into).
* ``terminated`` at contact or when the ego has stopped with nothing closing; ``truncated`` at ``duration_s``.
* ``expert``: a hand-written braking policy's spec (e.g. ``warning-aeb``) decides beside the agent in the same
  loop, at the anticipator's operating point, as in ``testbed run``; its demand for each step is
  ``info["expert_demand_ms2"]`` (what a warm start imitates, :func:`policies.training.collect_demonstrations`).
  The agent's action is what the brake gets; the expert only watches.
* ``shield`` (:class:`policies.shield.Shield`): its gate decides beside the agent (as an expert does: the same
  spec, or the expert when none is given), and while the gate does not brake the agent's demand is capped at the
  shield's cap (0 by default, always below 0.25 g); the capped demand is what the brake gets, and what the jerk
  cost sees.
* ``info["brake_demand_ms2"]`` after a step: the demand the brake got for it (the action clipped to the Box, and
  shielded); ``info["expert_demand_ms2"]``: the expert's (gate's) demand for the next decision.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.loop import DecisionStep, episode_steps, rollout
from envs.scenario import Scenario
from policies import DECISION_ENV_ID
from policies.observation import ObservationBuilder, ObservationSpec
from policies.registry import make_hand_written_policy
from policies.shield import FALSE_ACTIVATION_MS2, Shield, beside_agent

__all__ = ["DECISION_ENV_ID", "BrakingDecisionEnv", "RewardConfig", "baseline_outcome"]
MAX_BRAKE_MS2 = 10.0
"""Upper bound of the brake demand the agent may send [m/s²]."""

TRAINING_BRAKE = BrakeConfig(latency_s=0.1, jerk_ms3=40.0)
"""The brake actuator of training and of the deployed policy (the braking policies' default ``latency_s`` and
``jerk_ms3``)."""

STOPPED_MS = 0.1
"""The ego counts as stopped below this speed [m/s] for the stopping-short cost."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the counterfactual reward (see the module docstring).

    :param collision_cost: cost of any contact
    :param impact_cost_per_ms: further cost per m/s of relative impact speed
    :param false_brake_cost: cost of braking at 0.25 g for one second in a baseline-safe episode
    :param false_activation_cost: cost, once per episode, of reaching 0.25 g in a baseline-safe episode (a false
        activation)
    :param jerk_cost: cost of a 10 m/s² change of the demand between two steps
    :param short_cost: largest cost of ending stopped far short of the lead
    :param short_margin_m: a stop this close to the lead costs nothing [m]
    """

    collision_cost: float = 2.0
    impact_cost_per_ms: float = 0.5
    false_brake_cost: float = 1.0
    false_activation_cost: float = 5.0
    jerk_cost: float = 0.02
    short_cost: float = 0.2
    short_margin_m: float = 8.0

    @classmethod
    def parse(cls, text: str, source: str = "--reward") -> RewardConfig:
        """``KEY=VALUE,...`` over the defaults (``""``: the defaults); an unknown key or a value that is not a
        finite number >= 0 is one :class:`InputError`."""
        values: dict[str, float] = {}
        names = [f.name for f in fields(cls)]
        for item in filter(None, (part.strip() for part in text.split(","))):
            key, eq, raw = item.partition("=")
            key = key.strip()
            if not eq or key not in names:
                raise InputError(f"unknown reward weight {key!r} (valid: {', '.join(names)})", field=source)
            try:
                value = float(raw)
            except ValueError:
                raise InputError(f"{key} must be a number (got {raw.strip()!r})", field=source) from None
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"{key} must be a finite number >= 0 (got {raw.strip()})", field=source)
            values[key] = value
        return cls(**values)


@dataclass(frozen=True)
class BaselineOutcome:
    """What happens without intervention.

    :param collided: the baseline collides
    :param impact_speed_ms: its relative impact speed [m/s] (0 when safe)
    """

    collided: bool
    impact_speed_ms: float


_BASELINES: dict[tuple[str, int], BaselineOutcome] = {}
"""Per process: (simulation hash, seed) → baseline outcome; each baseline is rolled out once."""


def baseline_outcome(scenario: Scenario, seed: int) -> BaselineOutcome:
    """The baseline of ``scenario`` at ``seed`` (the loop without anticipator or policy, the runner's default
    brake), rolled out at the first request and cached in the process."""
    key = (scenario.simulation_hash(), int(seed))
    if key not in _BASELINES:
        last = rollout(scenario, seed)[-1]
        collision = last.collision
        _BASELINES[key] = BaselineOutcome(collision is not None, 0.0 if collision is None else collision.impact_speed_ms)
    return _BASELINES[key]


def episode_pool(scenarios: Sequence[Scenario]) -> list[tuple[Scenario, int]]:
    """Every (scenario, seed) of the scenarios' trials, as ``testbed run`` plans them (seed = scenario seed +
    trial)."""
    return [(s, s.seed + trial) for s in scenarios for trial in range(s.trials)]


class BrakingDecisionEnv(gym.Env):
    """The braking decision of a learned policy (module docstring: observation, action, reward).

    :param suites: suite files or folders the episodes are drawn from (or ``scenarios``)
    :param scenarios: the scenarios themselves (instead of ``suites``)
    :param anticipator: anticipator spec, run online (``ttc-oracle``, ``noisy-oracle``, ``model:<ckpt>``, ``objects``)
    :param observation: what the agent observes (default ``ObservationSpec()``)
    :param reward: the reward's weights (default ``RewardConfig()``)
    :param expert: a braking policy spec deciding beside the agent (its demand in ``info``), or None
    :param shield: caps the agent's demand while its gate does not brake (the gate decides beside the agent as
        the expert; given both, they must be the same spec), or None
    """

    metadata = {"render_modes": []}

    def __init__(self, suites: Sequence[str | Path] = (), scenarios: Sequence[Scenario] = (),
                 anticipator: str = "ttc-oracle", observation: ObservationSpec | None = None,
                 reward: RewardConfig | None = None, expert: str | None = None, shield: Shield | None = None) -> None:
        super().__init__()
        from envs.suite import load_suites  # the suite loader (pydantic models) only for envs that read files
        from model.registry import make_anticipator

        loaded = list(scenarios) + [s for suite in load_suites([str(p) for p in suites]) for s in suite.scenarios]
        if not loaded:
            raise InputError("no scenarios to draw episodes from", field="--suites")
        self.pool = episode_pool(loaded)
        self.anticipator_spec = anticipator
        self.anticipator = make_anticipator(anticipator)
        self.observation_spec = observation = observation or ObservationSpec()
        self.reward_config = reward or RewardConfig()
        self.builder = ObservationBuilder(observation)
        self.shield = shield
        expert = beside_agent(shield, expert)
        self.expert_spec = expert
        self.expert = None if expert is None else make_hand_written_policy(expert, "--warm-start")
        if self.expert is not None:
            self.expert.check_anticipator(anticipator)
        low, high = observation.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(0.0, MAX_BRAKE_MS2, shape=(1,), dtype=np.float32)
        self._steps: Generator[DecisionStep, float | None, None] | None = None
        self._done = True

    # ------------------------------------------------------------------------------------------ gym API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Draw an episode (``options["episode"]``: an index into :attr:`pool` instead) and return its first
        observation; ``info`` names the episode and its baseline."""
        super().reset(seed=seed)
        self.close()
        options = options or {}
        index = int(options["episode"]) if "episode" in options else int(self.np_random.integers(len(self.pool)))
        self.scenario, self.episode_seed = self.pool[index]
        self.baseline = baseline_outcome(self.scenario, self.episode_seed)
        self._steps = episode_steps(self.scenario, self.episode_seed, brake=TRAINING_BRAKE, anticipator=self.anticipator,
                                    policy=self.expert)
        step = next(self._steps)
        self.builder.reset(step.episode)
        self._demand = 0.0
        self._gate_ms2 = step.brake_demand_ms2  # the gate's (expert's) demand for the decision the agent takes
        self._collided = False
        self._activated = False  # a false activation (0.25 g in a baseline-safe episode) charged already
        self._done = False
        self.dt = 1.0 / self.scenario.fps
        return self.builder.observe(step.truth, step.probability), self._info(step)

    def step(self, action):
        if self._done or self._steps is None:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        demand = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], 0.0, MAX_BRAKE_MS2))
        if not math.isfinite(demand):
            raise ValueError("brake demand must be finite")
        if self.shield is not None:
            demand = self.shield.apply(demand, self._gate_ms2)
        step = self._steps.send(demand)
        self._gate_ms2 = step.brake_demand_ms2
        reward = self._reward(step, demand)
        self._demand = demand
        truth = step.truth
        truncated = step.done and not truth.collided and truth.time_s >= self.scenario.duration_s - 1e-9
        terminated = step.done and not truncated
        self._done = step.done
        obs = self.builder.observe(truth, step.probability)
        info = {**self._info(step), "brake_demand_ms2": demand}
        if step.done:
            info.update(collided=truth.collided, impact_speed_ms=truth.collision.impact_speed_ms if truth.collision
                        else 0.0)
            self.close()
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        if self._steps is not None:
            self._steps.close()  # the loop's finally closes its scenario env
            self._steps = None

    # -------------------------------------------------------------------------------------------- reward

    def _reward(self, step: DecisionStep, demand: float) -> float:
        """The counterfactual reward of the step that led to ``step`` (module docstring)."""
        cfg, truth = self.reward_config, step.truth
        cost = cfg.jerk_cost * abs(demand - self._demand) / 10.0
        if not self.baseline.collided:
            cost += cfg.false_brake_cost * truth.brake_decel_ms2 / FALSE_ACTIVATION_MS2 * self.dt
            if truth.brake_decel_ms2 >= FALSE_ACTIVATION_MS2 and not self._activated:
                self._activated = True
                cost += cfg.false_activation_cost
        if truth.collision is not None and not self._collided:
            self._collided = True
            cost += cfg.collision_cost + cfg.impact_cost_per_ms * truth.collision.impact_speed_ms
        if (step.done and truth.collision is None and truth.ego.speed_ms < STOPPED_MS and truth.lead_id is not None
                and math.isfinite(truth.gap_m) and truth.gap_m > cfg.short_margin_m):
            cost += cfg.short_cost * min((truth.gap_m - cfg.short_margin_m) / 20.0, 1.0)
        return -float(cost)

    def _info(self, step: DecisionStep) -> dict[str, Any]:
        info = {"scenario_id": self.scenario.id, "seed": self.episode_seed, "baseline_collided": self.baseline.collided,
                "probability": float(step.probability)}
        if self.expert is not None:
            info["expert_demand_ms2"] = float(step.brake_demand_ms2)
        return info


def reward_dict(reward: RewardConfig) -> dict[str, float]:
    """The reward's weights as JSON data."""
    return asdict(reward)
