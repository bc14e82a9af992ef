"""The training recipe of a shipped model: one YAML file → clips → pretrained simcnn → features → Dual-Branch
checkpoint → held-out metrics. ``make model`` runs :func:`build_model` on ``model/recipes/default.yaml``.

Every stage resumes from disk (clips and features already written are kept, a pretrained encoder with the same
settings is reused), so a rerun after an interruption finishes the job. The checkpoint's metadata gains a
``recipe`` block: the SHA-256 of the recipe (canonical JSON of the validated file, so comments do not count) and of
the data config (suites' scenario hashes, clip spec, episode counts and seeds), the pretraining and held-out
metrics. The same recipe on the same thread count gives the same checkpoint bytes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from pathlib import Path
from typing import Any, Literal, get_type_hints

import torch
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table
from safetensors.torch import load_file, save_file

from envs.errors import InputError
from envs.suite import load_suites
from model.checkpoint import file_sha256, read_metadata
from model.dual_branch import READOUTS
from model.pretrain import PretrainConfig, extract_features, pretrain_crops, pretrain_simcnn, pretrain_state, states_current
from model.train import NEUTRAL_FIELDS, TrainConfig, evaluate_checkpoint, train
from testbed.clips import ClipSpec, generate_clips, plan_clips
from testbed.selection import SelectionGrid, policy_spec, select_operating_point

RECIPE_FORMAT = "testbed-recipe/1"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ClipsBlock(_Model):
    """Clip shape (see :class:`testbed.clips.ClipSpec`)."""

    fps: int = 20
    frames: int = 100
    align: str = "dad"
    size: int = 112
    negative_after_s: float = 1.0


class SplitBlock(_Model):
    """One generated split: suite files or folders, clip count and episode-seed offset."""

    suites: list[str] = Field(min_length=1)
    episodes: int | None = Field(None, ge=1)
    seed: int = Field(0, ge=0)


class DataBlock(_Model):
    """The recipe's ``data`` block: where the clips go and how they are generated."""

    root: str
    clips: ClipsBlock = Field(default_factory=ClipsBlock)
    splits: dict[str, SplitBlock]


def _config_block(name: str, config_cls: type, fields: tuple[str, ...], doc: str) -> type[_Model]:
    """A recipe block whose fields, types and defaults are those of the dataclass ``config_cls`` it feeds, so the
    recipe file and the code cannot drift apart."""
    hints = get_type_hints(config_cls)
    defaults = {f.name: f.default for f in dataclasses.fields(config_cls)}
    block = create_model(name, __base__=_Model, **{n: (hints[n], defaults[n]) for n in fields})  # type: ignore[call-overload]  # fields built at run time
    block.__doc__ = doc
    return block


PretrainBlock = _config_block(
    "PretrainBlock", PretrainConfig, ("frames_per_clip", "epochs", "batch_size", "lr", "weight_decay", "seed",
                                      "crops_per_clip", "crop_epochs", "state_epochs", "state_folds",
                                      "state_members"),
    "Fields of :class:`model.pretrain.PretrainConfig`.")
TrainBlock = _config_block(
    "TrainBlock", TrainConfig,
    ("text_encoder", "epochs", "batch_size", "lr", "threshold_lr", "weight_decay", "val_fraction", "seed",
     "hidden_dim", "num_heads", "window", "dropout", "mil_k", "aux_weight", "select_by", "frame_features",
     "modality_dropout", "mirror", "kinematics", "members"),
    "Fields of :class:`model.train.TrainConfig` (dataset, paths and the encoder come from the recipe).")


class SelectBlock(_Model):
    """Closed-loop choice of the operating point (:mod:`testbed.selection`) on validation suites of its own."""

    suites: list[str] = Field(min_length=1)
    thresholds: list[float] = Field(default=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98],
                                    min_length=1)
    debounce: list[tuple[int, int]] = Field(default=[(1, 1), (2, 3), (3, 5)], min_length=1)
    hold_s: list[float] = Field(default=[0.0, 1.0], min_length=1)
    max_false_warnings: int = Field(1, ge=0)
    finalists: int = Field(3, ge=1)
    readouts: list[Literal[READOUTS]] = Field(default=["accident"], min_length=1)  # type: ignore[valid-type]


