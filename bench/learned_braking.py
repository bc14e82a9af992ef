"""A learned braking policy against a val-tuned ``warning-aeb`` and ``staged``, on the demo suite and scenarios/test/.

    .venv/bin/python bench/learned_braking.py [--steps 200000] [--algo ppo] [--anticipator objects] [--workers N]
        [--suites scenarios/train] [--warm-start warning-aeb] [--warm-start-episodes 300] [--warm-std 0.3]
        [--probability logit]
        [--reward KEY=VALUE,...] [--shield warning-aeb [--shield-cap A] [--shield-floor]]
        [--eval-every N --max-false-activations N]  # as testbed train-policy (evaluated on scenarios/val/)
        [--policy out/bench-learned/policy.zip]   # skip training: evaluate this policy
        [--no-tune]                                # warning-aeb at the checkpoint's stored (val-chosen) point
        [--sets demo test]                         # which evaluation sets

1. Trains (``policies.training.train_policy``, as ``testbed train-policy``) on ``scenarios/train/`` with the shipped
   anticipator, no ground truth, timing the training against the issue's 30-minute budget.
2. Tunes ``warning-aeb``'s threshold, debounce and latch closed-loop on ``scenarios/val/``
   (``testbed.selection.select_operating_point``, the recipe ``make model`` uses; never on demo or test).
3. Runs the learned policy, the tuned ``warning-aeb`` and ``staged`` (at the same point) on ``scenarios/demo.yaml``
   and ``scenarios/test/``: avoidance, mean impact-speed reduction, NCAP points, false activations (>= 0.25 g in
   baseline-safe episodes), mean and peak deceleration; the learned/tuned ratios, measured in this process. A
   fourth row, the tuned ``warning-aeb`` braking at the brake system's limit (``decel_ms2`` = 9.81 instead of 8),
   says how much of a learned policy's gain harder braking alone would buy.

Writes ``OUT/comparison.json`` and every run's results under ``OUT``. Target of issue 15: more NCAP points than the
tuned ``warning-aeb`` with no more false activations, from a training that fits in 30 minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

from model.registry import OBJECTS_CHECKPOINT, OBJECTS_NAME  # noqa: E402
from policies.decision_env import RewardConfig  # noqa: E402
from policies.observation import ObservationSpec  # noqa: E402
from policies.shield import DEFAULT_CAP_MS2, Shield  # noqa: E402
from policies.training import TrainPolicyConfig, train_policy  # noqa: E402
from testbed.policy_eval import evaluate_policy  # noqa: E402

BUDGET_S = 30 * 60
BRAKE_LIMIT_MS2 = 9.81
"""The brake system's own limit (``envs.brake.BrakeConfig.max_decel_ms2``) [m/s²]: the reference row's demand."""
EVAL_SETS = {"demo": ["scenarios/demo.yaml"], "test": ["scenarios/test"]}
COLUMNS = ("avoided", "baseline_collisions", "impact_speed_reduction_ms", "ncap_points", "ncap_max", "false_activations",
           "baseline_safe", "mean_peak_decel_ms2", "peak_decel_ms2")


def checkpoint_of(anticipator: str) -> Path:
    if anticipator == OBJECTS_NAME:
        return OBJECTS_CHECKPOINT
    name, _, rest = anticipator.partition(":")
    if name != "model":
        raise SystemExit("--anticipator must be objects or model:<checkpoint> (its operating point is tuned on val)")
    return Path(rest.split(",")[0])


def tuned_point(anticipator: str, out: Path, workers: int, tune: bool) -> tuple[str, str, dict]:
    """(warning-aeb spec, anticipator spec, evidence) at the operating point chosen on scenarios/val/."""
    from model.anticipator import OperatingPoint
    from model.checkpoint import read_metadata
    from testbed.selection import SelectionGrid, anticipator_spec, policy_spec, select_operating_point

    ckpt = checkpoint_of(anticipator)
    meta = read_metadata(ckpt)
    readout = meta.get("readout") or "accident"
    if not tune:
        p = meta.get("operating_point") or {}
        point = OperatingPoint(float(p.get("threshold", 0.5)), int(p.get("k", 1)), int(p.get("n", 1)),
                               float(p.get("hold_s", 0.0)))
        return policy_spec(point), anticipator_spec(ckpt, readout), {"stored": p, "readout": readout}
    sel = select_operating_point(ckpt, ["scenarios/val"], out / "tune", SelectionGrid(readouts=(readout,)), workers)
    return policy_spec(sel.point), anticipator_spec(ckpt, sel.readout), sel.to_dict()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--algo", default="ppo", choices=("ppo", "sac"))
    parser.add_argument("--anticipator", default="objects")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--suites", nargs="+", default=["scenarios/train"], help="training suites")
    parser.add_argument("--warm-start", default=None, help="PPO starts as this hand-written policy (e.g. warning-aeb)")
    parser.add_argument("--warm-start-episodes", type=int, default=300)
    parser.add_argument("--warm-std", type=float, default=0.3, help="the warm policy's action noise [m/s²]")
    parser.add_argument("--shield", default=None, help="train and run inside a shield with this gate (warning-aeb)")
    parser.add_argument("--shield-cap", type=float, default=DEFAULT_CAP_MS2)
    parser.add_argument("--shield-floor", action="store_true", help="the gate's demand is a floor while it brakes")
    parser.add_argument("--probability", default="linear", choices=("linear", "logit"))
    parser.add_argument("--reward", default="", help="reward weights KEY=VALUE,...")
    parser.add_argument("--eval-every", type=int, default=0, help="evaluate a snapshot on scenarios/val/ every N steps")
    parser.add_argument("--max-false-activations", type=int, default=None,
                        help="keep the val snapshot with the most NCAP points within this many false activations")
    parser.add_argument("--policy", type=Path, default=None, help="evaluate this trained policy instead of training")
    parser.add_argument("--no-tune", action="store_true", help="warning-aeb at the checkpoint's stored point")
    parser.add_argument("--sets", nargs="+", default=list(EVAL_SETS), choices=list(EVAL_SETS),
                        help="evaluation sets (default: demo and test)")
    parser.add_argument("--out", type=Path, default=Path("out/bench-learned"))
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    cache = out / "baselines"
    doc: dict = {"anticipator": args.anticipator, "ground_truth": False}

    policy_zip = args.policy or out / "policy.zip"
    if args.policy is None:
        config = TrainPolicyConfig(suites=tuple(args.suites), anticipator=args.anticipator, algo=args.algo,
                                   steps=args.steps, seed=args.seed, envs=args.envs,
                                   observation=ObservationSpec(probability=args.probability),
                                   reward=RewardConfig.parse(args.reward), eval_every_steps=args.eval_every,
                                   warm_start=args.warm_start, warm_start_episodes=args.warm_start_episodes,
                                   warm_std_ms2=args.warm_std,
                                   max_false_activations=args.max_false_activations,
                                   shield=None if args.shield is None else Shield(args.shield, args.shield_cap,
                                                                                  args.shield_floor))

        def evaluate(snapshot: Path, step: int) -> dict:
            return evaluate_policy(["scenarios/val"], f"sb3:{snapshot}", args.anticipator, snapshot.with_suffix(""),
                                   workers=args.workers, cache_dir=cache)

        start = time.perf_counter()
        wants_eval = args.eval_every or args.max_false_activations is not None
        card = train_policy(config, policy_zip, workers=args.workers, evaluate=evaluate if wants_eval else None)
        train_s = time.perf_counter() - start
        doc["training"] = {"steps": card["trained_steps"], "wall_s": train_s, "budget_s": BUDGET_S,
                           "budget_ratio": train_s / BUDGET_S, "envs": args.envs, "workers": args.workers,
                           "policy_sha256": card["policy_sha256"]}
        print(f"trained {card['trained_steps']} steps in {train_s / 60:.1f} min ({train_s / BUDGET_S:.2f} of the "
              "30-minute budget)", flush=True)

    aeb, aeb_anticipator, evidence = tuned_point(args.anticipator, out, args.workers, not args.no_tune)
    doc["warning_aeb"] = {"policy": aeb, "anticipator": aeb_anticipator, "selection": evidence}
    staged = aeb.replace("warning-aeb", "staged", 1)
    contenders = {"learned": (f"sb3:{policy_zip}", args.anticipator), "warning-aeb (val-tuned)": (aeb, aeb_anticipator),
                  "staged": (staged, aeb_anticipator),
                  f"warning-aeb at {BRAKE_LIMIT_MS2} m/s²": (f"{aeb},decel_ms2={BRAKE_LIMIT_MS2}", aeb_anticipator)}
    folders = dict(zip(contenders, ("learned", "warning-aeb", "staged", "warning-aeb-limit")))
    doc["results"] = {}
    for set_name in args.sets:
        suites = EVAL_SETS[set_name]
        for label, (policy, anticipator) in contenders.items():
            run_out = out / set_name / folders[label]
            doc["results"].setdefault(set_name, {})[label] = {
                "policy": policy, "anticipator": anticipator,
                **evaluate_policy(suites, policy, anticipator, run_out, workers=args.workers, cache_dir=cache)}
    (out / "comparison.json").write_text(json.dumps(doc, indent=2) + "\n")

    for set_name, rows in doc["results"].items():
        print(f"\n{set_name}: " + " | ".join(COLUMNS))
        for label, m in rows.items():
            print(f"  {label:24s} " + " | ".join(f"{m[c]:.2f}" if isinstance(m[c], float) else str(m[c]) for c in COLUMNS))
        learned, tuned = rows["learned"], rows["warning-aeb (val-tuned)"]
        ratio = learned["ncap_points"] / tuned["ncap_points"] if tuned["ncap_points"] else float("nan")
        met = learned["ncap_points"] > tuned["ncap_points"] and learned["false_activations"] <= tuned["false_activations"]
        print(f"  learned / tuned warning-aeb NCAP points: {ratio:.2f}; false activations {learned['false_activations']} "
              f"vs {tuned['false_activations']}: target {'met' if met else 'NOT met'}")
    print(f"\nwrote {out / 'comparison.json'}")


if __name__ == "__main__":
    main()
