"""CLI commands: ``dataset generate|pretrain|features|export|info`` and ``build-model`` (registered by :func:`register`)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

dataset_app = typer.Typer(
    name="dataset",
    help=("Simulator clips for training and evaluating anticipation models: generate them from randomised "
          "scenarios, pretrain the simcnn encoder on their ground truth, extract features, export to DAD layouts.\n\n"
          "Typical session:\n\n"
          "  testbed dataset generate --suite scenarios/train/ --episodes 800 --out data/sim --split train\n\n"
          "  testbed dataset pretrain --dataset data/sim --out data/sim/simcnn.safetensors\n\n"
          "  testbed dataset features --dataset data/sim --split train --weights data/sim/simcnn.safetensors\n\n"
          "  testbed train --dataset sim:data/sim --encoder-weights data/sim/simcnn.safetensors"),
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _bar(console: Console) -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), TextColumn("{task.fields[info]}"), console=console)


@dataset_app.command("generate")
def generate_cmd(
    suite: list[Path] = typer.Option(..., "--suite", "-s", help="Suite files or folders (e.g. scenarios/train/)."),
    out: Path = typer.Option(..., "--out", "-o", help="Dataset root; clips go to OUT/SPLIT/."),
    split: str = typer.Option("train", "--split", help="Split folder name (train, test, ...)."),
    episodes: Optional[int] = typer.Option(None, "--episodes", "-n",
                                           help="Clips to make (default: one per scenario; more cycle with new seeds)."),
    fps: int = typer.Option(20, "--fps", help="Clip frame rate [Hz]; scenarios must run at it."),
    frames: int = typer.Option(100, "--frames", help="Frames per clip."),
    align: str = typer.Option("dad", "--align", help="dad: contact at frame 90 of 100; ccd: contact in the last 2 s."),
    size: int = typer.Option(112, "--size", help="Stored frame size [px] (the simcnn input)."),
    negative_after_s: float = typer.Option(1.0, "--negative-after-s",
                                           help="A negative clip ends 0..this many seconds after its most critical "
                                                "moment [s]."),
    seed: int = typer.Option(0, "--seed", help="Offset of every episode seed (use another one for held-out splits)."),
    workers: int = typer.Option(1, "--workers", "-j", help="Processes (clips identical for any number)."),
) -> None:
    """Roll out scenarios without intervention and cut labelled dashcam clips (resumes an interrupted run).

    A rollout that collides is a positive (toa = contact frame), any other a negative (the window around its
    most critical moment). Frames after contact repeat the contact frame.

    Example:

      testbed dataset generate --suite scenarios/train/ --episodes 800 --fps 20 --frames 100 --align dad --out data/sim
    """
    from envs.suite import load_suites  # loaded when the command runs: `testbed --help` stays light
    from testbed.clips import ClipSpec, generate_clips, plan_clips

    spec = ClipSpec(fps=fps, frames=frames, align=align, size=size, negative_after_s=negative_after_s)
    suites = load_suites([str(p) for p in suite])
    total = len(plan_clips(suites, episodes, seed))
    console = Console(stderr=True)
    counts = {"pos": 0}
    with _bar(console) as bar:
        task = bar.add_task(f"clips → {out / split}", total=total, info="")

        def on_clip(clip_id: str, label: int) -> None:
            counts["pos"] += label
            bar.update(task, advance=1, info=f"{counts['pos']} positive")

        summary = generate_clips(suites, out, split, spec, episodes, seed, workers, on_clip)
    Console().print(f"{summary['clips']} clips ({summary['positives']} positive, "
                    f"{summary['clips'] - summary['positives']} negative) in {summary['folder']}  "
                    f"data config {summary['identity']['sha256'][:16]}")


@dataset_app.command("pretrain")
def pretrain_cmd(
    dataset: Path = typer.Option(..., "--dataset", "-d", help="Dataset root of generated clips."),
    out: Path = typer.Option(..., "--out", "-o", help="Encoder weights to write (.safetensors)."),
    split: str = typer.Option("train", "--split", help="Split to draw frames from."),
    frames_per_clip: int = typer.Option(8, help="Frames drawn per clip."),
    epochs: int = typer.Option(4, help="Epochs over the drawn frames."),
    batch_size: int = typer.Option(64, help="Frames per step."),
    lr: float = typer.Option(2e-3, help="Peak learning rate (one-cycle)."),
    seed: int = typer.Option(0, help="Seed of the draw, initialisation and shuffling."),
) -> None:
    """Pretrain the simcnn frame encoder on per-frame ground truth (lead, gap, brake light, indicator, ...).

    Example:

      testbed dataset pretrain --dataset data/sim --out data/sim/simcnn.safetensors
    """
    from model.pretrain import PretrainConfig, pretrain_simcnn  # loaded when the command runs: `testbed --help` stays light

    result = pretrain_simcnn(PretrainConfig(dataset=dataset, out=out, split=split, frames_per_clip=frames_per_clip,
                                            epochs=epochs, batch_size=batch_size, lr=lr, seed=seed))
    Console().print(signal_table(result))


def signal_table(result: dict) -> Table:
    """Validation accuracy / MAE of each pretraining target beside the best constant guess."""
    from model.pretrain import BINARY  # loaded when the command runs: `testbed --help` stays light

    table = Table(title=f"simcnn pretraining: {result['val_frames']} validation frames — {result['weights']}")
    for col in ("target", "metric", "encoder", "constant guess"):
        table.add_column(col, justify="left" if col in ("target", "metric") else "right")
    for name, value in result["val"].items():
        table.add_row(name, "balanced accuracy" if name in BINARY else "MAE", f"{value:.3f}", f"{result['chance'][name]:.3f}")
    return table


@dataset_app.command("features")
def features_cmd(
    dataset: Path = typer.Option(..., "--dataset", "-d", help="Dataset root of generated clips."),
    split: str = typer.Option("train", "--split", help="Split to encode."),
    weights: Optional[Path] = typer.Option(None, "--weights", help="simcnn weights (default: seeded random)."),
    tag: str = typer.Option("simcnn", "--tag", help="Name of the feature set (OUT/SPLIT/features/TAG/)."),
) -> None:
    """Encode every clip of a split with the frozen simcnn encoder (the input of testbed train).

    Example:

      testbed dataset features --dataset data/sim --split test --weights data/sim/simcnn.safetensors
    """
    from model.pretrain import extract_features  # loaded when the command runs: `testbed --help` stays light

    target = extract_features(dataset, split, weights, tag)
    Console().print(f"features in {target}")


@dataset_app.command("export")
def export_cmd(
    dataset: Path = typer.Option(..., "--dataset", "-d", help="Dataset root of generated clips (with features)."),
    split: str = typer.Option(..., "--split", help="Split to export."),
    fmt: str = typer.Option(..., "--format", "-f", help="dad (UString's DAD per-video npz) or paper (ffeat/label/id)."),
    out: Path = typer.Option(..., "--out", "-o", help="Export root."),
    features: str = typer.Option("auto", "--features", help="Feature-set tag (auto: the only one)."),
    phase: Optional[str] = typer.Option(None, "--phase", help="training or testing (default from the split)."),
) -> None:
    """Export a split's features in the layouts of DAD (UString/DSTA) or the Dual-Branch paper.

    The result loads with `testbed eval --dataset dad:OUT` or `paper:OUT`.

    Example:

      testbed dataset export --dataset data/sim --split test --format dad --out out/sim-dad
    """
    from testbed.clips import export_clips  # loaded when the command runs: `testbed --help` stays light

    result = export_clips(dataset, split, fmt, out, features, phase)
    Console().print(f"{result['clips']} clips ({result['encoder']} features) → {result['out']} [{result['phase']}]")


@dataset_app.command("info")
def info_cmd(
    dataset: Path = typer.Argument(..., help="Dataset root of generated clips."),
    split: str = typer.Option("train", "--split", help="Split to describe."),
) -> None:
    """Clips per family: positives, negatives, padded clips, conditions.

    Example:

      testbed dataset info data/sim --split test
    """
    from model.datasets.sim import clip_files, read_clip, split_dir  # loaded when the command runs: `testbed --help` stays light

    rows: dict[str, list[int]] = {}
    for f in clip_files(split_dir(dataset, split)):
        head = read_clip(f, ("label", "meta"))
        row = rows.setdefault(head["meta"]["family"], [0, 0, 0])
        row[0 if int(head["label"]) else 1] += 1
        row[2] += int(head["meta"].get("padded_start", 0) > 0)
    table = Table(title=f"{dataset}/{split}")
    for col in ("family", "positive", "negative", "padded start"):
        table.add_column(col, justify="left" if col == "family" else "right")
    for family, (pos, neg, pad) in sorted(rows.items()):
        table.add_row(family, str(pos), str(neg), str(pad))
    table.add_row("[b]all[/]", *(str(sum(r[i] for r in rows.values())) for i in range(3)))
    Console().print(table)


def build_model_cmd(
    recipe: Path = typer.Option(Path("model/recipes/default.yaml"), "--recipe", "-r", help="Recipe file."),
    workers: int = typer.Option(2, "--workers", "-j", help="Clip-generation processes (same bytes for any number)."),
) -> None:
    """Reproduce a shipped model from its recipe: generate clips → pretrain the encoders its inputs need (simcnn
    only where the model reads frame features; the crop encoder for object slots) → features / object slots →
    the state estimator (``inputs: estimated``) → train → evaluate → choose the operating point closed-loop.

    Every stage resumes from what is already on disk, so an interrupted run picks up where it stopped. The
    checkpoint's metadata records the recipe's and the data config's SHA-256 and each stage's time.

    Example:

      testbed build-model --recipe model/recipes/default.yaml      # the pixel model (what `make model` runs first)
      testbed build-model --recipe model/recipes/objects.yaml      # the perception-free reference, on the same clips
    """
    from testbed.recipe import build_model, load_recipe  # loaded when the command runs: `testbed --help` stays light

    result = build_model(load_recipe(recipe), workers=workers, console=Console(stderr=True))
    Console().print(result["table"])
    Console().print(f"checkpoint {result['checkpoint']}  recipe {result['recipe_sha256'][:16]}  "
                    f"data {result['data_sha256'][:16]}")
    Console().print("stage times: " + ", ".join(f"{k} {v:.0f} s" for k, v in result["seconds"].items()))


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.add_typer(dataset_app, name="dataset")
    app.command("build-model")(build_model_cmd)
