"""``testbed build-model`` end to end on a tiny recipe of the shipped pixel model's kind (``inputs: estimated``):
every stage runs on real simulator clips, no frame is encoded, the checkpoint runs closed-loop, a rebuild reuses
every stage."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from rich.console import Console

pytestmark = pytest.mark.slow  # clips, three pretrainings, a training and a closed-loop selection

SUITE = """
suite: tiny-build
defaults:
  duration_s: 6
  road: {kind: highway, lanes: 3}
  camera: {width: 64, height: 64}
  ego: {lane: 1, speed_kmh: 54}
scenarios:
  - id: hit
    family: ccrs
    actors: [{id: t, lane: 1, ttc_s: 4.0, speed_kmh: 0}]
    expect: {baseline: collision}
  - id: pass
    family: false-alarm
    actors: [{id: t, lane: 2, ttc_s: 3.0, speed_kmh: 0}]
    expect: {baseline: safe}
"""

RECIPE = """
format: testbed-recipe/1
name: tiny
inputs: estimated
data:
  root: {root}
  clips: {{fps: 20, frames: 100, align: dad, size: 32}}
  splits:
    train: {{suites: [{suite}], episodes: 4, seed: 0}}
    test: {{suites: [{suite}], episodes: 2, seed: 100}}
pretrain: {{batch_size: 8, crops_per_clip: 8, crop_epochs: 1, state_epochs: 2}}
train: {{epochs: 1, hidden_dim: 16, num_heads: 2, window: 8, aux_weight: 1.0, frame_features: false}}
ego: true
select:
  suites: [{suite}]
  thresholds: [0.5]
  debounce: [[1, 1]]
  hold_s: [0.0]
  finalists: 1
out: {out}
threads: 1
"""


def test_estimated_recipe_builds_without_encoding_a_frame_and_rebuilds_from_its_stamps(tmp_path):
    from model.checkpoint import read_metadata
    from model.learned import LearnedAnticipator
    from testbed.recipe import OBJECTS_TAG, build_model, load_recipe

    torch.set_num_threads(1)
    suite = tmp_path / "tiny.yaml"
    suite.write_text(SUITE)
    root, out = tmp_path / "data", tmp_path / "ckpt"
    path = tmp_path / "tiny-recipe.yaml"
    path.write_text(RECIPE.format(root=root, suite=suite, out=out))
    recipe = load_recipe(path)
    quiet = Console(file=open(tmp_path / "log.txt", "w"))  # noqa: SIM115 - closed with the test's tmp_path
    first = build_model(recipe, workers=1, console=quiet)
    assert set(first["seconds"]) == {"clips_train", "clips_test", "pretrain_crops", "features", "pretrain_state",
                                     "train", "test", "select"}  # no simcnn: the model reads no frame features
    assert not (root / "simcnn.safetensors").exists()
    for split, clips in (("train", 4), ("test", 2)):
        folder = root / split / "features" / OBJECTS_TAG
        frames = sorted(p for p in folder.glob("*.npy") if p.name.count(".") == 1)
        assert len(frames) == clips and all(np.load(p).shape == (100, 0) for p in frames)
        assert len(list(folder.glob("*.state.npy"))) == clips and (folder / "state.json").is_file()
    meta = read_metadata(out / "model.safetensors")
    assert meta["objects"]["kind"] == "estimated" and meta["encoder"] == {"name": None, "dim": 0}
    assert meta["recipe"]["sha256"] == recipe.sha256() and "operating_point" in meta
    ant = LearnedAnticipator.from_checkpoint(out / "model.safetensors")
    assert ant.state_estimator is not None and ant.crop_encoder is not None and ant.encoder is None
    # scored on estimates of another state estimator, the metrics would be another pipeline's: refused
    from envs.errors import InputError
    from model.train import evaluate_checkpoint
    from testbed.recipe import dataset_kwargs

    stamp = root / "test" / "features" / OBJECTS_TAG / "state.json"
    good = stamp.read_text()
    stamp.write_text(good.replace(meta["recipe"]["pretrain"]["state"]["weights_sha256"], "0" * 64))
    with pytest.raises(InputError, match="another state estimator"):
        evaluate_checkpoint(out / "model.safetensors", f"sim:{root}", "test", dataset_kwargs=dataset_kwargs(recipe))
    stamp.write_text(good)
    assert evaluate_checkpoint(out / "model.safetensors", f"sim:{root}", "test",
                               dataset_kwargs=dataset_kwargs(recipe))["data"]["videos"] == 2
    again = build_model(recipe, workers=1, console=quiet)
    reused = read_metadata(out / "model.safetensors")["recipe"]["reused_stages"]
    assert {"clips_train", "clips_test", "pretrain_crops", "pretrain_state", "train"} <= set(reused)
    assert json.dumps(again["test"], sort_keys=True) == json.dumps(first["test"], sort_keys=True)  # NaN-safe
    # an ensemble of two temporal models on the same clips, encoders and estimates: only the training reruns, and
    # the selection runs it closed-loop
    path.write_text(RECIPE.format(root=root, suite=suite, out=out).replace("frame_features: false",
                                                                            "frame_features: false, members: 2"))
    ensemble = load_recipe(path)
    assert ensemble.sha256() != recipe.sha256()
    build_model(ensemble, workers=1, console=quiet)
    meta = read_metadata(out / "model.safetensors")
    assert meta["members"] == 2 and [m["seed"] for m in meta["metrics"]["members"]] == [0, 1]
    assert {"clips_train", "clips_test", "pretrain_crops", "pretrain_state"} <= set(meta["recipe"]["reused_stages"])
    assert "train" not in meta["recipe"]["reused_stages"] and "operating_point" in meta
    ant = LearnedAnticipator.from_checkpoint(out / "model.safetensors")
    assert len(ant.model.members) == 2
