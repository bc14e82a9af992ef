"""Training a learned braking policy with stable-baselines3 on :class:`policies.decision_env.BrakingDecisionEnv`.

:func:`train_policy` is what ``testbed train-policy`` does: ``envs`` decision environments (SB3's
``SubprocVecEnv``, one process each, or in this process with ``workers=1``: the same results), PPO or SAC seeded
by ``seed`` on one torch thread, a step callback (a progress bar), a periodic closed-loop evaluation that the
caller supplies (``testbed`` runs the policy snapshot on ``scenarios/val/`` through the runner), TensorBoard logs
when ``tensorboard`` is installed, and at the end the SB3 zip and its card (:func:`policies.learned.card_path`),
both written atomically.

The same config and seed give the same weights and the same evaluation results for any ``workers``; ``envs`` is
part of the recipe (it changes the rollouts), recorded in the card. SB3 zips hold wall-clock fields, so two zips
of one recipe differ in bytes, not in weights.

**Warm start** (``warm_start``, PPO): reinforcement learning from scratch finds one of two poles, never brake or
always brake (``bench/RESULTS-learned-braking.md``), because the reward of braking at the right moment is rare
under random exploration. So the policy can start as a hand-written one: :func:`collect_demonstrations` runs the
expert (e.g. ``warning-aeb`` at the anticipator's operating point) in the decision env, :func:`behaviour_clone`
fits PPO's action mean to the expert's demand and its value head to the demonstrations' discounted returns, and
sets the action noise to ``warm_std_ms2``; PPO then improves on it with the counterfactual reward. A brake demand
of 0 is fitted as :data:`NO_BRAKE_TARGET_MS2` (the env clips it to 0), so the warm policy's noise does not brake.

**Choosing the snapshot** (``max_false_activations``): of the evaluated snapshots (the warm start's included, at
step 0), the one with the most NCAP points among those with at most that many false activations on the
evaluation suites becomes the policy (:func:`choose_snapshot`); validation data only, never the test suites.
"""

from __future__ import annotations

import json
import math
import os
import random
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from envs.errors import InputError
from policies.decision_env import TRAINING_BRAKE, BrakingDecisionEnv, RewardConfig
from policies.learned import ALGORITHMS, CARD_VERSION, anticipator_identity, card_path
from policies.observation import ObservationSpec
from policies.registry import make_hand_written_policy
from policies.shield import Shield, beside_agent