STATE_FIELDS = ("state_epochs", "state_folds", "state_members")
"""Pretraining fields of the state estimator alone (added after the first recipes were built)."""
NEUTRAL_DEFAULTS: dict[tuple[str, str], Any] = {
    **{("train", name): value for name, value in NEUTRAL_FIELDS.items() if name in TrainBlock.model_fields},
    **{("pretrain", f.name): f.default for f in dataclasses.fields(PretrainConfig) if f.name in STATE_FIELDS}}
"""(block, field) → the value at which a later-added field changes nothing: left out of :meth:`Recipe.sha256`."""


class Recipe(_Model):
    """A model recipe file.

    :param name: recipe name
    :param data: where clips go, their shape, and the splits to generate (``train`` trains, ``test`` is held out)
    :param inputs: what the temporal model reads: ``frame`` (frame features only, the paper's variant), ``pixel``
        (frame features and per-object box geometry and crop features from the detector sensor model),
        ``estimated`` (those per-object pixel features through the state estimator, :mod:`model.encoders.state`:
        per object what the object-list sensor would read, estimated from its boxes and crop) or ``sensor``
        (per-object readings of the object-list sensor only: the perception-free ``objects`` reference)
    :param pretrain: simcnn and crop-encoder pretraining settings
    :param train: temporal-model training settings
    :param ego: the ego's own speed and acceleration (what its CAN bus gives) join every object slot
        (object inputs only: ``pixel``, ``estimated``, ``sensor``)
    :param select: closed-loop selection of the operating point (None = keep the learned threshold)
    :param out: folder of the shipped checkpoint (``model.safetensors`` and ``model.json``)
    :param threads: torch threads (the checkpoint bytes depend on it)
    """

    format: str = RECIPE_FORMAT
    name: str
    description: str = ""
    data: DataBlock
    inputs: Literal["frame", "pixel", "estimated", "sensor"] = "frame"
    pretrain: PretrainBlock = Field(default_factory=PretrainBlock)  # type: ignore[valid-type]  # a model built at import
    train: TrainBlock = Field(default_factory=TrainBlock)  # type: ignore[valid-type]  # a model built at import
    ego: bool = False
    select: SelectBlock | None = None
    out: str
    threads: int = Field(2, ge=1, le=64)
    path: str = ""

    def sha256(self) -> str:
        """Hash of everything that defines the model (the file's location excluded). A field added after recipes
        were built (:data:`NEUTRAL_DEFAULTS`) counts only away from the default that trains as before, so a
        checkpoint built before the field existed still matches its recipe."""
        body = self.model_dump(mode="json", exclude={"path", "description"})
        for (block, name), neutral in NEUTRAL_DEFAULTS.items():
            if body.get(block, {}).get(name) == neutral:
                del body[block][name]
        return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def load_recipe(path: str | Path) -> Recipe:
    """Read and validate a recipe file; problems raise :class:`InputError` naming file and field."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such file", file=str(path)) from None
    except (OSError, yaml.YAMLError) as err:
        raise InputError(f"cannot read YAML: {str(err).splitlines()[0]}", file=str(path)) from None
    if not isinstance(data, dict):
        raise InputError("must be a mapping", file=str(path))
    try:
        recipe = Recipe.model_validate({**data, "path": str(path)})
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        raise InputError(first["msg"], file=str(path), field=".".join(map(str, first["loc"]))) from None
    if recipe.format != RECIPE_FORMAT:
        raise InputError(f"unsupported format (expected {RECIPE_FORMAT})", file=str(path), field="format")
    if recipe.ego and recipe.inputs == "frame":
        raise InputError("the ego's speed and acceleration join object slots: needs inputs pixel, estimated or sensor",
                         file=str(path), field="ego")
    for split in ("train", "test"):
        if split not in recipe.data.splits:
            raise InputError(f"needs a {split!r} split", file=str(path), field="data.splits")
    return recipe


def _stage(console: Console, text: str) -> float:
    console.print(f"[bold]▶ {text}[/]")
    return time.perf_counter()


def _metrics_table(title: str, modes: dict[str, dict]) -> Table:
    table = Table(title=title)
    for col in ("mode", "AP", "mTTA (s)", "TTA@R80 (s)", "P@R80"):
        table.add_column(col, justify="left" if col == "mode" else "right")
    for mode, m in modes.items():
        table.add_row(mode, f"{m['ap']:.4f}", f"{m['mtta']:.3f}", f"{m['tta_r80']:.3f}", f"{m['p_r80']:.3f}")
    return table


def stamp_checkpoint(src: Path, dest: Path, extra: dict[str, Any]) -> dict:
    """Copy a checkpoint to ``dest`` with ``extra`` merged into its metadata; also write ``dest`` as ``.json``."""
    meta = {**read_metadata(src), **extra}
    dest.parent.mkdir(parents=True, exist_ok=True)
    save_file(load_file(str(src)), str(dest), metadata={"testbed": json.dumps(meta, sort_keys=True)})
    dest.with_suffix(".json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return meta


def _done(console: Console, t0: float) -> float:
    """Seconds since ``t0``, printed as the stage's time."""
    seconds = time.perf_counter() - t0
    console.print(f"  [dim]{seconds:.0f} s[/]")
    return seconds


