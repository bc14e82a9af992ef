"""Measured results of the shipped anticipation model → ``bench/RESULTS.md``.

Stages (each writes ``OUT/<stage>.json``; ``report`` renders every JSON present into the markdown file):

* ``offline`` — the shipped checkpoint on the held-out ``test`` clips of the recipe (other seeds, wider ranges):
  AP, mTTA, TTA@R80, P@R80 in the ``ustring``, ``paper`` and ``seconds`` modes, the fixed-false-alarm view (recall
  and mean TTA at the lowest threshold where at most 5 % of the negative clips alarm, ``model.metrics.tta_at_far``),
  plus the video-level recall and false-alarm rate at the learned threshold and at a fixed 0.5.
* ``closed`` — closed loop on the demo suite and on the whole catalogue (``scenarios/*.yaml`` except the demo
  suite): the model with ``warning-aeb``, the reference ``ttc-aeb`` (perfect state) and, on the demo suite, ``none``
  (the model's warnings without braking); avoidance, false-warning rate, warning lead (mean, p10), NCAP points.
* ``threshold`` — ablation: the demo suite closed loop with a fixed 0.5 threshold instead of the learned one.
* ``window`` / ``text`` — ablations retrained on the recipe's features: attention window W = 20 instead of the
  recipe's, and the text branch off (the MIL term on the text similarities dropped from the loss; the visual
  branch and the other two losses unchanged); scored offline on the same test clips.

Example::

    python bench/anticipation.py --stage offline --stage closed --stage threshold --stage window --stage text
    python bench/anticipation.py --stage report          # (re)write bench/RESULTS.md from bench/out/*.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ["OMP_NUM_THREADS"] = "1"  # per-frame streaming is 20x slower with 2 threads on a loaded 2-core box

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.chdir(ROOT)

from model.metrics import MODES  # noqa: E402
from testbed.recipe import load_recipe  # noqa: E402

RECIPE = ROOT / "model" / "recipes" / "default.yaml"
CKPT = ROOT / "model" / "checkpoints" / "default" / "model.safetensors"
STAGES = ("offline", "closed", "threshold", "window", "text", "report")
RUN_FLAGS = {"model": "--policy warning-aeb --anticipator model:CKPT", "ttc-aeb": "--policy ttc-aeb",
             "none": "--policy none --anticipator model:CKPT",
             "model, threshold 0.5": "--policy warning-aeb:threshold=0.5 --anticipator model:CKPT"}
"""The ``testbed run`` options of each closed-loop run (CKPT = the shipped checkpoint)."""


def _alarm_rates(checkpoint: Path, dataset: str, thresholds: dict[str, float]) -> dict:
    """Video-level recall (positives alarming before toa) and false-alarm rate (negatives alarming) per threshold."""
    from model.checkpoint import load_checkpoint
    from model.datasets import get_dataset, parse_dataset_spec
    from model.train import load_features, predict

    ckpt = load_checkpoint(checkpoint)
    kind, path = parse_dataset_spec(dataset)
    data = load_features(get_dataset(kind, path, "test", features="simcnn"))
    scores, lengths = predict(ckpt.model, data)
    labels, toas = data.labels.numpy(), data.toas.numpy()
    out = {}
    for name, thr in thresholds.items():
        first = []
        for s, n, y, toa in zip(scores, lengths, labels, toas):
            end = min(int(toa), int(n)) if y else int(n)
            hit = np.flatnonzero(s[:end] >= thr)
            first.append((toa - hit[0]) / data.fps if hit.size else None)
        pos = [f for f, y in zip(first, labels) if y]
        neg = [f for f, y in zip(first, labels) if not y]
        leads = [f for f in pos if f is not None]
        out[name] = {"threshold": thr, "recall": sum(f is not None for f in pos) / len(pos),
                     "false_alarm_rate": sum(f is not None for f in neg) / len(neg),
                     "mean_lead_s": float(np.mean(leads)) if leads else None, "positives": len(pos),
                     "negatives": len(neg)}
    return out


def stage_offline(out: Path) -> dict:
    from model.checkpoint import read_metadata
    from model.train import evaluate_checkpoint

    recipe = load_recipe(RECIPE)
    dataset = f"sim:{recipe.data.root}"
    t0 = time.perf_counter()
    res = evaluate_checkpoint(CKPT, dataset, "test", MODES, {"features": "simcnn"})
    meta = read_metadata(CKPT)
    learned = meta["threshold"]["probability"]
    return {"modes": res["modes"], "data": res["data"], "threshold": meta["threshold"],
            "at_threshold": _alarm_rates(CKPT, dataset, {"learned": learned, "fixed 0.5": 0.5}),
            "val": meta["metrics"]["val"], "best_epoch": meta["metrics"]["best_epoch"],
            "pretrain": meta["recipe"]["pretrain"], "recipe_sha256": meta["recipe"]["sha256"],
            "checkpoint_bytes": CKPT.stat().st_size, "seconds": time.perf_counter() - t0}


def _run(suites, policy: str, anticipator: str, out: Path, workers: int) -> dict:
    from testbed.runner import RunConfig, run_suites

    config = RunConfig(policy=policy, anticipator=anticipator, cache_dir=out.parent / "baselines")
    t0 = time.perf_counter()
    doc = run_suites(suites, config, out, workers=workers)
    return {"summary": doc["summary"], "seconds": time.perf_counter() - t0,
            "episodes": [{**{k: e.get(k) for k in ("episode_id", "family", "status", "collision", "warning_lead_s",
                                                    "false_warning", "first_warning_time_s", "ttc_at_warning_s",
                                                    "ncap_points")},
                          "baseline_collision": (e.get("baseline") or {}).get("collision")}
                         for e in doc["episodes"]]}


def _suites(which: str):
    from envs.suite import load_suite, load_suites

    if which == "demo":
        return [load_suite(ROOT / "scenarios" / "demo.yaml")]
    files = sorted(p for p in (ROOT / "scenarios").glob("*.yaml") if p.name != "demo.yaml")
    return load_suites(files)


def stage_closed(out: Path, workers: int) -> dict:
    model = f"model:{CKPT}"
    runs = {"model": ("warning-aeb", model), "ttc-aeb": ("ttc-aeb", "ttc-oracle"), "none": ("none", model)}
    result = {}
    for which in ("demo", "catalogue"):  # the catalogue without `none`: its open-loop warnings are in the demo rows
        suites = _suites(which)
        result[which] = {name: _run(suites, pol, ant, out / "runs" / which / name, workers)
                         for name, (pol, ant) in runs.items() if which == "demo" or name != "none"}
    return result


def stage_threshold(out: Path, workers: int) -> dict:
    return {"demo": {"model, threshold 0.5": _run(_suites("demo"), "warning-aeb:threshold=0.5", f"model:{CKPT}",
                                                  out / "runs" / "demo" / "threshold-0.5", workers)}}


def _retrain(out: Path, name: str, **overrides) -> dict:
    """Retrain the recipe's temporal model on its features with ``overrides``; score on the test clips."""
    from model.train import TrainConfig, evaluate_checkpoint, train

    recipe = load_recipe(RECIPE)
    root = Path(recipe.data.root)
    torch.set_num_threads(recipe.threads)
    fields = {**recipe.train.model_dump(), **overrides}
    cfg = TrainConfig(dataset=f"sim:{root}", out=out / f"ablation-{name}.safetensors", encoder_weights=root / "simcnn.safetensors",
                      cache_dir=root / "textbank", dataset_kwargs={"features": "simcnn"}, progress=False, **fields)
    t0 = time.perf_counter()
    path = train(cfg)
    res = evaluate_checkpoint(path, f"sim:{root}", "test", MODES, {"features": "simcnn"})
    return {"overrides": overrides, "modes": res["modes"], "seconds": time.perf_counter() - t0}


