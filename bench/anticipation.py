"""Measured results of the two shipped anticipation models → ``bench/RESULTS.md``.

The shipped models (issue 11): ``model`` — the object-level pixel model (per detected object, the state estimator's
reading of its box geometry and crop, ``model/recipes/default.yaml``, ``model/checkpoints/default/``) and
``objects`` — the perception-free
reference on the object-list sensor's readings (``model/recipes/objects.yaml``, ``model/checkpoints/objects/``).
Both warn, closed-loop, by the operating point stored in their checkpoint (chosen on ``scenarios/val/``).

Stages (each writes ``OUT/<stage>.json``; ``report`` renders every JSON present into the markdown file):

* ``offline`` — both checkpoints on the held-out ``test`` clips of their recipe: AP, mTTA, TTA@R80, P@R80 in the
  ``ustring``, ``paper`` and ``seconds`` modes, the fixed-false-alarm view (``model.metrics.tta_at_far``), the
  video-level recall and false-alarm rate at the stored operating point (its threshold and debounce, the closed
  loop's :class:`policies.warning.WarningLogic`) and at the learned σ(τ); the pretraining metrics, checkpoint sizes
  and the ``make model`` stage times recorded in the metadata.
* ``closed`` — closed loop on four campaigns: ``demo`` (``scenarios/demo.yaml``), ``catalogue`` (the top-level
  ``scenarios/*.yaml`` except demo.yaml and vru.yaml), ``vru`` (``scenarios/vru.yaml``: Euro NCAP's pedestrian,
  bicyclist and motorcycle grids) and ``test`` (``scenarios/test/*.yaml``): ``model`` and ``objects`` with
  ``warning-aeb`` at their stored operating points, the reference ``ttc-aeb`` (perfect state) and, on the demo suite,
  ``none`` (the pixel model's warnings without braking); each campaign's runs share one baseline cache.
* ``threshold`` — ablation on the demo suite: each model with the learned σ(τ) as a plain threshold
  (``warning-aeb:threshold=σ(τ),k=1,n=1,hold_s=0``) instead of its stored closed-loop operating point.
* ``window`` / ``text`` — retrained ablations of the pixel recipe (its features, object slots, encoders and train
  block, :func:`testbed.recipe.train_config`): attention window W = 20 instead of the recipe's, and the text branch
  off (the MIL term dropped from the loss); scored offline on the same test clips.
* ``report`` — the tables, the issue-11 target checks (met / missed, with the numbers) for both models, and
  ``bench/RESULTS-notes.md`` appended.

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
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ["OMP_NUM_THREADS"] = "1"  # per-frame streaming is 20x slower with 2 threads on a loaded 2-core box

import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.chdir(ROOT)

from model.anticipator import OperatingPoint  # noqa: E402
from model.metrics import MODES  # noqa: E402
from testbed.recipe import dataset_kwargs, load_recipe  # noqa: E402

FORMAT = "bench-anticipation/2"
"""Stamped in every stage JSON; ``render`` skips stage files of another (older) layout."""
RECIPES = {"model": ROOT / "model" / "recipes" / "default.yaml", "objects": ROOT / "model" / "recipes" / "objects.yaml"}
"""The shipped models by run name: the pixel model and the perception-free ``objects`` reference."""
LABELS = {"model": "model (pixel)", "objects": "objects (reference)"}
STAGES = ("offline", "closed", "threshold", "window", "text", "report")
CAMPAIGNS = ("demo", "catalogue", "vru", "test")
NOT_CAR_CATALOGUE = ("demo.yaml", "vru.yaml")
"""Top-level suites outside issue 11's "car catalogue as it stands when this issue starts": the demo, and the
pedestrian/cyclist suite that came after it (its own campaign, ``vru``)."""
FAR_TARGET_S, MTTA_TARGET_S, AP_TARGET = 1.5, 2.0, 0.95
SHIPPED_TARGET_BYTES, BUILD_TARGET_S = 20e6, 45 * 60
LEAD_FAMILIES, LEAD_MARGIN_S = ("cut-in", "ccrb"), 0.5


def checkpoint_of(name: str) -> Path:
    """The shipped checkpoint of a model (its recipe's ``out`` folder)."""
    return ROOT / load_recipe(RECIPES[name]).out / "model.safetensors"


def _rel(path: Path) -> str:
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def campaign_files(which: str) -> list[Path]:
    """The suite files of a closed-loop campaign."""
    scen = ROOT / "scenarios"
    if which == "demo":
        return [scen / "demo.yaml"]
    if which == "catalogue":  # the top-level files only: train/, val/ and test/ are clip and selection suites
        return sorted(p for p in scen.glob("*.yaml") if p.name not in NOT_CAR_CATALOGUE)
    if which == "vru":  # Euro NCAP's VRU grids: never trained or selected on (train/ and val/ have vru.yaml of their own)
        return [scen / "vru.yaml"]
    if which == "test":
        return sorted((scen / "test").glob("*.yaml"))
    raise ValueError(f"unknown campaign {which!r}")


def run_specs(ckpts: dict[str, Path]) -> dict[str, tuple[str, str]]:
    """``{run name: (policy spec, anticipator spec)}`` of the closed-loop runs (``none`` is run on the demo only)."""
    return {"model": ("warning-aeb", f"model:{_rel(ckpts['model'])}"),
            "objects": ("warning-aeb", f"model:{_rel(ckpts['objects'])}"),
            "ttc-aeb": ("ttc-aeb", "ttc-oracle"),
            "none": ("none", f"model:{_rel(ckpts['model'])}")}


# -------------------------------------------------------------------------------------------------- offline


def video_alarms(scores: np.ndarray, lengths: np.ndarray, labels: np.ndarray, toas: np.ndarray, fps: float,
                 points: dict[str, OperatingPoint]) -> dict:
    """Video-level recall (positives warned before toa) and false-alarm rate (negatives warned) per operating point:
    each clip's per-frame probabilities (N×T ``scores``) through the closed loop's warning logic
    (:func:`testbed.selection.first_warning_s`, frame i at i/fps); a positive counts only its frames strictly before
    contact, and its lead is (toa − first warning frame)/fps."""
    from testbed.selection import Stream, first_warning_s

    out = {}
    for name, point in points.items():
        first = []
        for s, n, y, toa in zip(scores, lengths, labels, toas):
            end = min(int(toa), int(n)) if y else int(n)
            onset = first_warning_s(Stream("", "", [i / fps for i in range(end)], [float(v) for v in s[:end]], None),
                                    point)
            first.append(None if onset is None else float(toa) / fps - onset)
        pos = [f for f, y in zip(first, labels) if y]
        neg = [f for f, y in zip(first, labels) if not y]
        leads = [f for f in pos if f is not None]
        out[name] = {"point": asdict(point), "recall": sum(f is not None for f in pos) / len(pos) if pos else None,
                     "false_alarm_rate": sum(f is not None for f in neg) / len(neg) if neg else None,
                     "mean_lead_s": float(np.mean(leads)) if leads else None, "positives": len(pos),
                     "negatives": len(neg)}
    return out


def alarm_rates(checkpoint: Path, dataset: str, kwargs: dict, points: dict[str, OperatingPoint]) -> dict:
    """:func:`video_alarms` of the checkpoint on the ``test`` split of ``dataset``, read with the dataset options
    ``kwargs`` its inputs need (frame features, object slots)."""
    from model.checkpoint import load_checkpoint
    from model.datasets import get_dataset, parse_dataset_spec
    from model.train import load_features, predict

    ckpt = load_checkpoint(checkpoint)
    kind, path = parse_dataset_spec(dataset)
    data = load_features(get_dataset(kind, path, "test", **kwargs))
    scores, lengths = predict(ckpt.model, data)
    return video_alarms(scores, lengths, data.labels.numpy(), data.toas.numpy(), data.fps, points)


def mirror_gap(checkpoint: Path, dataset: str, kwargs: dict, readout: str) -> dict | None:
    """How differently the checkpoint answers each held-out ``test`` clip and its mirror image
    (:func:`model.objects.mirror_slots`), at read-out ``readout``: mean, 90th percentile and maximum over the clips'
    frames of |p − p_mirror|; None for slots without a mirror image (pixel geometry, frame features)."""
    from model.checkpoint import load_checkpoint
    from model.datasets import get_dataset, parse_dataset_spec
    from model.objects import mirror_slots
    from model.train import MIRROR_KINDS, load_features

    ckpt = load_checkpoint(checkpoint)
    if (ckpt.meta.get("objects") or {}).get("kind") not in MIRROR_KINDS or ckpt.model.config.input_dim:
        return None
    kind, path = parse_dataset_spec(dataset)
    data = load_features(get_dataset(kind, path, "test", **kwargs))
    model = ckpt.model.eval()

    def probability(objects: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return model(None, objects).readout(readout)

    assert data.objects is not None  # sensor-layout kinds have slots
    gap = (probability(data.objects) - probability(mirror_slots(data.objects))).abs()
    real = gap[torch.arange(gap.shape[1])[None, :] < data.lengths[:, None]].double()
    return {"readout": readout, "mean": float(real.mean()), "p90": float(real.quantile(0.9)),
            "max": float(real.max()), "frames": int(real.numel())}


def offline_one(name: str, checkpoint: Path | None = None) -> dict:
    """The offline numbers of one shipped model (``checkpoint`` overrides the recipe's, for tests)."""
    from model.checkpoint import read_metadata
    from model.train import evaluate_checkpoint

    recipe = load_recipe(RECIPES[name])
    ckpt = checkpoint or checkpoint_of(name)
    dataset, kwargs = f"sim:{recipe.data.root}", dataset_kwargs(recipe)
    t0 = time.perf_counter()
    res = evaluate_checkpoint(ckpt, dataset, "test", MODES, kwargs)
    meta = read_metadata(ckpt)
    learned = float(meta["threshold"]["probability"])
    points = {}
    if meta.get("operating_point"):
        points["operating point"] = OperatingPoint(**meta["operating_point"])
    points["learned σ(τ)"] = OperatingPoint(learned, 1, 1, 0.0)
    info = meta.get("recipe", {})
    return {"recipe": _rel(RECIPES[name]), "checkpoint": _rel(ckpt), "dataset": dataset, "dataset_kwargs": kwargs,
            "modes": res["modes"], "data": res["data"], "threshold": meta["threshold"],
            "operating_point": meta.get("operating_point"),
            "selection": {k: (meta.get("selection") or {}).get(k) for k in ("finalists", "suites")},
            "objects": meta.get("objects"), "at_threshold": alarm_rates(ckpt, dataset, kwargs, points),
            "mirror": mirror_gap(ckpt, dataset, kwargs, meta.get("readout") or "accident"),
            "best_epoch": meta["metrics"]["best_epoch"], "pretrain": info.get("pretrain", {}),
            "build_seconds": info.get("seconds", {}), "reused_stages": info.get("reused_stages", []),
            "recipe_sha256": info.get("sha256"),
            "checkpoint_bytes": ckpt.stat().st_size,
            "json_bytes": ckpt.with_suffix(".json").stat().st_size if ckpt.with_suffix(".json").is_file() else 0,
            "seconds": time.perf_counter() - t0}


def stage_offline(out: Path) -> dict:
    return {"format": FORMAT, "models": {name: offline_one(name) for name in RECIPES}}


# -------------------------------------------------------------------------------------------------- closed loop


EPISODE_KEYS = ("episode_id", "suite", "scenario_id", "family", "status", "collision", "warning_lead_s",
                "false_warning", "first_warning_time_s", "ttc_at_warning_s", "ncap_points")


def closed_loop_run(files: list[Path], policy: str, anticipator: str, out: Path, cache: Path, workers: int) -> dict:
    """One closed-loop run of a campaign's suite files; its summary, wall time and per-episode rows."""
    from envs.suite import load_suites
    from testbed.runner import RunConfig, run_suites

    config = RunConfig(policy=policy, anticipator=anticipator, cache_dir=cache)
    t0 = time.perf_counter()
    doc = run_suites(load_suites(files), config, out, workers=workers)
    return {"policy": policy, "anticipator": anticipator, "summary": doc["summary"],
            "seconds": time.perf_counter() - t0,
            "episodes": [{**{k: e.get(k) for k in EPISODE_KEYS},
                          "baseline_collision": (e.get("baseline") or {}).get("collision")}
                         for e in doc["episodes"]]}


def _campaign_doc(which: str, runs: dict) -> dict:
    return {"files": [_rel(p) for p in campaign_files(which)], "runs": runs}


def stage_closed(out: Path, workers: int, ckpts: dict[str, Path] | None = None,
                 campaigns: tuple[str, ...] = CAMPAIGNS) -> dict:
    specs = run_specs(ckpts or {n: checkpoint_of(n) for n in RECIPES})
    result = {"format": FORMAT}
    for which in campaigns:  # `none` on the demo only: its open-loop warnings are the `model` run's up to braking
        base = out / "runs" / which
        result[which] = _campaign_doc(which, {
            name: closed_loop_run(campaign_files(which), pol, ant, base / name, base / "baselines", workers)
            for name, (pol, ant) in specs.items() if which == "demo" or name != "none"})
    return result


def stage_threshold(out: Path, workers: int, ckpts: dict[str, Path] | None = None) -> dict:
    """Each model on the demo suite with its learned σ(τ) as a plain threshold instead of its operating point."""
    from model.checkpoint import read_metadata

    ckpts = ckpts or {n: checkpoint_of(n) for n in RECIPES}
    base = out / "runs" / "demo"
    runs = {}
    for name, ckpt in ckpts.items():
        learned = float(read_metadata(ckpt)["threshold"]["probability"])
        policy = f"warning-aeb:threshold={learned:.4f},k=1,n=1,hold_s=0"
        runs[f"{name}, σ(τ)"] = closed_loop_run(campaign_files("demo"), policy, f"model:{_rel(ckpt)}",
                                             base / f"{name}-sigma-tau", base / "baselines", workers)
    return {"format": FORMAT, "demo": _campaign_doc("demo", runs)}


# -------------------------------------------------------------------------------------------------- ablations


def _retrain(out: Path, name: str, **overrides) -> dict:
    """Retrain the pixel recipe's temporal model with ``overrides`` on its features; score on the test clips."""
    from model.train import evaluate_checkpoint, train
    from testbed.recipe import train_config

    recipe = load_recipe(RECIPES["model"])
    torch.set_num_threads(recipe.threads)
    t0 = time.perf_counter()
    path = train(train_config(recipe, out / f"ablation-{name}.safetensors", progress=False, **overrides))
    res = evaluate_checkpoint(path, f"sim:{recipe.data.root}", "test", MODES, dataset_kwargs(recipe))
    return {"overrides": {k: v if isinstance(v, (bool, int, float, str)) else str(v) for k, v in overrides.items()},
            "modes": res["modes"], "seconds": time.perf_counter() - t0}


def stage_window(out: Path) -> dict:
    return {"format": FORMAT, "window 20": _retrain(out, "window20", window=20)}


def stage_text(out: Path) -> dict:
    """The text branch off (``TrainConfig.text_loss=False``: no MIL loss), everything else as in the recipe."""
    return {"format": FORMAT, "text off": _retrain(out, "text-off", text_loss=False)}


# -------------------------------------------------------------------------------------------------- report


def _f(v, d=3) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{d}f}"


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:.1f} %"


