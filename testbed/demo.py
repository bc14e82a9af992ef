"""``testbed demo`` / ``make demo``: the main job end to end on the default regression suite.

The shipped checkpoint (``model/checkpoints/default/model.safetensors``) drives ``warning-aeb`` over
``scenarios/demo.yaml``; the same suite runs with the perception-free ``objects`` reference
(``model/checkpoints/objects/``), with ``ttc-aeb`` (the reference AEB on perfect state) and with ``none`` (the
model's warnings, no braking: open-loop warning lead and false warnings). Each run writes the closed-loop
outputs (``results.json``, ``junit.xml``, episode logs, ``report.html``) under ``OUT/<run>/``; ``OUT/comparison.json``
holds the side-by-side numbers and ``OUT/warning.mp4`` the dashcam of the model's earliest warning in a crash
scenario, captioned with P(accident) and the warning state. Baselines are simulated once and shared (``OUT/baselines``).
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rich.table import Table

from envs.errors import InputError
from envs.suite import Suite, load_suite
from testbed.pool import Executor

DEMO_SUITE = Path("scenarios/demo.yaml")
DEFAULT_CHECKPOINT = Path("model/checkpoints/default/model.safetensors")
OBJECTS_CHECKPOINT = Path("model/checkpoints/objects/model.safetensors")
QUICK_SCENARIOS = ("ccrs-50kmh", "fa-queue-stop")
"""The two scenarios of ``--quick``: one crash, one look-alike."""


@dataclass(frozen=True)
class DemoRun:
    """One of the demo's runs: output folder name, policy spec, anticipator spec."""

    name: str
    policy: str
    anticipator: str


def demo_runs(checkpoint: str | Path, objects: str | Path | None = OBJECTS_CHECKPOINT) -> list[DemoRun]:
    """The model with ``warning-aeb``, the perception-free ``objects`` reference with ``warning-aeb`` (when its
    checkpoint exists), the reference ``ttc-aeb``, and the model's warnings without braking."""
    model = f"model:{checkpoint}"
    runs = [DemoRun("model", "warning-aeb", model)]
    if objects is not None and Path(objects).is_file():
        runs.append(DemoRun("objects", "warning-aeb", f"model:{objects}"))
    return [*runs, DemoRun("ttc-aeb", "ttc-aeb", "ttc-oracle"), DemoRun("none", "none", model)]


def demo_suite(path: str | Path = DEMO_SUITE, quick: bool = False):
    """The demo suite, or its two ``--quick`` scenarios."""
    suite = load_suite(path)
    if not quick:
        return suite
    missing = [s for s in QUICK_SCENARIOS if s not in suite.ids]
    if missing:
        raise InputError(f"--quick needs scenarios {', '.join(missing)}", file=str(path), field="scenarios")
    return Suite(suite.suite, suite.description, suite.path, [suite.get(s) for s in QUICK_SCENARIOS])


WARMUP_S = 1.0
"""A warning within this long after reset reacts to the starting scene, not to a developing threat [s]."""


def _pick_warning_episode(doc: dict) -> dict | None:
    """The model run's crash episode with the longest warning lead, preferring warnings raised after ``WARMUP_S``
    (ties: suite order)."""
    warned = [e for e in doc["episodes"] if e.get("status") == "ok" and e["baseline"]["collision"]
              and e.get("warning_lead_s") is not None]
    late = [e for e in warned if e["first_warning_time_s"] >= WARMUP_S]
    return max(late or warned, key=lambda e: e["warning_lead_s"]) if warned else None


def warning_video(suite: Suite, episode: dict, run: DemoRun, path: Path) -> Path:
    """Re-simulate one episode of ``run`` with the dashcam on; caption each frame with P(accident) and the warning."""
    # the renderer and the model stack load here, after run_demo has set OMP_NUM_THREADS for torch
    from envs.camera import caption, write_video
    from envs.loop import episode_steps
    from model.registry import make_anticipator  # the model loads torch: only for the demo's video
    from policies import make_policy

    scenario = suite.get(episode["scenario_id"])
    policy = make_policy(run.policy)
    anticipator = make_anticipator(run.anticipator)
    frames = []
    for step in episode_steps(scenario, episode["seed"], brake=policy.brake_config(), anticipator=anticipator,
                              policy=policy):
        text = (f"{scenario.id}  t={step.truth.time_s:4.2f}s  P={step.probability:.2f}"
                + ("  WARNING" if step.warning else ""))
        frames.append(caption(step.frame(), text))
    return write_video(path, frames, fps=scenario.fps)


