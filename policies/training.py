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
"""

from __future__ import annotations

import json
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
                              reward=config.reward)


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
        model.learn(total_timesteps=config.steps, callback=Progress(), progress_bar=False)
        if evaluate is not None:
            run_evaluation(model, model.num_timesteps)
        card["trained_steps"] = int(model.num_timesteps)
        card["evaluations"] = evaluations
        card["tensorboard"] = tb
        return save_policy(model, out, card)
    finally:
        vec.close()


def _has_tensorboard() -> bool:
    import importlib.util

    return importlib.util.find_spec("tensorboard") is not None