def _reuse_or_run(stamp: Path, key: dict, weights: Path, run, console: Console,
                  what: str = "the pretrained encoder", current=lambda: True) -> dict:
    """A stage that writes ``weights``: reuse them when ``stamp`` records the same ``key`` and their digest (and
    ``current()`` holds: what else the stage wrote is still there and up to date), else run (``run`` returns a dict
    with ``weights_sha256``) and record it."""
    done = json.loads(stamp.read_text()) if stamp.is_file() else None
    if done is not None and done.get("key") == key and weights.is_file() and \
            done["result"]["weights_sha256"] == file_sha256(weights) and current():
        console.print(f"  reusing {what}")
        return {**done["result"], "reused": True}
    result = run()
    stamp.write_text(json.dumps({"key": key, "result": result}, indent=1, sort_keys=True))
    return result


SIMCNN_WEIGHTS, CROP_WEIGHTS, STATE_WEIGHTS = "simcnn.safetensors", "cropcnn.safetensors", "state.safetensors"
"""File names of the pretrained frame and crop encoders and of the state estimator under the recipe's data root."""
CROP_INPUTS = ("pixel", "estimated")
"""Inputs read off each detected object's crop (they need the crop encoder)."""
INPUT_DATASET_KWARGS = {"frame": {"features": "simcnn"}, "pixel": {"features": "simcnn", "objects": "pixel"},
                        "estimated": {"features": "simcnn", "objects": "estimated"}, "sensor": {"objects": "sensor"}}
"""The ``sim`` dataset options that give the temporal model the inputs a recipe names (``Recipe.inputs``)."""


def _encoder_key(config: PretrainConfig) -> dict[str, Any]:
    """What the simcnn and crop-encoder stages depend on: the pretraining block less the state estimator's fields
    (a change there refits only the estimator)."""
    return {k: v for k, v in config.to_dict().items() if k not in STATE_FIELDS}


OBJECTS_TAG = "objects"
"""Feature folder of a recipe whose model reads no frame features: its object slots beside T×0 frame features."""


def reads_frames(recipe: Recipe) -> bool:
    """Whether the recipe's model reads frame features (then simcnn is pretrained and every frame encoded)."""
    return recipe.inputs == "frame" or (recipe.inputs != "sensor" and recipe.train.frame_features)  # type: ignore[attr-defined]  # a model built at import


def feature_tag(recipe: Recipe) -> str | None:
    """The feature folder the recipe's training reads (None: objects-only ``sensor`` items)."""
    if recipe.inputs == "sensor":
        return None
    return INPUT_DATASET_KWARGS[recipe.inputs]["features"] if reads_frames(recipe) else OBJECTS_TAG