def _frac(a: int, b: int) -> str:
    return f"{a}/{b}" if b else "–"


def _ordered(runs: dict) -> dict:
    """Runs in table order: the two models, the reference, ``none``, then the ablations (JSON sorts its keys)."""
    order = ("model", "objects", "ttc-aeb", "none")
    return dict(sorted(runs.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else len(order), kv[0])))


def _verdict(ok: bool | None) -> str:
    return "not measured" if ok is None else f"**{'met' if ok else 'missed'}**"


def crash_leads(episodes: list[dict]) -> list[float]:
    """Warning lead of every baseline-crash episode, an unwarned crash counting 0 (and a warning after the
    baseline's contact, which anticipates nothing, too)."""
    return [max(0.0, e["warning_lead_s"] or 0.0) for e in episodes if e["status"] == "ok" and e["baseline_collision"]]


def family_stats(episodes: list[dict], family: str) -> dict:
    """Per family, from the episode rows: crashes avoided, warned, lead median (unwarned = 0) and mean (warned),
    false warnings on the look-alikes (baseline-safe episodes)."""
    eps = [e for e in episodes if e["family"] == family and e["status"] == "ok"]
    crashes = [e for e in eps if e["baseline_collision"]]
    safe = [e for e in eps if not e["baseline_collision"]]
    warned = [e["warning_lead_s"] for e in crashes if e["warning_lead_s"] is not None]
    leads = crash_leads(eps)
    return {"crashes": len(crashes), "avoided": sum(not e["collision"] for e in crashes), "warned": len(warned),
            "lead_median_s": float(np.median(leads)) if leads else None,
            "lead_mean_s": float(np.mean(warned)) if warned else None,
            "safe": len(safe), "false_warnings": sum(bool(e["false_warning"]) for e in safe)}