def stage_window(out: Path) -> dict:
    return {"window 20": _retrain(out, "window20", window=20)}


def stage_text(out: Path) -> dict:
    """The text branch off (``TrainConfig.text_loss=False``: no MIL loss), everything else as in the recipe."""
    return {"text off": _retrain(out, "text-off", text_loss=False)}


# -------------------------------------------------------------------------------------------------- report


def _f(v, d=3) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{d}f}"


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:.1f} %"


def _family_rows(runs: dict, families: list[str]) -> list[str]:
    """Per family and run, from the episode lists: crash families ``avoided/crashes · lead mean / p10``,
    look-alikes ``false warnings/episodes``."""
    rows = []
    for fam in families:
        cells = []
        for run in runs.values():
            eps = [e for e in run["episodes"] if e["family"] == fam and e["status"] == "ok"]
            crashes = [e for e in eps if e["baseline_collision"]]
            safe = [e for e in eps if not e["baseline_collision"]]
            parts = []
            if crashes:
                leads = [e["warning_lead_s"] for e in crashes if e["warning_lead_s"] is not None]
                mean = float(np.mean(leads)) if leads else None
                p10 = float(np.percentile(leads, 10)) if leads else None
                parts.append(f"{sum(not e['collision'] for e in crashes)}/{len(crashes)} · {_f(mean, 2)} / {_f(p10, 2)} s")
            if safe:
                parts.append(f"{sum(bool(e['false_warning']) for e in safe)}/{len(safe)} false")
            cells.append("; ".join(parts) or "–")
        rows.append(f"| {fam} | " + " | ".join(cells) + " |")
    return rows


