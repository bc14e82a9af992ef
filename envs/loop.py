"""The one episode loop: ground truth → (dashcam frame) → anticipator → policy → brake demand → environment.

Every caller that steps an episode goes through :func:`episode_steps`: the runner (baseline and intervention
runs), clip generation, the benches and :func:`rollout` (the tests' shorthand). The anticipator and the policy
are arguments typed by two small protocols (:class:`Anticipating`, :class:`Deciding`), so :mod:`envs` still
imports nothing of ours beyond :mod:`envs`; ``model.anticipator.Anticipator`` and ``policies.Policy`` satisfy them.

Per decision step, the terminal one included, the loop yields a :class:`DecisionStep`: the truth, the
probability in force, the decision, and the dashcam frame on demand (:meth:`DecisionStep.frame`; the camera is
built at the first request and each step is rendered at most once). The terminal step's decision is taken and
yielded but never sent: the episode has ended.

Lockstep batching (:func:`lockstep_steps`) advances several episodes together: whenever anticipators are due,
every episode is stepped to its own next anticipator frame and one ``batch_step`` call answers them all (a frame
encoder then encodes B frames as one batch). Both drivers run the same core (``_core``), so an episode sees the same
steps either way; only who answers its anticipator differs.

A caller that decides itself, after seeing each step (the learning agent of
:class:`policies.decision_env.BrakingDecisionEnv`), drives the generator with ``send(demand_ms2)``: the demand
sent replaces the step's own ``brake_demand_ms2`` (that of the policy, 0 without one) and ``send`` returns the
next step. A plain ``for`` loop sends nothing, so the policy's demand goes to the environment.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from envs.brake import BrakeConfig
from envs.drivers import Driver
from envs.errors import InputError
from envs.scenario_env import ScenarioEnv
from envs.truth import EpisodeInfo, StepTruth

if TYPE_CHECKING:
    from envs.scenario import Scenario


class Anticipating(Protocol):
    """What the loop needs of an anticipator (``model.anticipator.Anticipator`` is one)."""

    fps: int | None
    needs_frames: bool

    @property
    def operating_point(self) -> Any:
        """Default warning operating point, handed to the policy's ``reset``."""

    def reset(self, episode: EpisodeInfo) -> None:
        """A new episode starts."""

    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        """P(accident) after this frame."""


class BrakeDecision(Protocol):
    """What the loop reads of a policy's decision (``policies.Decision`` is one)."""

    @property
    def warning(self) -> bool:
        """Warning active."""

    @property
    def brake_demand_ms2(self) -> float:
        """Requested deceleration [m/s², >= 0]."""


class Deciding(Protocol):
    """What the loop needs of a policy (``policies.Policy`` is one)."""

    def reset(self, episode: EpisodeInfo, operating_point: Any) -> None:
        """A new episode starts, with the anticipator's operating point."""

    def step(self, truth: StepTruth, probability: float | None) -> BrakeDecision:
        """Decide for this decision step (``probability`` None: no new anticipator frame)."""


@dataclass(frozen=True)
class _Demand:
    """A brake demand per step, ``demand(truth) -> float`` [m/s²], as a policy that never warns."""

    demand: Callable[[StepTruth], float]

    def reset(self, episode: EpisodeInfo, operating_point: Any) -> None:
        """Stateless."""

    def step(self, truth: StepTruth, probability: float | None) -> _Decision:
        return _Decision(False, float(self.demand(truth)))


@dataclass(frozen=True)
class _Decision:
    warning: bool
    brake_demand_ms2: float = 0.0


_NO_DECISION = _Decision(False)
"""The decision of a run without a policy (the baseline): no warning, no brake demand."""


class Frames:
    """Dashcam frames of one episode on demand: the camera (at the scenario's camera block) is built at the first
    request, and each decision step is rendered once."""

    def __init__(self, env: ScenarioEnv, episode: EpisodeInfo) -> None:
        self.env = env
        self.episode = episode
        self._camera: Any = None
        self._cache: tuple[int, np.ndarray] | None = None

    @property
    def camera(self) -> Any:
        """The episode's :class:`envs.camera.dashcam.Dashcam` (built on first use)."""
        if self._camera is None:
            from envs.camera.dashcam import Dashcam  # the renderer loads only for runs that draw frames

            self._camera = Dashcam(self.env.road, self.episode)
        return self._camera

    def render(self, truth: StepTruth) -> np.ndarray:
        """The frame of ``truth`` (uint8 H×W×3 RGB); the latest one is kept, so a step renders once."""
        if self._cache is None or self._cache[0] != truth.step:
            self._cache = (truth.step, self.camera.render(truth))
        return self._cache[1]


