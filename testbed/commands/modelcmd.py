"""CLI commands of the anticipation model: ``train``, ``eval``, ``model-info``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
import yaml
from rich.console import Console
from rich.table import Table

from envs.errors import InputError

MODE_HELP = "ustring (published UString/DSTA semantics), paper (the paper's evaluator), seconds (clean TTA in s), or all"


def _kv(values: list[str], flag: str) -> dict:
    """``key=value`` options → dict (numbers parsed)."""
    out: dict = {}
    for item in values:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(f"expected key=value (got {item!r})", field=flag)
        out[key] = yaml.safe_load(value)
    return out


def _far_line(f: dict) -> str:
    """One line of :func:`model.metrics.tta_at_far`'s operating point."""
    if f["n_neg"] == 0:
        return f"at {f['rate']:.1%} false alarms: undefined (no negative clip)"
    return (f"at {f['rate']:.1%} false alarms (threshold p >= {f['threshold']:.4f}, {f['far']:.1%} of "
            f"{f['n_neg']} negatives alarm): recall {f['recall']:.3f} ({f['n_alarmed']}/{f['n_pos']}), mean TTA "
            f"{f['tta_s']:.3f} s (unwarned = 0), {f['tta_alarmed_s']:.3f} s over the warned")


def train_cmd(
    dataset: str = typer.Option(..., "--dataset", help="KIND:PATH of per-frame features: dad, ccd, a3d, paper, sim."),
    out: Path = typer.Option(Path("out/model.safetensors"), "--out", help="Checkpoint file to write."),
    split: str = typer.Option("train", "--split", help="Training split; validation is drawn from it."),
    text_bank: Optional[Path] = typer.Option(None, "--text-bank",
                                             help="Saved text bank (.npz); default: built-in reports (with --resume: "
                                                  "the parent's bank; a given bank replaces it)."),
    resume: Optional[Path] = typer.Option(None, "--resume",
                                          help="Continue training from this checkpoint (its weights, τ and loss "
                                               "weights; a fresh optimiser). Its model shape is kept: --window, "
                                               "--hidden-dim and --heads are ignored."),
    text_encoder: str = typer.Option("minilm", "--text-encoder",
                                     help="Encoder for the built-in reports: minilm, openclip:ARCH[:PRETRAINED], "
                                          "longclip:[ARCH:]FILE."),
    encoder_weights: Optional[Path] = typer.Option(None, "--encoder-weights",
                                                   help="simcnn weights the features came from (default: seed 0)."),
    epochs: int = typer.Option(30, help="Epochs (paper: 30)."),
    batch_size: int = typer.Option(10, help="Clips per batch (paper: 10)."),
    lr: float = typer.Option(1e-3, help="Adam learning rate (paper: 1e-3)."),
    threshold_lr: float = typer.Option(0.1, help="Learning rate of the threshold τ (paper: 0.1)."),
    weight_decay: float = typer.Option(1e-4, help="L2 weight decay (paper: 1e-4)."),
    val_fraction: float = typer.Option(0.1, help="Share of each class held out for checkpoint selection."),
    window: int = typer.Option(50, help="Causal attention window W [frames]."),
    hidden_dim: int = typer.Option(512, help="Model width D (paper: 512)."),
    heads: int = typer.Option(8, help="Attention heads."),
    seed: int = typer.Option(0, help="Seed of initialisation, split and shuffling."),
    limit: Optional[int] = typer.Option(None, help="Use only the first N clips (quick runs)."),
    text_loss: bool = typer.Option(True, "--text-loss/--no-text-loss",
                                   help="Train with the text branch's MIL loss (off = the paper's text-branch ablation)."),
    members: int = typer.Option(1, "--members", help="Train K models (seeds SEED..SEED+K-1, one validation split) "
                                                     "and write them as one ensemble, probabilities averaged."),
    dataset_opt: list[str] = typer.Option([], "--dataset-opt", help="Extra dataset option key=value, e.g. fps=20."),
) -> None:
    """Train the Dual-Branch anticipation model on pre-extracted per-frame features.

    Defaults are the paper's setup (Adam 1e-3, τ lr 0.1, weight decay 1e-4, ReduceLROnPlateau 0.5/3, batch 10,
    30 epochs). The checkpoint is the epoch with the best validation AP; the test split is never used.
    Features must be pre-extracted. In the closed loop (--anticipator model:CHECKPOINT) the frame encoder runs on
    every frame: vgg16 costs about 0.4 s a frame on this CPU (correct but slow), simcnn about 2 ms.

    With --resume the run continues from a checkpoint, optionally with a grown bank (same text encoder and
    embedding size; more rows allowed), and the new checkpoint records the parent's sha256 and both bank hashes.

    Examples:

      testbed train --dataset dad:data/dad --out out/dad.safetensors

      testbed train --dataset dad:data/dad --resume out/dad.safetensors --text-bank grown.npz --out out/r1.safetensors

      testbed train --dataset dad:data/dad --members 3 --out out/dad-x3.safetensors   # an ensemble of three
    """
    from model.train import TrainConfig, train  # loaded when the command runs: `testbed --help` stays light

    config = TrainConfig(dataset=dataset, out=out, split=split, dataset_kwargs=_kv(dataset_opt, "--dataset-opt"),
                         text_bank=text_bank, text_encoder=text_encoder, encoder_weights=encoder_weights,
                         epochs=epochs, batch_size=batch_size, lr=lr, threshold_lr=threshold_lr,
                         weight_decay=weight_decay, val_fraction=val_fraction, window=window, hidden_dim=hidden_dim,
                         num_heads=heads, seed=seed, limit=limit, resume_from=resume, text_loss=text_loss,
                         members=members)
    path = train(config)
    from model.checkpoint import read_metadata  # loaded when the command runs: `testbed --help` stays light

    meta = read_metadata(path)
    val = meta["metrics"]["val"]
    table = Table(title=f"validation at epoch {meta['metrics']['best_epoch']} — {path}")
    for col in ("mode", "AP", "mTTA (s)", "TTA@R80 (s)", "P@R80"):
        table.add_column(col)
    for mode in sorted(val, key=("ustring", "paper", "seconds").index):
        m = val[mode]
        table.add_row(mode, f"{m['ap']:.4f}", f"{m['mtta']:.3f}", f"{m['tta_r80']:.3f}", f"{m['p_r80']:.3f}")
    console = Console()
    console.print(table)
    console.print(f"threshold τ = {meta['threshold']['tau']:.4f}  (P(accident) >= {meta['threshold']['probability']:.4f})")
    if "resume" in meta:
        r = meta["resume"]
        swapped = (f"bank {r['parent_text_bank_hash'][:12]} → {r['text_bank_hash'][:12]} "
                   f"({len(meta['text_bank']['classes'])} classes)" if r["text_bank_swapped"] else "parent's bank kept")
        console.print(f"resumed from {r['parent']} (sha256 {r['parent_sha256'][:12]}); {swapped}")