def _overall_rows(runs: dict) -> list[str]:
    rows = []
    for name, run in runs.items():
        o = run["summary"]["overall"]
        lead = o["warning_lead_s"]
        rows.append(f"| {name} | {o['episodes']} | {o['avoided']}/{o['baseline_collisions']} ({_pct(o['avoidance_rate'])}) | "
                    f"{o['false_warnings']}/{o['baseline_safe']} ({_pct(o['false_warning_rate'])}) | {_f(lead['mean'], 2)} | "
                    f"{_f(lead['p10'], 2)} | {o['ncap_points']['sum']:.2f}/{o['ncap_points']['max']:.0f} | "
                    f"{run['seconds']:.0f} |")
    return rows


def _far_rows(far: dict | None) -> list[str]:
    """The fixed-false-alarm table of the offline stage (nothing for a stage JSON written before it existed)."""
    if not far:
        return []
    return ["Fixed false-alarm view (`model.metrics.tta_at_far`; AP and mTTA average over thresholds no deployed "
            f"system would use): the lowest threshold at which at most {_pct(far['rate'])} of the {far['n_neg']} negative "
            "clips alarm; TTA = (toa − first alarm)/fps.", "",
            "| false-alarm rate (target / achieved) | threshold | recall | mean TTA, unwarned = 0 [s] | "
            "mean TTA, warned [s] |", "|---|---|---|---|---|",
            f"| {_pct(far['rate'])} / {_pct(far['far'])} | {_f(far['threshold'], 4)} | {_pct(far['recall'])} "
            f"({far['n_alarmed']}/{far['n_pos']}) | {_f(far['tta_s'], 2)} | {_f(far['tta_alarmed_s'], 2)} |", ""]