@dataclass(frozen=True)
class DecisionStep:
    """One decision step of an episode, as the loop saw it.

    :param truth: ground truth at this step (the reset state first, the terminal state last)
    :param episode: the episode's info (from reset)
    :param probability: anticipator probability in force (NaN in runs without an anticipator)
    :param fresh: whether the anticipator consumed a frame at this step
    :param warning: the policy's warning
    :param brake_demand_ms2: the policy's brake demand [m/s²] (sent to the env unless this step is terminal)
    :param done: the episode ended at this step
    :param frames: the episode's frames on demand (use :meth:`frame`)
    """

    truth: StepTruth
    episode: EpisodeInfo
    probability: float
    fresh: bool
    warning: bool
    brake_demand_ms2: float
    done: bool
    frames: Frames

    def frame(self) -> np.ndarray:
        """This step's dashcam frame (rendered on the first call)."""
        return self.frames.render(self.truth)


def decimation(scenario: Scenario, anticipator: Anticipating, source: str = "--anticipator") -> int:
    """Decision steps per anticipator frame; the anticipator's rate must divide the scenario's exactly."""
    if anticipator.fps is None or anticipator.fps == scenario.fps:
        return 1
    if anticipator.fps > scenario.fps or scenario.fps % anticipator.fps:
        raise InputError(
            f"anticipator runs at {anticipator.fps} Hz, scenario {scenario.id!r} at {scenario.fps} Hz: the rates must "
            "divide exactly (frames are decimated, never resampled)",
            file=source, field="fps",
        )
    return int(scenario.fps // anticipator.fps)


@dataclass(frozen=True)
class _Anticipate:
    """What the loop's core asks of its driver when the anticipator is due: P(accident) after this step's frame
    (``frames.render(truth)`` when ``needs_frame``)."""

    truth: StepTruth
    frames: Frames
    needs_frame: bool

    def frame(self) -> np.ndarray | None:
        return self.frames.render(self.truth) if self.needs_frame else None


def _core(
    scenario: Scenario,
    seed: int | None,
    brake: BrakeConfig | None,
    driver: Driver | None,
    anticipator: Anticipating | None,
    policy: Deciding | None,
) -> Generator[DecisionStep | _Anticipate, float | None, None]:
    """The loop itself. It yields a :class:`_Anticipate` when the anticipator is due and takes the probability by
    ``send``; every other yield is a :class:`DecisionStep`, answered by ``send(demand_ms2 or None)``. Its two
    drivers, :func:`episode_steps` (one episode, the anticipator asked at once) and :func:`lockstep_steps` (several
    episodes, their anticipators asked together), differ in nothing else."""
    step_every = decimation(scenario, anticipator) if anticipator is not None else 1
    needs_frames = anticipator is not None and anticipator.needs_frames
    env = ScenarioEnv(scenario, driver=driver)
    try:
        _, info = env.reset(seed=scenario.seed if seed is None else seed, options={"brake": brake or BrakeConfig()})
        truth: StepTruth = info["truth"]
        episode: EpisodeInfo = info["testbed_episode"]
        if anticipator is not None:
            anticipator.reset(episode)
        if policy is not None:
            policy.reset(episode, anticipator.operating_point if anticipator is not None else 0.5)
        frames = Frames(env, episode)
        probability = math.nan if anticipator is None else 0.0
        max_steps = math.ceil(scenario.duration_s * scenario.fps) + 1
        action = np.zeros(1, dtype=np.float32)
        done, i = False, 0
        while True:
            fresh = anticipator is not None and i % step_every == 0
            new_p = None
            if fresh:
                answer = yield _Anticipate(truth, frames, needs_frames)
                probability = new_p = float(answer)  # type: ignore[arg-type]  # the drivers answer with a float
            decision = policy.step(truth, new_p) if policy is not None else _NO_DECISION
            sent = yield DecisionStep(truth, episode, probability, fresh, bool(decision.warning),
                                      float(decision.brake_demand_ms2), done, frames)
            if done:
                return
            action[0] = decision.brake_demand_ms2 if sent is None else float(sent)
            _, _, terminated, truncated, info = env.step(action)
            truth = info["truth"]
            done = bool(terminated or truncated)
            i += 1
            if i > max_steps:
                raise RuntimeError(f"the environment ran {i} steps without ending ({scenario.duration_s} s at "
                                   f"{scenario.fps} Hz)")
    finally:
        env.close()


def episode_steps(
    scenario: Scenario,
    seed: int | None = None,
    *,
    brake: BrakeConfig | None = None,
    driver: Driver | None = None,
    anticipator: Anticipating | None = None,
    policy: Deciding | None = None,
) -> Generator[DecisionStep, float | None, None]:
    """Step one episode of ``scenario`` closed-loop and yield every decision step; without anticipator and policy
    it is the baseline (no warning, brake demand 0).

    :param seed: episode seed (None = the scenario's)
    :param brake: brake actuator parameters handed to the environment at reset (default ``BrakeConfig()``)
    :param driver: nominal-driver override (an :class:`envs.drivers.Driver`), None = the scenario's own
    :param anticipator: consulted every :func:`decimation` steps, with a frame when it ``needs_frames``
    :param policy: turns truth and probability into a :class:`BrakeDecision`; without an anticipator it sees
        ``None`` probabilities
    :returns: a generator of :class:`DecisionStep`; ``send(demand_ms2)`` overrides the brake demand [m/s²] of the
        step just yielded (see the module docstring)
    """
    core = _core(scenario, seed, brake, driver, anticipator, policy)
    try:
        message = next(core)
        while True:
            if isinstance(message, _Anticipate):
                assert anticipator is not None  # the core asks only when it has one
                message = core.send(anticipator.step(message.frame(), message.truth))
            else:
                message = core.send((yield message))
    except StopIteration:
        return
    finally:
        core.close()


@dataclass(frozen=True)
class LockstepEpisode:
    """One episode of a :func:`lockstep_steps` batch: :func:`episode_steps`'s arguments."""

    scenario: Scenario
    seed: int | None = None
    brake: BrakeConfig | None = None
    driver: Driver | None = None
    anticipator: Anticipating | None = None
    policy: Deciding | None = None


BatchStep = Callable[[Sequence[Anticipating], Sequence["np.ndarray | None"], Sequence[StepTruth]], Sequence[float]]
"""Steps several anticipators (one per episode, each with its own state) on one frame each, in one call:
``batch_step(anticipators, frames, truths) -> probabilities``; e.g. ``model.anticipator.Anticipator.step_batch``."""


def lockstep_steps(episodes: Sequence[LockstepEpisode],
                   batch_step: BatchStep | None = None) -> Generator[tuple[int, DecisionStep], None, None]:
    """Step several episodes together and yield ``(index, step)`` for every decision step of each — per episode in
    order, the episodes interleaved. Whenever anticipators are due, every episode advances to its own next
    anticipator frame, and ``batch_step`` answers them all at once (a frame encoder then encodes the frames as one
    batch); an episode that ends drops out. Each episode sees exactly what :func:`episode_steps` would give it:
    nothing but the anticipator calls is shared.

    :param episodes: the episodes; each needs its own anticipator and policy instance (they hold per-episode state)
    :param batch_step: answers the due anticipators; None steps them one by one
    """
    cores = [_core(e.scenario, e.seed, e.brake, e.driver, e.anticipator, e.policy) for e in episodes]
    try:
        messages: dict[int, DecisionStep | _Anticipate] = {}
        for i, core in enumerate(cores):
            messages[i] = next(core)
        while messages:
            asks: dict[int, _Anticipate] = {}  # the episodes whose anticipator is due, and what each asks
            for i in sorted(messages):  # each to its next anticipator frame, or to its end
                message = messages[i]
                while not isinstance(message, _Anticipate):
                    yield i, message
                    try:
                        message = cores[i].send(None)
                    except StopIteration:
                        del messages[i]
                        break
                else:
                    messages[i] = asks[i] = message
            if not asks:
                continue
            antis = [episodes[i].anticipator for i in asks]
            frames = [a.frame() for a in asks.values()]
            truths = [a.truth for a in asks.values()]
            if batch_step is not None:
                probs = batch_step(antis, frames, truths)  # type: ignore[arg-type]  # due: each has an anticipator
            else:
                probs = [a.step(f, t) for a, f, t in zip(antis, frames, truths)]  # type: ignore[union-attr]
            if len(probs) != len(asks):
                raise RuntimeError(f"batch_step answered {len(probs)} of {len(asks)} anticipators")
            for i, p in zip(asks, probs):
                messages[i] = cores[i].send(float(p))  # a DecisionStep: the core never ends on an answer
    finally:
        for core in cores:
            core.close()


def rollout(scenario: Scenario, seed: int | None = None, demand: Callable[[StepTruth], float] | None = None,
            brake: BrakeConfig | None = None, driver: Driver | None = None) -> list[StepTruth]:
    """Run one episode to its end and return the ground truth of every decision step (reset included).

    :param demand: brake demand per step, ``demand(truth) -> float`` [m/s²], from the latest truth; None = no
        intervention (the baseline)
    :param brake: actuator parameters (default ``BrakeConfig()``)
    """
    policy = None if demand is None else _Demand(demand)
    return [step.truth for step in episode_steps(scenario, seed, brake=brake, driver=driver, policy=policy)]