def eval_cmd(
    checkpoint: Path = typer.Option(..., "--checkpoint", help="Checkpoint written by testbed train."),
    dataset: str = typer.Option(..., "--dataset", help="KIND:PATH of per-frame features."),
    split: str = typer.Option("test", "--split", help="Split to score."),
    mode: str = typer.Option("all", "--mode", help=MODE_HELP),
    far: float = typer.Option(0.05, "--far", help="False-alarm rate of the fixed-false-alarm view: recall and mean "
                                                 "TTA at the threshold where this share of negative clips alarm."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write the metrics as JSON here."),
    dataset_opt: list[str] = typer.Option([], "--dataset-opt", help="Extra dataset option key=value."),
    vgg16_weights: str = typer.Option("", "--vgg16-weights",
                                      help="VGG-16 file for clips of frames under a vgg16 checkpoint (slow: ~0.4 s a "
                                           "frame on this CPU); default: torchvision's cache."),
) -> None:
    """Score a checkpoint on a dataset split: AP, mTTA, TTA@R80, P@R80, and recall / TTA at a fixed false-alarm rate.

    Clips holding frames instead of features are encoded with the checkpoint's frame encoder. The fixed-false-alarm
    line (--far, default 5 %) is one operating point, the same in every mode: the lowest threshold at which at most
    that share of negative clips alarm; TTA = (toa - first alarm)/fps, an unwarned positive counting 0 s (and the
    mean over the warned ones beside it).

    Example:

      testbed eval --checkpoint out/dad.safetensors --dataset dad:data/dad --mode ustring --out out/dad-test.json
    """
    from model.metrics import MODES, check_rate  # loaded when the command runs: `testbed --help` stays light
    from model.train import evaluate_checkpoint

    if mode != "all" and mode not in MODES:
        raise InputError(f"must be one of {', '.join(MODES)} or all (got {mode!r})", field="--mode")
    far = check_rate(far, "--far")
    modes = MODES if mode == "all" else (mode,)
    result = evaluate_checkpoint(checkpoint, dataset, split, modes, _kv(dataset_opt, "--dataset-opt"), progress=True,
                                 vgg16_weights=vgg16_weights, far=far)
    table = Table(title=f"{dataset} [{split}] — {result['data']['videos']} clips, {result['data']['positives']} positive")
    for col in ("mode", "AP", "mTTA (s)", "TTA@R80 (s)", "P@R80"):
        table.add_column(col)
    for name, m in result["modes"].items():
        table.add_row(name, f"{m['ap']:.4f}", f"{m['mtta']:.3f}", f"{m['tta_r80']:.3f}", f"{m['p_r80']:.3f}")
    console = Console()
    console.print(table)
    console.print(_far_line(next(iter(result["modes"].values()))["far"]))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2, sort_keys=True))