def render(out: Path, target: Path, notes: Path | None = None) -> str:
    """Markdown of every stage JSON in ``out``, then the hand-written ``notes`` (default ``bench/RESULTS-notes.md``)."""
    parts = {s: json.loads((out / f"{s}.json").read_text()) for s in STAGES if (out / f"{s}.json").is_file()}
    lines = ["# Measured results of the shipped anticipation model", "",
             "Written by `bench/anticipation.py` from `bench/out/*.json`; every number below comes from the command "
             "given with it, on this 2-core CPU machine shared with other jobs (wall times are indicative only).", "",
             "Reproduce everything: `make model` (rebuilds the checkpoint from its recipe), then",
             "`python bench/anticipation.py --stage offline --stage closed --stage threshold --stage window --stage text "
             "--stage report`.", ""]
    if "offline" in parts:
        p = parts["offline"]
        d = p["data"]
        lines += ["## Offline, held-out test clips", "",
                  f"Command: `python bench/anticipation.py --stage offline` (= `testbed eval --checkpoint {CKPT.relative_to(ROOT)} "
                  f"--dataset sim:{load_recipe(RECIPE).data.root} --split test --mode all --dataset-opt features=simcnn`).",
                  f"{d['videos']} clips ({d['positives']} positive) from `scenarios/test/` (other seeds, wider ranges); "
                  f"checkpoint {p['checkpoint_bytes'] / 2**20:.1f} MB, best epoch {p['best_epoch']}, learned threshold "
                  f"σ(τ) = {p['threshold']['probability']:.3f}.", "",
                  "| mode | AP | mTTA [s] | TTA@R80 [s] | P@R80 |", "|---|---|---|---|---|"]
        for mode, m in p["modes"].items():
            lines.append(f"| {mode} | {_f(m['ap'])} | {_f(m['mtta'])} | {_f(m['tta_r80'])} | {_f(m['p_r80'])} |")
        s = p["modes"]["seconds"]
        lines += ["", f"Targets: AP ≥ 0.90 — **{'met' if s['ap'] >= 0.9 else 'missed'}** ({_f(s['ap'])}, seconds mode); "
                  f"mTTA ≥ 2.0 s — **{'met' if s['mtta'] >= 2.0 else 'missed'}** ({_f(s['mtta'])} s).", ""]
        lines += _far_rows(s.get("far"))
        lines += [
                  "Video-level operating points (a clip alarms at its first frame ≥ threshold, before contact):", "",
                  "| threshold | value | recall | false-alarm rate | mean lead [s] |", "|---|---|---|---|---|"]
        for name, r in p["at_threshold"].items():
            lines.append(f"| {name} | {r['threshold']:.3f} | {_pct(r['recall'])} | {_pct(r['false_alarm_rate'])} | "
                         f"{_f(r['mean_lead_s'], 2)} |")
        lines += ["", "simcnn pretraining (validation frames; balanced accuracy for flags, MAE for values, beside the best constant "
                  "guess):", "", "| target | encoder | constant |", "|---|---|---|"]
        for k, v in p["pretrain"]["val"].items():
            lines.append(f"| {k} | {_f(v)} | {_f(p['pretrain']['chance'][k])} |")
        lines.append("")
    if "closed" in parts:
        for which, title in (("demo", "demo suite (`scenarios/demo.yaml`)"),
                             ("catalogue", "whole catalogue (`scenarios/*.yaml` except demo.yaml)")):
            runs = parts["closed"][which]
            if which == "demo" and "threshold" in parts:
                runs = {**runs, **parts["threshold"]["demo"]}
            lines += [f"## Closed loop, {title}", "",
                      f"Command: `python bench/anticipation.py --stage closed{' --stage threshold' if which == 'demo' else ''}` "
                      "(the equivalent of `testbed run` with " + ", ".join(f"`{RUN_FLAGS[name]}`" for name in runs) + ").", "",
                      "| run | episodes | avoided | false warnings | lead mean [s] | lead p10 [s] | NCAP points | wall [s] |",
                      "|---|---|---|---|---|---|---|---|", *_overall_rows(runs), "",
                      "Per family (crash families: avoided · warning lead mean / p10; look-alikes: false warnings):", "",
                      "| family | " + " | ".join(runs) + " |", "|---" * (len(runs) + 1) + "|"]
            fams = sorted({e["family"] for r in runs.values() for e in r["episodes"]})
            lines += [*_family_rows(runs, fams), ""]
        demo = parts["closed"]["demo"]
        m, t = demo["model"]["summary"]["overall"], demo["ttc-aeb"]["summary"]["overall"]
        gap = 100 * ((t["avoidance_rate"] or 0) - (m["avoidance_rate"] or 0))
        lines += ["Targets on the demo suite: avoidance within 5 points of ttc-aeb — "
                  f"**{'met' if gap <= 5 else 'missed'}** ({gap:+.1f} points behind); false warnings ≤ 5 % — "
                  f"**{'met' if (m['false_warning_rate'] or 0) <= 0.05 else 'missed'}** ({_pct(m['false_warning_rate'])}).", ""]
        for fam in ("cut-in", "ccrb"):
            fm = demo["model"]["summary"]["suites"]["demo"]["families"].get(fam)
            ft = demo["ttc-aeb"]["summary"]["suites"]["demo"]["families"].get(fam)
            if fm and ft:
                a, b = fm["warning_lead_s"]["mean"], ft["warning_lead_s"]["mean"]
                ok = a is not None and b is not None and a > b
                lines.append(f"* longer mean warning lead than ttc-aeb on {fam}: **{'met' if ok else 'missed'}** "
                             f"(model {_f(a, 2)} s, ttc-aeb {_f(b, 2)} s)")
        lines.append("")
    abl = {**parts.get("window", {}), **parts.get("text", {})}
    if abl and "offline" in parts:
        lines += ["## Ablations (offline, same held-out clips)", "",
                  "Commands: `python bench/anticipation.py --stage window --stage text` (retrain on the recipe's features "
                  "with one change; the fixed-0.5 threshold ablation is in the tables above).", "",
                  "| variant | AP (seconds) | mTTA (seconds) [s] | AP (ustring) | mTTA (ustring) [s] | train+eval [s] |",
                  "|---|---|---|---|---|---|"]
        base = parts["offline"]["modes"]
        lines.append(f"| shipped (W = {load_recipe(RECIPE).train.window}, text on) | {_f(base['seconds']['ap'])} | "
                     f"{_f(base['seconds']['mtta'])} | {_f(base['ustring']['ap'])} | {_f(base['ustring']['mtta'])} | – |")
        for name, r in abl.items():
            lines.append(f"| {name} | {_f(r['modes']['seconds']['ap'])} | {_f(r['modes']['seconds']['mtta'])} | "
                         f"{_f(r['modes']['ustring']['ap'])} | {_f(r['modes']['ustring']['mtta'])} | {r['seconds']:.0f} |")
        lines.append("")
    notes = out.parent / "RESULTS-notes.md" if notes is None else notes
    if notes.is_file():
        lines += [notes.read_text().rstrip(), ""]
    text = "\n".join(lines)
    target.write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stage", action="append", choices=STAGES, help="stage to run (repeatable; default: all)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out", help="folder of the stage JSON files")
    ap.add_argument("--results", type=Path, default=ROOT / "bench" / "RESULTS.md", help="markdown file to write")
    ap.add_argument("--workers", type=int, default=2, help="closed-loop worker processes")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    for stage in args.stage or list(STAGES):
        t0 = time.perf_counter()
        if stage == "report":
            render(args.out, args.results)
        else:
            fn = {"offline": lambda: stage_offline(args.out), "closed": lambda: stage_closed(args.out, args.workers),
                  "threshold": lambda: stage_threshold(args.out, args.workers), "window": lambda: stage_window(args.out),
                  "text": lambda: stage_text(args.out)}[stage]
            (args.out / f"{stage}.json").write_text(json.dumps(fn(), indent=1, sort_keys=True, default=float))
        print(f"{stage}: {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