def _family_rows(runs: dict) -> list[str]:
    fams = sorted({e["family"] for r in runs.values() for e in r["episodes"]})
    rows = ["| family | run | avoided | warned | lead median, unwarned = 0 [s] | lead mean, warned [s] | "
            "false warnings |", "|---|---|---|---|---|---|---|"]
    for fam in fams:
        for name, run in runs.items():
            s = family_stats(run["episodes"], fam)
            rows.append(f"| {fam} | {name} | {_frac(s['avoided'], s['crashes'])} | {_frac(s['warned'], s['crashes'])} | "
                        f"{_f(s['lead_median_s'], 2)} | {_f(s['lead_mean_s'], 2)} | "
                        f"{_frac(s['false_warnings'], s['safe'])} |")
    return rows


def _overall_rows(runs: dict) -> list[str]:
    rows = ["| run | episodes | avoided | false warnings | lead median, unwarned = 0 [s] | lead mean [s] | "
            "lead p10 [s] | NCAP points | wall [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for name, run in runs.items():
        o = run["summary"]["overall"]
        lead = o["warning_lead_s"]
        leads = crash_leads(run["episodes"])
        rows.append(f"| {name} | {o['episodes']} | {o['avoided']}/{o['baseline_collisions']} ({_pct(o['avoidance_rate'])}) | "
                    f"{o['false_warnings']}/{o['baseline_safe']} ({_pct(o['false_warning_rate'])}) | "
                    f"{_f(float(np.median(leads)) if leads else None, 2)} | {_f(lead['mean'], 2)} | "
                    f"{_f(lead['p10'], 2)} | {o['ncap_points']['sum']:.2f}/{o['ncap_points']['max']:.0f} | "
                    f"{run['seconds']:.0f} |")
    return rows


def _command(files: list[str], run: dict) -> str:
    return f"`testbed run {' '.join(files)} --policy {run['policy']} --anticipator {run['anticipator']}`"


def _far_rows(far: dict | None) -> list[str]:
    """The fixed-false-alarm table of one model."""
    if not far:
        return []
    return [f"Fixed false-alarm view (`model.metrics.tta_at_far`): the lowest threshold at which at most "
            f"{_pct(far['rate'])} of the {far['n_neg']} negative clips alarm; TTA = (toa − first alarm)/fps.", "",
            "| false-alarm rate (target / achieved) | threshold | recall | mean TTA, unwarned = 0 [s] | "
            "mean TTA, warned [s] |", "|---|---|---|---|---|",
            f"| {_pct(far['rate'])} / {_pct(far['far'])} | {_f(far['threshold'], 4)} | {_pct(far['recall'])} "
            f"({far['n_alarmed']}/{far['n_pos']}) | {_f(far['tta_s'], 2)} | {_f(far['tta_alarmed_s'], 2)} |", ""]


def _point_text(p: dict | None) -> str:
    if not p:
        return "none stored"
    return f"threshold {p['threshold']:g}, k/n = {p['k']}/{p['n']}, hold {p['hold_s']:g} s"


def _offline_section(name: str, p: dict) -> list[str]:
    d = p["data"]
    opts = " ".join(f"--dataset-opt {k}={v}" for k, v in p["dataset_kwargs"].items())
    objects = p.get("objects") or {}
    lines = [f"### {LABELS.get(name, name)}", "",
             f"Command: `python bench/anticipation.py --stage offline` (= `testbed eval --checkpoint {p['checkpoint']} "
             f"--dataset {p['dataset']} --split test --mode all {opts}`).",
             f"{d['videos']} clips ({d['positives']} positive) from `scenarios/test/` (other seeds, wider ranges); "
             f"recipe `{p['recipe']}`; object slots: {objects.get('kind', '–')} ({objects.get('slots', '–')} × "
             f"{objects.get('dim', '–')}); best epoch {p['best_epoch']}; learned threshold σ(τ) = "
             f"{p['threshold']['probability']:.3f}; stored operating point: {_point_text(p.get('operating_point'))}.",
             "", "| mode | AP | mTTA [s] | TTA@R80 [s] | P@R80 |", "|---|---|---|---|---|"]
    for mode, m in p["modes"].items():
        lines.append(f"| {mode} | {_f(m['ap'])} | {_f(m['mtta'])} | {_f(m['tta_r80'])} | {_f(m['p_r80'])} |")
    lines += ["", *_far_rows(p["modes"]["seconds"].get("far")),
              "Video-level operating points (a clip alarms at the first frame the closed loop's warning logic would "
              "warn, before contact):", "",
              "| point | threshold | k/n | recall | false-alarm rate | mean lead [s] |", "|---|---|---|---|---|---|"]
    for label, r in sorted(p["at_threshold"].items(), key=lambda kv: kv[0] != "operating point"):
        pt = r["point"]
        lines.append(f"| {label} | {pt['threshold']:.3f} | {pt['k']}/{pt['n']} | {_pct(r['recall'])} | "
                     f"{_pct(r['false_alarm_rate'])} | {_f(r['mean_lead_s'], 2)} |")
    mirror = p.get("mirror")
    if mirror:
        lines += ["", f"Mirror symmetry: over the {mirror['frames']} frames of these clips, the {mirror['readout']} "
                  f"probability of a clip and of its mirror image (`model.objects.mirror_slots`) differ by "
                  f"{mirror['mean']:.3f} on average, {mirror['p90']:.3f} at the 90th percentile, {mirror['max']:.3f} "
                  f"at most."]
    finalists = (p.get("selection") or {}).get("finalists") or []
    if finalists:
        lines += ["", f"Closed-loop choice of the operating point (`testbed/selection.py`, on "
                  f"{', '.join(f'`{s}`' for s in p['selection'].get('suites') or [])}), finalists:", "",
                  "| threshold | k/n | hold [s] | avoided | false warnings | lead mean [s] |", "|---|---|---|---|---|---|"]
        for f in finalists:
            lines.append(f"| {f['threshold']:g} | {f['k']}/{f['n']} | {f['hold_s']:g} | {f['avoided']}/"
                         f"{f['baseline_collisions']} | {f['false_warnings']}/{f['baseline_safe']} | "
                         f"{_f(f.get('warning_lead_mean_s'), 2)} |")
    if p["pretrain"]:
        lines += ["", "Encoder pretraining, validation metrics recorded by `make model` (balanced accuracy for flags, "
                  "MAE for values; the state estimator: out-of-fold RMSE per range band in SI units, lamp accuracy):",
                  "", "| encoder | target | value |", "|---|---|---|"]
        for enc, block in p["pretrain"].items():
            for k, v in (block.get("val") or {}).items():
                for name, value in (v.items() if isinstance(v, dict) else [("", v)]):
                    lines.append(f"| {enc} | {k}{' ' if name else ''}{name} | {_f(value)} |")
    else:
        lines += ["", "No pretrained encoder (the object-list sensor's readings feed the temporal model directly)."]
    return [*lines, ""]


def _build_rows(models: dict) -> list[str]:
    """Checkpoint sizes and ``make model`` stage times of both models, with the two resource targets."""
    total_bytes = sum(p["checkpoint_bytes"] + p["json_bytes"] for p in models.values())
    stages = list(dict.fromkeys(k for p in models.values() for k in p["build_seconds"]))
    totals = {n: sum(p["build_seconds"].values()) for n, p in models.items()}
    lines = ["### Shipped files and build time", "",
             "Sizes of `model.safetensors` + `model.json`; stage times as `testbed build-model --recipe RECIPE "
             "--workers 2` printed and stored them (`recipe.seconds` in the metadata; the objects recipe reuses the "
             "clips the default one wrote, so its clip stages only check them).", "",
             "| | " + " | ".join(LABELS.get(n, n) for n in models) + " |", "|---" * (len(models) + 1) + "|",
             "| shipped files [MB] | " + " | ".join(f"{(p['checkpoint_bytes'] + p['json_bytes']) / 1e6:.2f}"
                                              for p in models.values()) + " |"]
    for st in stages:
        lines.append(f"| {st} [s] | " + " | ".join(_f(p["build_seconds"].get(st), 0) for p in models.values()) + " |")
    lines.append("| total [min] | " + " | ".join(f"{t / 60:.1f}" for t in totals.values()) + " |")
    build = sum(totals.values())
    reused = sorted({f"{LABELS.get(n, n)}: {st}" for n, p in models.items() for st in p.get("reused_stages", [])})
    measured = build and not reused  # a build that took stages from disk did not pay for them
    lines += ["", f"* shipped files ≤ 20 MB in all: {_verdict(total_bytes <= SHIPPED_TARGET_BYTES)} "
              f"({total_bytes / 1e6:.2f} MB, MB = 10⁶ bytes)",
              f"* `make model` ≤ 45 min for both recipes: {_verdict(build <= BUILD_TARGET_S if measured else None)} "
              f"({build / 60:.1f} min" + (f"; stages reused from disk, so not a from-scratch time: {', '.join(reused)}"
                                          if reused else "") + ")", ""]
    return lines


def _overall(runs: dict, name: str) -> dict | None:
    return runs[name]["summary"]["overall"] if name in runs else None


def target_checks(parts: dict, name: str) -> list[tuple[str, bool | None, str]]:
    """Issue 11's targets for the model ``name`` (``model`` or ``objects``): (target, met or None, the numbers)."""
    checks: list[tuple[str, bool | None, str]] = []
    closed = parts.get("closed", {})
    demo = closed.get("demo", {}).get("runs", {})
    m, t = _overall(demo, name), _overall(demo, "ttc-aeb")
    if m and t:
        ok = m["avoided"] * t["baseline_collisions"] >= t["avoided"] * m["baseline_collisions"]
        checks.append(("demo: avoidance ≥ ttc-aeb's", ok, f"{m['avoided']}/{m['baseline_collisions']} vs "
                                                          f"{t['avoided']}/{t['baseline_collisions']}"))
        checks.append(("demo: ≤ 1 false warning on the look-alikes", m["false_warnings"] <= 1,
                       f"{m['false_warnings']}/{m['baseline_safe']}"))
        for fam in LEAD_FAMILIES:
            a, b = family_stats(demo[name]["episodes"], fam), family_stats(demo["ttc-aeb"]["episodes"], fam)
            ok = None if not (a["crashes"] and b["crashes"]) else a["lead_median_s"] >= b["lead_median_s"] + LEAD_MARGIN_S
            checks.append((f"demo, {fam}: median lead (unwarned = 0) ≥ ttc-aeb's + {LEAD_MARGIN_S} s", ok,
                           f"{_f(a['lead_median_s'], 2)} s vs {_f(b['lead_median_s'], 2)} s over {a['crashes']} crashes"))
    cat = closed.get("catalogue", {}).get("runs", {})
    m, t = _overall(cat, name), _overall(cat, "ttc-aeb")
    if m and t:
        gap = 100 * ((t["avoidance_rate"] or 0) - (m["avoidance_rate"] or 0))
        checks.append(("catalogue: avoidance within 5 points of ttc-aeb", gap <= 5,
                       f"{_pct(m['avoidance_rate'])} vs {_pct(t['avoidance_rate'])}, {gap:+.1f} points behind"))
        checks.append(("catalogue: ≤ 1 false warning over its look-alikes", m["false_warnings"] <= 1,
                       f"{m['false_warnings']}/{m['baseline_safe']}"))
    m = _overall(closed.get("test", {}).get("runs", {}), name)
    if m:
        rate = m["false_warning_rate"]
        checks.append(("scenarios/test/: false warnings ≤ 5 %", None if rate is None else rate <= 0.05,
                       f"{m['false_warnings']}/{m['baseline_safe']} ({_pct(m['false_warning_rate'])})"))
    off = parts.get("offline", {}).get("models", {}).get(name)
    if off:
        s = off["modes"]["seconds"]
        far = s.get("far") or {}
        checks.append((f"offline: AP ≥ {AP_TARGET} (`seconds`)", s["ap"] >= AP_TARGET, _f(s["ap"])))
        checks.append((f"offline: mTTA ≥ {MTTA_TARGET_S} s (`seconds`)", s["mtta"] >= MTTA_TARGET_S, f"{_f(s['mtta'], 2)} s"))
        tta = far.get("tta_s")
        checks.append((f"offline: TTA at 5 % false alarms ≥ {FAR_TARGET_S} s (unwarned = 0)",
                       None if tta is None or math.isnan(tta) else tta >= FAR_TARGET_S,
                       f"{_f(tta, 2)} s at {_pct(far.get('far'))} false alarms"))
    return checks


def _target_rows(parts: dict) -> list[str]:
    names = [n for n in RECIPES if target_checks(parts, n)]
    if not names:
        return []
    per = {n: {c[0]: c for c in target_checks(parts, n)} for n in names}
    targets = list(dict.fromkeys(c for n in names for c in per[n]))
    lines = ["## Issue 11 targets", "",
             "Closed loop with `warning-aeb` at each checkpoint's stored operating point; the numbers come from the "
             "tables below (median leads from their episode lists, an unwarned crash counting 0); the objects "
             "reference is checked against the same targets for comparison. The closed-loop frame-time target is "
             "measured by the camera / model-stream benches, not here.", "",
             "| target | " + " | ".join(LABELS.get(n, n) for n in names) + " |", "|---" * (len(names) + 1) + "|"]
    for target in targets:
        cells = []
        for n in names:
            c = per[n].get(target)
            cells.append("–" if c is None else f"{_verdict(c[1])} ({c[2]})")
        lines.append(f"| {target} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _read_parts(out: Path) -> tuple[dict, list[str]]:
    """The stage JSONs in ``out`` of this bench's layout, and the names of those skipped (another layout)."""
    parts, skipped = {}, []
    for s in STAGES:
        f = out / f"{s}.json"
        if f.is_file():
            doc = json.loads(f.read_text())
            (parts.__setitem__(s, doc) if doc.get("format") == FORMAT else skipped.append(f.name))
    return parts, skipped


def render(out: Path, target: Path, notes: Path | None = None) -> str:
    """Markdown of every stage JSON in ``out``, then the hand-written ``notes`` (default ``bench/RESULTS-notes.md``)."""
    parts, skipped = _read_parts(out)
    lines = ["# Measured results of the shipped anticipation models", "",
             "Written by `bench/anticipation.py` from `bench/out/*.json`; every number below comes from the command "
             "given with it, on this 2-core CPU machine shared with other jobs (wall times are indicative only). "
             "`model` is the object-level pixel model (`model/recipes/default.yaml`), `objects` the perception-free "
             "reference on the object-list sensor's readings (`model/recipes/objects.yaml`).", "",
             "Reproduce everything: `make model` (rebuilds both checkpoints from their recipes), then",
             "`python bench/anticipation.py --stage offline --stage closed --stage threshold --stage window --stage text "
             "--stage report`.", ""]
    if skipped:
        lines += [f"(Skipped stage files of an older layout: {', '.join(skipped)}; rerun those stages.)", ""]
    lines += _target_rows(parts)
    if "offline" in parts:
        models = parts["offline"]["models"]
        lines += ["## Offline, held-out test clips", ""]
        for name, p in models.items():
            lines += _offline_section(name, p)
        lines += _build_rows(models)
    titles = {"demo": "demo suite", "catalogue": "car catalogue", "vru": "pedestrians, cyclists and motorcycles",
              "test": "held-out test suites"}
    for which in CAMPAIGNS:
        if which not in parts.get("closed", {}):
            continue
        camp = parts["closed"][which]
        runs = _ordered(camp["runs"])
        stages = "--stage closed"
        if which == "demo" and "threshold" in parts:
            runs.update(_ordered(parts["threshold"]["demo"]["runs"]))
            stages += " --stage threshold"
        lines += [f"## Closed loop, {titles[which]} ({', '.join(f'`{f}`' for f in camp['files'])})", "",
                  f"Command: `python bench/anticipation.py {stages}`, the equivalent of (each run with `--out` of its "
                  f"own and one `--cache` per campaign):", "",
                  *[f"* {name}: {_command(camp['files'], r)}" for name, r in runs.items()], "",
                  *_overall_rows(runs), "",
                  "Per family (crash families: avoided, warned, warning lead; look-alikes: false warnings):", "",
                  *_family_rows(runs), ""]
    abl = {**parts.get("window", {}), **parts.get("text", {})}
    abl.pop("format", None)
    if abl and "offline" in parts and "model" in parts["offline"]["models"]:
        base = parts["offline"]["models"]["model"]["modes"]
        lines += ["## Ablations of the pixel model (offline, same held-out clips)", "",
                  "Commands: `python bench/anticipation.py --stage window --stage text` (retrain the pixel recipe's "
                  "temporal model on its features, object slots and encoders with one change; the σ(τ) threshold "
                  "ablation is in the demo tables above).", "",
                  "| variant | AP (seconds) | mTTA (seconds) [s] | TTA at 5 % FA [s] | AP (ustring) | mTTA (ustring) [s] | "
                  "train+eval [s] |", "|---|---|---|---|---|---|---|"]

        def row(label: str, modes: dict, seconds: str) -> str:
            s, u = modes["seconds"], modes["ustring"]
            return (f"| {label} | {_f(s['ap'])} | {_f(s['mtta'])} | {_f((s.get('far') or {}).get('tta_s'), 2)} | "
                    f"{_f(u['ap'])} | {_f(u['mtta'])} | {seconds} |")

        lines.append(row(f"shipped (W = {load_recipe(RECIPES['model']).train.window}, text on)", base, "–"))
        lines += [row(name, r["modes"], f"{r['seconds']:.0f}") for name, r in abl.items()]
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