def model_info_cmd(
    checkpoint: Optional[Path] = typer.Argument(None, help="Checkpoint to describe (omit to use --config)."),
    config: Optional[Path] = typer.Option(None, "--config",
                                          help="YAML of model fields (input_dim, hidden_dim, num_heads, window, "
                                               "text_dim, num_classes); default: the paper's VGG-16 setup."),
    steps: int = typer.Option(200, help="Streaming steps to time."),
) -> None:
    """Parameters, FLOPs per frame and streaming time per step, beside the paper's 2.10 M / 42.9 MFLOPs.

    Examples:

      testbed model-info out/dad.safetensors

      testbed model-info --config model.yaml      # e.g. "input_dim: 1024\\nwindow: 30"
    """
    from model.checkpoint import load_checkpoint  # loaded when the command runs: `testbed --help` stays light
    from model.dual_branch import DualBranchConfig
    from model.info import default_model, model_info

    if checkpoint is not None and config is not None:
        raise InputError("give a checkpoint or --config, not both", field="model-info")
    meta = None
    if checkpoint is not None:
        ckpt = load_checkpoint(checkpoint)
        model, meta, title = ckpt.model, ckpt.meta, str(checkpoint)
    else:
        fields: dict = {}
        if config is not None:
            try:
                fields = yaml.safe_load(config.read_text()) or {}
            except (OSError, yaml.YAMLError) as err:
                raise InputError(f"cannot read YAML: {err}", file=str(config)) from None
            if not isinstance(fields, dict):
                raise InputError("must be a mapping of model fields", file=str(config))
        try:
            cfg = DualBranchConfig(**fields)
        except (TypeError, ValueError) as err:
            raise InputError(str(err), file=str(config) if config else None, field="config") from None
        model, title = default_model(cfg), f"config {config}" if config else "paper setup (VGG-16 fc7, D=512)"
    info = model_info(model, steps)
    table = Table(title=title)
    for col in ("quantity", "this model", "paper"):
        table.add_column(col)
    table.add_row("parameters (M)", f"{info['params'] / 1e6:.3f}", f"{info['paper_params_m']:.2f}")
    table.add_row("FLOPs per frame (M)", f"{info['mflops_per_frame']:.2f}", f"{info['paper_mflops']:.1f}")
    table.add_row("streaming step (ms, 1 thread)", f"{info['stream_ms_per_step']:.3f}", "11.58 (RTX 4090, incl. VGG)")
    c = model.config
    table.add_row("shape", f"D_in {c.input_dim} → D {c.hidden_dim}, {c.num_heads} heads, W {c.window}, "
                           f"C {c.num_classes}×{c.text_dim}", "")
    members = (meta or {}).get("members", 1)
    if members > 1:
        table.add_row("ensemble", f"{members} members of this shape, their probabilities averaged (one batched step)",
                      "")
    if c.object_dim:
        objects = (meta or {}).get("objects") or {}
        table.add_row("object slots", f"{objects.get('kind', '?')}, {c.object_dim} per slot"
                                      f"{', ego state' if objects.get('ego') else ''}"
                                      f"{', kinematic features' if c.kinematics else ''} (timed with 3 filled)", "")
    if meta is not None:
        table.add_row("encoder / fps", f"{meta['encoder'].get('name')} / {meta['fps']:g}", "")
        point = meta.get("operating_point")
        if point:
            table.add_row("operating point", f"{meta.get('readout') or 'accident'}: threshold {point['threshold']:g}, "
                                             f"{point['k']} of {point['n']}, latch {point['hold_s']:g} s", "")
        table.add_row("threshold", f"τ {meta['threshold']['tau']:.4f} → p {meta['threshold']['probability']:.4f}", "")
        table.add_row("text bank", f"{meta['text_bank']['encoder']} {meta['text_bank']['hash'][:12]}", "")
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.command("train")(train_cmd)
    app.command("eval")(eval_cmd)
    app.command("model-info")(model_info_cmd)