def comparison(docs: dict[str, dict], suite_id: str) -> dict:
    """Per family and overall, per run: avoidance, false warnings, warning lead (mean, p10), NCAP points."""
    out: dict[str, dict] = {}
    for name, doc in docs.items():
        suite = doc["summary"]["suites"][suite_id]
        groups = {**suite["families"], "all": suite}
        for family, s in groups.items():
            out.setdefault(family, {})[name] = {
                "episodes": s["episodes"], "passed": s["passed"], "errors": s["errors"],
                "avoided": s["avoided"], "baseline_collisions": s["baseline_collisions"],
                "avoidance_rate": s["avoidance_rate"], "false_warnings": s["false_warnings"],
                "baseline_safe": s["baseline_safe"], "false_warning_rate": s["false_warning_rate"],
                "warning_lead_mean_s": s["warning_lead_s"]["mean"], "warning_lead_p10_s": s["warning_lead_s"]["p10"],
                "ncap_points": s["ncap_points"]["sum"], "ncap_max": s["ncap_points"]["max"],
            }
    return out


def comparison_table(table_data: dict, runs: list[str]) -> Table:
    """The comparison as a rich table: one row per family, one column group per run."""
    def pct(v: float | None) -> str:
        return "–" if v is None else f"{100 * v:.0f}%"

    def sec(v: float | None) -> str:
        return "–" if v is None else f"{v:.2f}"

    table = Table(title="demo: avoided | false warnings | warning lead mean / p10 [s] | NCAP points", title_justify="left")
    table.add_column("family")
    for run in runs:
        table.add_column(run, justify="right")
    for family, per_run in table_data.items():
        cells = []
        for run in runs:
            s = per_run[run]
            parts = []
            if s["baseline_collisions"]:
                parts.append(f"{s['avoided']}/{s['baseline_collisions']} avoided")
                parts.append(f"lead {sec(s['warning_lead_mean_s'])}/{sec(s['warning_lead_p10_s'])}")
                parts.append(f"{s['ncap_points']:.2f}/{s['ncap_max']:.0f} pts")
            if s["baseline_safe"]:
                parts.append(f"{s['false_warnings']}/{s['baseline_safe']} false ({pct(s['false_warning_rate'])})")
            if s["errors"]:
                parts.append(f"[red]{s['errors']} errors[/]")
            cells.append("  ".join(parts))
        table.add_row("[b]all[/]" if family == "all" else family, *cells)
    return table


def run_demo(out: str | Path = Path("out/demo"), *, quick: bool = False, suite_path: str | Path = DEMO_SUITE,
             checkpoint: str | Path = DEFAULT_CHECKPOINT, workers: int = 2, report: bool = True, video: bool = True,
             on_result: Callable[[str, dict], None] | None = None, on_run: Callable[[str, int], None] | None = None,
             executor: Executor | None = None) -> dict:
    """Run the demo; returns ``{"runs": {name: results doc}, "comparison": ..., "video": path | None}``.

    :param executor: where the episodes run (:func:`testbed.pool.make_executor`); default the local pool

    :param on_run: called with (run name, episode count) before each run (e.g. to start a progress bar)
    :param on_result: called with (run name, episode result) after each episode
    """
    from testbed.campaign import run_campaign  # the pipeline imports torch: only when the demo runs
    from testbed.runner import RunConfig

    # One torch thread per process: the streaming model does tiny per-frame ops, and on a loaded 2-core machine two
    # threads made an episode 20x slower (0.75 s → 14.7 s). Spawned workers inherit the variable.
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)
    out = Path(out)
    if not Path(checkpoint).is_file():
        raise InputError("shipped checkpoint not found (run `make model` to rebuild it)", file=str(checkpoint),
                         field="--checkpoint")
    suite = demo_suite(suite_path, quick)
    runs = demo_runs(checkpoint)
    docs: dict[str, dict] = {}
    for run in runs:
        config = RunConfig(policy=run.policy, anticipator=run.anticipator, cache_dir=out / "baselines")
        if on_run:
            on_run(run.name, sum(s.trials for s in suite.scenarios))
        docs[run.name] = run_campaign([suite], config, out / run.name, workers=workers, alerts="template",
                                      archive=out / run.name / "archive.sqlite", report=report, executor=executor,
                                      on_result=functools.partial(on_result, run.name) if on_result else None)
    table_data = comparison(docs, suite.suite)
    (out / "comparison.json").write_text(json.dumps(table_data, indent=1, sort_keys=True) + "\n")
    clip = None
    if video:
        episode = _pick_warning_episode(docs["model"])
        if episode is not None:
            clip = warning_video(suite, episode, runs[0], out / "warning.mp4")
    return {"runs": docs, "comparison": table_data, "video": None if clip is None else str(clip),
            "table": comparison_table(table_data, [r.name for r in runs])}
