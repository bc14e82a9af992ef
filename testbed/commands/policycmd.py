"""CLI command ``train-policy``: a learned braking policy (stable-baselines3) on the anticipator's warnings."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from testbed.commands.run import DEFAULT_CACHE

TRAIN_POLICY_HELP = """Train a braking policy with stable-baselines3 on the braking decision (testbed/BrakingDecision-v0).

Each step the policy observes what a vehicle would have: the anticipator's probability over the last --history
decision steps, the ego's speed and acceleration and the brake level (plus --sensor objects: the object-list
sensor's nearest reading ahead). Ground-truth gap and TTC only with --ground-truth, which is recorded in the
policy's card and in every run's results. Its action is a brake demand in [0, 10] m/s². The reward is
counterfactual against each episode's baseline (policies/decision_env.py): a collision costs by its impact speed,
braking in a baseline-safe episode by its deceleration (0.25 g scale) plus once for reaching 0.25 g (a false
activation), jerk and stopping far short a little.

Episodes are drawn from --suites with the anticipator running online, through the same episode loop as testbed
run. --envs environments run in subprocesses (SB3 SubprocVecEnv) when --workers > 1: the same weights for any
--workers. Every --eval-every steps, and at the end, a snapshot runs closed-loop on --eval-suites (OUT.evals/).

Writes OUT (the SB3 zip) and beside it OUT.json, the card: observation spec, anticipator spec and checkpoint
digest, ground-truth flag, seed, reward, evaluations, the zip's sha256. Run it like any other policy:

  testbed train-policy --algo ppo --suites scenarios/train/ --anticipator objects --steps 200000 --out out/ppo.zip

  testbed run scenarios/demo.yaml --policy sb3:out/ppo.zip --anticipator objects --out out/ppo-demo

A run refuses, with one line, an anticipator other than the training's. TensorBoard logs go to OUT.tb/ when
tensorboard is installed.