@dataclass(frozen=True)
class TrainPolicyConfig:
    """How a learned braking policy is made (recorded in its card).

    :param suites: suite files or folders the training episodes are drawn from
    :param anticipator: anticipator spec, run online in every episode
    :param algo: ``ppo`` or ``sac``
    :param steps: environment steps (decision steps summed over all envs)
    :param seed: seeds the algorithm, the networks and every env's episode draws (env i: ``seed + i``)
    :param envs: parallel decision environments
    :param observation: what the policy observes
    :param reward: the counterfactual reward's weights
    :param n_steps: PPO's rollout length per env (its update every ``n_steps * envs`` steps)
    :param eval_every_steps: evaluate a snapshot every this many steps (0 = only at the end, if at all)
    :param warm_start: a hand-written braking policy spec the policy starts as (PPO only; None = from scratch)
    :param warm_start_episodes: episodes drawn for the warm start, in all rounds together
    :param warm_start_rounds: rounds of the warm start: the expert drives the first, the fitted policy the others
        (DAgger: the expert labels the states the policy reaches). 1 by default: an expert whose state the
        observation cannot show (``warning-aeb``'s latch and its release on the ground truth's threat) labels the
        fitted policy's states inconsistently (bench/RESULTS-learned-braking.md)
    :param warm_start_steps: behaviour cloning's gradient steps (minibatches drawn with replacement)
    :param warm_std_ms2: the warm policy's action noise (its Gaussian's std) [m/s²]
    :param max_false_activations: keep the evaluated snapshot with the most NCAP points among those with at most
        this many false activations (None = the last one)
    :param shield: the policy learns, and later runs, inside this shield (:mod:`policies.shield`); None = none.
        With a warm start its gate must be the expert.
    """

    suites: tuple[str, ...]
    anticipator: str = "ttc-oracle"
    algo: str = "ppo"
    steps: int = 10_000
    seed: int = 0
    envs: int = 2
    observation: ObservationSpec = field(default_factory=ObservationSpec)
    reward: RewardConfig = field(default_factory=RewardConfig)
    n_steps: int = 256
    eval_every_steps: int = 0
    warm_start: str | None = None
    warm_start_episodes: int = 200
    warm_start_rounds: int = 1
    warm_start_steps: int = 4000
    warm_std_ms2: float = 0.3
    max_false_activations: int | None = None
    shield: Shield | None = None

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise InputError(f"unknown algorithm {self.algo!r} (valid: {', '.join(ALGORITHMS)})", field="--algo")
        for name in ("steps", "envs", "n_steps"):
            if getattr(self, name) < 1:
                raise InputError(f"must be >= 1 (got {getattr(self, name)})", field=f"--{name.replace('_', '-')}")
        if self.eval_every_steps < 0:
            raise InputError(f"must be >= 0 (got {self.eval_every_steps})", field="--eval-every")
        if not self.suites:
            raise InputError("give at least one suite", field="--suites")
        if self.warm_start is not None and self.algo != "ppo":
            raise InputError(f"a warm start fits PPO's Gaussian policy (got --algo {self.algo})", field="--warm-start")
        if self.warm_start is not None:
            make_hand_written_policy(self.warm_start, "--warm-start")  # it parses and is not a learned one
        for name in ("warm_start_episodes", "warm_start_rounds", "warm_start_steps"):
            if getattr(self, name) < 1:
                raise InputError(f"must be >= 1 (got {getattr(self, name)})", field=f"--{name.replace('_', '-')}")
        if not 0.0 < self.warm_std_ms2 <= 5.0:
            raise InputError(f"must be in (0, 5] m/s² (got {self.warm_std_ms2})", field="--warm-std")
        beside_agent(self.shield, self.warm_start)  # a shield's gate is the warm start's expert, if both are given
        if self.max_false_activations is not None and self.max_false_activations < 0:
            raise InputError(f"must be >= 0 (got {self.max_false_activations})", field="--max-false-activations")


NO_BRAKE_TARGET_MS2 = -1.0
"""The action mean a warm start fits where the expert does not brake [m/s²]: below the Box, so the env's clip
makes it 0 and the warm policy's noise (``warm_std_ms2``) almost never brakes by chance."""
BC_BATCH = 256
"""Behaviour cloning's minibatch."""


@dataclass(frozen=True)
class Demonstrations:
    """An expert's decision steps: observations ``(N, obs)``, its brake demands ``(N,)`` [m/s²], the discounted
    returns from each step ``(N,)``, the number of episodes, and a summary for the card (steps, collisions,
    episodes and steps with braking)."""

    observations: np.ndarray
    demands: np.ndarray
    returns: np.ndarray
    episodes: int
    summary: dict[str, Any]


def collect_demonstrations(config: TrainPolicyConfig, gamma: float = 0.99, *, episodes: int | None = None,
                           act: Callable[[np.ndarray], float] | None = None, round_: int = 0) -> Demonstrations:
    """Run ``config.warm_start`` in the decision env for ``episodes`` (default ``config.warm_start_episodes``)
    episodes drawn (with replacement, seeded by ``config.seed`` and ``round_``) from the training suites. The agent
    sends the expert's demand, or ``act(observation)``'s when given (a DAgger round: the learner drives, the
    expert's demands are the labels)."""
    assert config.warm_start is not None  # the caller checks
    count = config.warm_start_episodes if episodes is None else episodes
    env = BrakingDecisionEnv(suites=config.suites, anticipator=config.anticipator, observation=config.observation,
                             reward=config.reward, expert=config.warm_start, shield=config.shield)
    obs_rows: list[np.ndarray] = []
    demands: list[float] = []
    returns: list[float] = []
    collided = braked = 0
    try:
        obs, info = env.reset(seed=config.seed + 1_000_003 * round_)
        for _ in range(count):
            rewards: list[float] = []
            done = False
            while not done:
                demand = info["expert_demand_ms2"]
                obs_rows.append(np.asarray(obs, dtype=np.float32))
                demands.append(demand)
                sent = demand if act is None else act(obs)
                obs, reward, terminated, truncated, info = env.step(np.array([sent], dtype=np.float32))
                rewards.append(float(reward))
                done = terminated or truncated
            collided += int(bool(info.get("collided")))
            braked += int(any(d > 0 for d in demands[len(demands) - len(rewards):]))
            backwards, g = [], 0.0
            for r in reversed(rewards):
                g = r + gamma * g
                backwards.append(g)
            returns.extend(reversed(backwards))
            obs, info = env.reset()
    finally:
        env.close()
    summary = {"episodes": count, "steps": len(demands), "collisions": collided, "episodes_braking": braked,
               "braking_steps": int(sum(d > 0 for d in demands))}
    return Demonstrations(np.stack(obs_rows), np.asarray(demands, dtype=np.float32),
                          np.asarray(returns, dtype=np.float32), count, summary)