def dataset_kwargs(recipe: Recipe) -> dict[str, Any]:
    """The ``sim`` dataset options of the recipe's inputs (training, scoring and :func:`model.train.predict`)."""
    kwargs = {**INPUT_DATASET_KWARGS[recipe.inputs], **({"ego": True} if recipe.ego else {})}
    if recipe.inputs != "sensor":
        kwargs["features"] = feature_tag(recipe)
    return kwargs


def train_config(recipe: Recipe, out: Path, **overrides: Any) -> TrainConfig:
    """The temporal-model training run of the recipe, writing ``out``: its data root's clips, the pretrained encoders
    its inputs need and its ``train`` block, with ``overrides`` replacing fields of that block (the bench's
    retrained ablations)."""
    root = Path(recipe.data.root)
    return TrainConfig(dataset=f"sim:{root}", out=out, split="train",
                       encoder_weights=root / SIMCNN_WEIGHTS if reads_frames(recipe) else None,
                       crop_weights=root / CROP_WEIGHTS if recipe.inputs in CROP_INPUTS else None,
                       state_weights=root / STATE_WEIGHTS if recipe.inputs == "estimated" else None,
                       cache_dir=root / "textbank", dataset_kwargs=dataset_kwargs(recipe),
                       **{**recipe.train.model_dump(), **overrides})  # type: ignore[attr-defined]  # a model built at import