From scratch, PPO and SAC tend to find one of two poles, never brake or always brake. --warm-start SPEC starts PPO
as a hand-written policy instead: the expert (e.g. warning-aeb, at the anticipator's operating point) drives
--warm-start-episodes training episodes, PPO's policy is fitted to its demands and its value head to their returns,
then PPO improves on it. --max-false-activations N keeps, of the snapshots evaluated on --eval-suites (the warm
start's at step 0 included), the one with the most NCAP points among those with at most N false activations.
--reward KEY=VALUE,... sets the reward's weights (policies/decision_env.py RewardConfig), recorded in the card:

  testbed train-policy --suites scenarios/train/ --anticipator objects --warm-start warning-aeb --steps 150000 \
      --eval-every 25000 --max-false-activations 0 --reward false_activation_cost=20 --out out/ppo-warm.zip

--shield SPEC trains, and runs, the policy inside a shield (policies/shield.py): the hand-written gate policy SPEC
(the warm start's expert, when there is one) decides beside it, and the learned demand reaches the brake only while
the gate brakes. Until the gate fires the run is the gate's own, so the policy has at most the gate's false
activations; it learns how to brake once the gate has fired. --shield-cap A (below 0.25 g) allows gentle
pre-braking before that, at the price of that bound. --shield-floor makes the gate's demand a floor while it brakes:
the policy can only add braking to the gate's (harder once it has fired), never release it early. Recorded in the
card; `--policy sb3:out/ppo.zip,shield=none` runs the policy without it, for a comparison.
"""


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def train_policy_cmd(
    suites: list[Path] = typer.Option(..., "--suites", help="Training suites (files or folders; repeat the option).",
                                      show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="The policy zip to write (its card: OUT with .json).",
                             show_default=False),
    algo: str = typer.Option("ppo", "--algo", help="ppo or sac."),
    anticipator: str = typer.Option("objects", "--anticipator", "-a", help="Anticipator spec, run online."),
    steps: int = typer.Option(100_000, "--steps", help="Environment steps in total."),
    seed: int = typer.Option(0, "--seed", help="Seeds the algorithm, the networks and the episode draws."),
    envs: int = typer.Option(_cores(), "--envs", help="Parallel environments (part of the recipe: changes the "
                             "rollouts; default: the available cores)."),
    workers: int = typer.Option(_cores(), "--workers", "-j",
                                help="> 1: the environments in subprocesses; also the evaluation's workers."),
    history: int = typer.Option(10, "--history", help="Decision steps of probability history observed."),
    probability: str = typer.Option("linear", "--probability", help="The history as probabilities (linear) or "
                                    "as log-odds (logit), which spread the values near 1 where thresholds lie."),
    sensor: Optional[str] = typer.Option(None, "--sensor", help="A named sensor added to the observation: objects."),
    ground_truth: bool = typer.Option(False, "--ground-truth",
                                      help="Observe the simulator's gap and TTC (recorded with the policy)."),
    n_steps: int = typer.Option(256, "--n-steps", help="PPO: rollout steps per environment between updates."),
    eval_suites: list[Path] = typer.Option([Path("scenarios/val")], "--eval-suites",
                                           help="Closed-loop evaluation suites (repeat the option)."),
    eval_every: int = typer.Option(0, "--eval-every", help="Evaluate a snapshot every N steps (0: at the end only)."),
    no_eval: bool = typer.Option(False, "--no-eval", help="No closed-loop evaluation."),
    cache: Path = typer.Option(DEFAULT_CACHE, "--cache", help="Baseline cache folder of the evaluations."),
    warm_start: Optional[str] = typer.Option(None, "--warm-start", help="PPO starts as this hand-written braking "
                                             "policy (e.g. warning-aeb), fitted to its demands."),
    warm_start_episodes: int = typer.Option(200, "--warm-start-episodes",
                                            help="Episodes of the warm start, all rounds together."),
    warm_start_rounds: int = typer.Option(1, "--warm-start-rounds", help="Warm-start rounds: the expert drives the "
                                          "first, the fitted policy the others, the expert labelling (DAgger)."),
    warm_std: float = typer.Option(0.3, "--warm-std", help="The warm policy's action noise [m/s²]."),
    max_false_activations: Optional[int] = typer.Option(
        None, "--max-false-activations", help="Keep the evaluated snapshot with the most NCAP points among those "
        "with at most N false activations (default: the last)."),
    reward: str = typer.Option("", "--reward", help="Reward weights KEY=VALUE,... (RewardConfig's fields)."),
    shield: Optional[str] = typer.Option(None, "--shield", help="Train and run inside a shield whose gate is this "
                                         "hand-written policy (e.g. warning-aeb; with --warm-start, its expert)."),
    shield_cap: Optional[float] = typer.Option(None, "--shield-cap", help="The shield's demand cap while its gate "
                                               "does not brake [m/s², below 0.25 g = 2.4525; default 0: none].",
                                               show_default=False),
    shield_floor: bool = typer.Option(False, "--shield-floor", help="While the gate brakes, brake at least as hard "
                                      "as it does: the policy learns only how much to add."),
) -> None:
    """``testbed train-policy`` (its help is :data:`TRAIN_POLICY_HELP`)."""
    # SB3 and torch load only when the command runs
    from policies.decision_env import RewardConfig
    from policies.observation import ObservationSpec
    from policies.shield import DEFAULT_CAP_MS2, Shield
    from policies.training import TrainPolicyConfig, train_policy
    from testbed.policy_eval import evaluate_policy
    from testbed.pool import check_workers

    check_workers(workers)
    if shield is None and (shield_cap is not None or shield_floor):
        from envs.errors import InputError

        raise InputError("needs --shield (the gate it applies to)", field="--shield-cap" if shield_cap is not None
                         else "--shield-floor")
    config = TrainPolicyConfig(suites=tuple(str(s) for s in suites), anticipator=anticipator, algo=algo, steps=steps,
                               seed=seed, envs=envs, observation=ObservationSpec(history, sensor, ground_truth, probability),
                               reward=RewardConfig.parse(reward), n_steps=n_steps, eval_every_steps=eval_every,
                               warm_start=warm_start, warm_start_episodes=warm_start_episodes,
                               warm_start_rounds=warm_start_rounds, warm_std_ms2=warm_std,
                               max_false_activations=max_false_activations,
                               shield=None if shield is None else Shield(
                                   shield, DEFAULT_CAP_MS2 if shield_cap is None else shield_cap, shield_floor))
    if max_false_activations is not None and no_eval:
        from envs.errors import InputError

        raise InputError("chooses among evaluated snapshots: drop --no-eval", field="--max-false-activations")
    console = Console(stderr=True)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TimeRemainingColumn(), TextColumn("{task.fields[note]}"))
    with Progress(*columns, console=console) as bar:
        task = bar.add_task(f"{algo} steps", total=steps, note="")

        def evaluate(snapshot: Path, step: int) -> dict:
            bar.update(task, note=f"evaluating step {step}")
            metrics = evaluate_policy([str(s) for s in eval_suites], f"sb3:{snapshot}", anticipator,
                                      snapshot.with_suffix(""), workers=workers, cache_dir=cache)
            bar.console.print(f"step {step}: avoided {metrics['avoided']}/{metrics['baseline_collisions']}, NCAP "
                              f"{metrics['ncap_points']:g}/{metrics['ncap_max']:g}, false activations "
                              f"{metrics['false_activations']}/{metrics['baseline_safe']}")
            bar.update(task, note="")
            return metrics

        card = train_policy(config, out, workers=workers, on_step=lambda n: bar.update(task, completed=min(n, steps)),
                            evaluate=None if no_eval else evaluate, tensorboard_dir=out.with_name(out.stem + ".tb"))
    if card.get("chosen_step") is not None:
        console.print(f"kept the snapshot of step {card['chosen_step']} (most NCAP points with at most "
                      f"{max_false_activations} false activations on {', '.join(map(str, eval_suites))})")
    elif max_false_activations is not None:
        console.print(f"no snapshot had at most {max_false_activations} false activations: kept the last one")
    console.print(f"wrote {out} and {out.with_suffix('.json')} (sha256 {card['policy_sha256'][:12]}…, "
                  f"{card['trained_steps']} steps, ground truth {'on' if card['ground_truth'] else 'off'}"
                  + ("" if card["tensorboard"] else "; no TensorBoard logs: tensorboard is not installed") + ")")


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.command("train-policy", help=TRAIN_POLICY_HELP)(train_policy_cmd)