def run_warm_start(model: Any, config: TrainPolicyConfig) -> dict[str, Any]:
    """The warm start (module docstring) in ``config.warm_start_rounds`` rounds over ``config.warm_start_episodes``
    episodes in all: the expert drives the first round's, the policy fitted so far (its mean action) each later
    round's, the expert labelling every step (DAgger), and the policy is fitted again to all of them after each
    round. Returns what the card records: each round's demonstrations and the last fit."""
    rounds = config.warm_start_rounds
    share = [config.warm_start_episodes // rounds + (r < config.warm_start_episodes % rounds) for r in range(rounds)]
    gamma = float(model.gamma)
    parts: list[Demonstrations] = []
    fit: dict[str, float] = {}
    for r in range(rounds):
        act = None if r == 0 else (lambda o: float(model.predict(o, deterministic=True)[0][0]))
        parts.append(collect_demonstrations(config, gamma, episodes=share[r], act=act, round_=r))
        demos = Demonstrations(np.concatenate([d.observations for d in parts]),
                               np.concatenate([d.demands for d in parts]),
                               np.concatenate([d.returns for d in parts]), sum(d.episodes for d in parts), {})
        fit = behaviour_clone(model, demos, config)
    return {"demonstrations": [d.summary for d in parts], "fit": fit}


def behaviour_clone(model: Any, demos: Demonstrations, config: TrainPolicyConfig) -> dict[str, float]:
    """Fit PPO's policy to the demonstrations (module docstring): the action mean to the expert's demand (0 as
    :data:`NO_BRAKE_TARGET_MS2`), the value head to the discounted returns, by ``warm_start_steps`` Adam steps on
    seeded minibatches; then the action noise to ``config.warm_std_ms2``. The loss is unweighted: balancing the
    rare braking steps made the fit brake where the expert does not. Returns the final losses and how often the
    fitted mean brakes exactly when the expert does (``agreement``; on the expert's braking and its other steps
    apart)."""
    import torch

    policy = model.policy
    obs = torch.as_tensor(demos.observations)
    target = torch.as_tensor(np.where(demos.demands > 0, demos.demands, NO_BRAKE_TARGET_MS2)).reshape(-1, 1)
    value_target = torch.as_tensor(demos.returns).reshape(-1, 1)
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(config.seed)
    policy.set_training_mode(True)

    def heads(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        latent_pi, latent_vf = policy.mlp_extractor(policy.extract_features(x))
        return policy.action_net(latent_pi), policy.value_net(latent_vf)

    action_loss = value_loss = math.nan
    for _ in range(config.warm_start_steps):
        batch = torch.randint(len(obs), (BC_BATCH,), generator=generator)
        mean, value = heads(obs[batch])
        a_loss = torch.nn.functional.mse_loss(mean, target[batch])
        v_loss = torch.nn.functional.mse_loss(value, value_target[batch])
        optimizer.zero_grad()
        (a_loss + 0.5 * v_loss).backward()
        optimizer.step()
        action_loss, value_loss = a_loss.item(), v_loss.item()
    policy.set_training_mode(False)
    with torch.no_grad():
        policy.log_std.fill_(math.log(config.warm_std_ms2))
        mean, _ = heads(obs)
    fitted, expert = (mean.reshape(-1) > 0).numpy(), demos.demands > 0
    agree = fitted == expert
    return {"action_mse": action_loss, "value_mse": value_loss, "agreement": float(agree.mean()),
            "agreement_braking": float(agree[expert].mean()) if expert.any() else 1.0,
            "agreement_not_braking": float(agree[~expert].mean()) if (~expert).any() else 1.0}


def choose_snapshot(evaluations: Sequence[dict[str, Any]], max_false_activations: int) -> dict[str, Any] | None:
    """The evaluation with the most NCAP points among those with at most ``max_false_activations`` false
    activations (ties: the earlier step), or None when none qualifies."""
    fit = [e for e in evaluations if e["false_activations"] <= max_false_activations]
    return max(fit, key=lambda e: (e["ncap_points"], -e["step"]), default=None)


Evaluate = Callable[[Path, int], dict[str, Any]]
"""``evaluate(policy_zip, step) -> summary``: a closed-loop evaluation of a snapshot (its card beside it)."""


def hyperparameters(config: TrainPolicyConfig) -> dict[str, Any]:
    """The algorithm's keyword arguments (small networks; SAC starts learning after a tenth of the steps)."""
    net = {"net_arch": [64, 64]}
    if config.algo == "ppo":
        rollout = config.n_steps * config.envs
        return {"n_steps": config.n_steps, "batch_size": min(64, rollout), "n_epochs": 5, "learning_rate": 3e-4,
                "gamma": 0.99, "gae_lambda": 0.95, "ent_coef": 0.0, "policy_kwargs": net}
    return {"buffer_size": 100_000, "learning_starts": min(1000, max(config.steps // 10, 64)), "batch_size": 128,
            "learning_rate": 3e-4, "gamma": 0.99, "train_freq": 1, "gradient_steps": 1, "policy_kwargs": net}


def _make_env(config: TrainPolicyConfig) -> BrakingDecisionEnv:
    """One decision environment (called in the env's own process)."""
    import torch

    torch.set_num_threads(1)  # a learned anticipator in each env process: one thread each
    return BrakingDecisionEnv(suites=config.suites, anticipator=config.anticipator, observation=config.observation,
                              reward=config.reward, shield=config.shield)


def make_vec_env(config: TrainPolicyConfig, workers: int) -> Any:
    """``config.envs`` decision environments: ``SubprocVecEnv`` when ``workers > 1``, else in this process."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    fns: Sequence[Callable[[], Any]] = [partial(_make_env, config) for _ in range(config.envs)]
    vec = SubprocVecEnv(list(fns)) if workers > 1 and config.envs > 1 else DummyVecEnv(list(fns))
    return VecMonitor(vec)


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def save_policy(model: Any, out: Path, card: dict[str, Any]) -> dict[str, Any]:
    """Write the SB3 zip and its card atomically; the card gets the zip's sha256. Returns the card."""
    from model.checkpoint import file_sha256

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp.zip")
    model.save(str(tmp))
    os.replace(tmp, out)
    card = {**card, "policy_sha256": file_sha256(out)}
    _atomic_write_text(card_path(out), json.dumps(card, indent=2, sort_keys=True) + "\n")
    return card


def base_card(config: TrainPolicyConfig) -> dict[str, Any]:
    """The card's fields known before training: how the policy is made."""
    import stable_baselines3
    import torch

    from envs.suite import load_suites

    suites = load_suites(list(config.suites))
    return {
        "card_version": CARD_VERSION,
        "algo": config.algo,
        "observation": config.observation.to_dict(),
        "observation_fields": list(config.observation.fields()),
        "ground_truth": config.observation.ground_truth,
        "anticipator": anticipator_identity(config.anticipator),
        "seed": config.seed,
        "steps": config.steps,
        "envs": config.envs,
        "reward": asdict(config.reward),
        "brake": {"latency_s": TRAINING_BRAKE.latency_s, "jerk_ms3": TRAINING_BRAKE.jerk_ms3},
        "hyperparameters": hyperparameters(config),
        "warm_start": None if config.warm_start is None else {
            "expert": config.warm_start, "episodes": config.warm_start_episodes, "rounds": config.warm_start_rounds,
            "gradient_steps": config.warm_start_steps,
            "std_ms2": config.warm_std_ms2},
        "max_false_activations": config.max_false_activations,
        "shield": None if config.shield is None else config.shield.to_dict(),
        "suites": [{"suite": s.suite, "file": str(getattr(s, "path", "") or ""),
                    "scenarios": [sc.content_hash() for sc in s.scenarios]} for s in suites],
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
    }


def train_policy(config: TrainPolicyConfig, out: Path, *, workers: int = 1,
                 on_step: Callable[[int], None] | None = None, evaluate: Evaluate | None = None,
                 tensorboard_dir: Path | None = None) -> dict[str, Any]:
    """Train, evaluate snapshots, save ``out`` (the SB3 zip) and its card; returns the card.

    :param workers: > 1 runs the envs in subprocesses (results identical to 1)
    :param on_step: called with the number of steps done, after every env step
    :param evaluate: closed-loop evaluation of a snapshot; called every ``eval_every_steps`` and at the end
    :param tensorboard_dir: SB3's TensorBoard logs (only if ``tensorboard`` is installed)
    """
    import stable_baselines3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    out = Path(out)
    if out.suffix != ".zip":
        raise InputError("the policy file must end in .zip", file=str(out), field="--out")
    torch.set_num_threads(1)
    card = base_card(config)
    evaluations: list[dict[str, Any]] = []
    snapshots = out.with_name(out.stem + ".evals")

    def run_evaluation(model: Any, step: int) -> None:
        """Save a snapshot and evaluate it; the global generators (which SB3 samples from) are restored after,
        so evaluating does not change the training."""
        assert evaluate is not None
        state = (random.getstate(), np.random.get_state(), torch.get_rng_state())
        snapshot = snapshots / f"step-{step:09d}.zip"
        save_policy(model, snapshot, {**card, "steps": step})
        evaluations.append({"step": step, **evaluate(snapshot, step)})
        _atomic_write_text(snapshots / "evaluations.json", json.dumps(evaluations, indent=2) + "\n")
        random.setstate(state[0])
        np.random.set_state(state[1])
        torch.set_rng_state(state[2])

    class Progress(BaseCallback):
        """Reports steps and evaluates a snapshot every ``eval_every_steps``."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = config.eval_every_steps

        def _on_step(self) -> bool:
            if on_step is not None:
                on_step(self.num_timesteps)
            every = config.eval_every_steps
            if evaluate is not None and every and self.next_eval <= self.num_timesteps < config.steps:
                run_evaluation(self.model, self.num_timesteps)
                while self.next_eval <= self.num_timesteps:
                    self.next_eval += every
            return True

    vec = make_vec_env(config, workers)
    try:
        cls = getattr(stable_baselines3, ALGORITHMS[config.algo])
        tb = str(tensorboard_dir) if tensorboard_dir is not None and _has_tensorboard() else None
        model = cls("MlpPolicy", vec, seed=config.seed, device="cpu", verbose=0, tensorboard_log=tb,
                    **hyperparameters(config))
        if tb is None:  # SB3's default logger makes an empty SB3-<time> folder in the temp dir on every learn()
            model.set_logger(Logger(folder=None, output_formats=[]))
        if config.warm_start is not None:
            card["warm_start"].update(run_warm_start(model, config))
            if evaluate is not None:
                run_evaluation(model, 0)
        model.learn(total_timesteps=config.steps, callback=Progress(), progress_bar=False)
        if evaluate is not None:
            run_evaluation(model, model.num_timesteps)
        card["trained_steps"] = int(model.num_timesteps)
        card["evaluations"] = evaluations
        card["tensorboard"] = tb
        card["chosen_step"] = None
        if config.max_false_activations is not None and evaluations:
            chosen = choose_snapshot(evaluations, config.max_false_activations)
            if chosen is not None:
                card["chosen_step"] = chosen["step"]
                if chosen["step"] != model.num_timesteps:
                    model = cls.load(str(snapshots / f"step-{chosen['step']:09d}.zip"), device="cpu")
        return save_policy(model, out, card)
    finally:
        vec.close()


def _has_tensorboard() -> bool:
    import importlib.util

    return importlib.util.find_spec("tensorboard") is not None