def build_model(recipe: Recipe, workers: int = 2, console: Console | None = None) -> dict:
    """Run the recipe end to end; returns ``{"checkpoint", "recipe_sha256", "data_sha256", "test", "table",
    "seconds"}`` (seconds per stage)."""
    console = console or Console(stderr=True)
    torch.set_num_threads(recipe.threads)
    root = Path(recipe.data.root)
    spec = ClipSpec(**recipe.data.clips.model_dump())
    seconds: dict[str, float] = {}
    reused: list[str] = []  # stages taken from disk: their seconds are a check, not their cost
    identities = {}
    for split, block in recipe.data.splits.items():
        t0 = _stage(console, f"clips: {split} ({block.episodes or 'all'} from {', '.join(block.suites)})")
        suites = load_suites(block.suites)
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                      console=console) as bar:
            task = bar.add_task(split, total=len(plan_clips(suites, block.episodes, block.seed)))
            summary = generate_clips(suites, root, split, spec, block.episodes, block.seed, workers,
                                     lambda _id, _label: bar.advance(task))  # noqa: B023 - called within this iteration
        identities[split] = summary["identity"]["sha256"]
        console.print(f"  {summary['clips']} clips, {summary['positives']} positive")
        seconds[f"clips_{split}"] = _done(console, t0)
        if summary["generated"] == 0:
            reused.append(f"clips_{split}")
    data_sha = hashlib.sha256(json.dumps(identities, sort_keys=True).encode()).hexdigest()

    pre: dict[str, Any] = {}
    weights = crop_weights = None
    pcfg = PretrainConfig(dataset=root, out=root / SIMCNN_WEIGHTS, split="train", **recipe.pretrain.model_dump())  # type: ignore[attr-defined]  # a model built at import
    tag = feature_tag(recipe)
    if reads_frames(recipe):
        t0 = _stage(console, "pretraining simcnn on per-frame ground truth")
        weights = pcfg.out
        pre["simcnn"] = _reuse_or_run(root / "simcnn.json", {"pretrain": _encoder_key(pcfg), "data": identities["train"]},
                                      weights, lambda: pretrain_simcnn(pcfg), console)
        seconds["pretrain"] = _done(console, t0)
        reused += ["pretrain"] if pre["simcnn"].get("reused") else []
    if recipe.inputs in CROP_INPUTS:
        t0 = _stage(console, "pretraining the crop encoder on per-object lamps and false positives")
        crop_weights = root / CROP_WEIGHTS
        pre["crops"] = _reuse_or_run(root / "cropcnn.json", {"pretrain": _encoder_key(pcfg), "data": identities["train"]},
                                     crop_weights, lambda: pretrain_crops(pcfg, crop_weights), console)
        seconds["pretrain_crops"] = _done(console, t0)
        reused += ["pretrain_crops"] if pre["crops"].get("reused") else []
    if tag is not None:
        t0 = _stage(console, "extracting frozen features" if reads_frames(recipe) else
                    "extracting the object slots (the model reads no frame features: no frame is encoded)")
        for split in recipe.data.splits:
            extract_features(root, split, weights, tag, crop_weights=crop_weights, frames=reads_frames(recipe))
        seconds["features"] = _done(console, t0)
    if recipe.inputs == "estimated":
        t0 = _stage(console, "pretraining the state estimator on per-object exact states (out-of-fold estimates)")
        state_weights, others = root / STATE_WEIGHTS, [s for s in recipe.data.splits if s != "train"]
        pre["state"] = _reuse_or_run(root / "state.json", {"pretrain": pcfg.to_dict(), "data": identities["train"],
                                                           "crops": pre["crops"]["weights_sha256"]},
                                     state_weights, lambda: pretrain_state(pcfg, state_weights, others, str(tag)),
                                     console, "the state estimator and its estimates",
                                     lambda: states_current(root, list(recipe.data.splits), state_weights, str(tag)))
        seconds["pretrain_state"] = _done(console, t0)
        reused += ["pretrain_state"] if pre["state"].get("reused") else []

    t0 = _stage(console, f"training the Dual-Branch model ({recipe.inputs} inputs)")
    raw = root / f"{recipe.name}.raw.safetensors"
    kwargs = dataset_kwargs(recipe)
    tcfg = train_config(recipe, raw)
    key = {"train": tcfg.to_dict(), "data": identities["train"], "threads": recipe.threads,
           "encoders": {k: v.get("weights_sha256") for k, v in pre.items()}}
    trained = _reuse_or_run(root / f"{recipe.name}.raw.json", key, raw,
                            lambda: {"weights_sha256": file_sha256(train(tcfg))}, console, "the trained model")
    seconds["train"] = _done(console, t0)
    reused += ["train"] if trained.get("reused") else []

    t0 = _stage(console, "scoring the held-out test split")
    test = evaluate_checkpoint(raw, f"sim:{root}", "test", dataset_kwargs=kwargs)
    seconds["test"] = _done(console, t0)

    extra: dict[str, Any] = {}
    if recipe.select is not None:
        t0 = _stage(console, f"choosing the operating point closed-loop on {', '.join(recipe.select.suites)}")
        sel = recipe.select
        grid = SelectionGrid(tuple(sel.thresholds), tuple((d[0], d[1]) for d in sel.debounce), tuple(sel.hold_s),
                             sel.max_false_warnings, sel.finalists, readouts=tuple(sel.readouts))
        chosen = select_operating_point(raw, sel.suites, root / f"select-{recipe.name}", grid, workers, console)
        extra["operating_point"] = dataclasses.asdict(chosen.point)
        extra["readout"] = chosen.readout
        extra["selection"] = chosen.to_dict()
        console.print(f"  chosen: read-out {chosen.readout}, {policy_spec(chosen.point)}")
        seconds["select"] = _done(console, t0)

    dest = Path(recipe.out) / "model.safetensors"
    extra["recipe"] = {"name": recipe.name, "file": recipe.path, "sha256": recipe.sha256(), "data_sha256": data_sha,
                       "splits": identities, "inputs": recipe.inputs,
                       "pretrain": {k: {f: v[f] for f in ("val", "weights_sha256") if f in v} for k, v in pre.items()},
                       "test": {"modes": test["modes"], "data": test["data"]}, "seconds": seconds,
                       "reused_stages": reused}
    stamp_checkpoint(raw, dest, extra)
    return {"checkpoint": str(dest), "recipe_sha256": extra["recipe"]["sha256"], "data_sha256": data_sha,
            "test": test["modes"], "seconds": seconds,
            "table": _metrics_table(f"held-out test split — {test['data']['videos']} clips, "
                                    f"{test['data']['positives']} positive", test["modes"])}
