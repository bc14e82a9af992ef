"""The training recipe file: validation, and a hash that ignores comments but not settings."""

from __future__ import annotations

from pathlib import Path

import pytest

from envs.errors import InputError
from testbed.recipe import load_recipe

DEFAULT = Path(__file__).resolve().parents[2] / "model" / "recipes" / "default.yaml"


def test_default_recipe_loads_with_train_and_test_splits():
    recipe = load_recipe(DEFAULT)
    assert set(recipe.data.splits) >= {"train", "test"}
    assert all(Path(s).parts[:2] == ("scenarios", "train") for s in recipe.data.splits["train"].suites)
    assert recipe.data.splits["test"].suites == ["scenarios/test/"]
    assert recipe.data.splits["train"].seed != recipe.data.splits["test"].seed


def test_hash_ignores_comments_and_location_but_not_settings(tmp_path):
    text = DEFAULT.read_text()
    same = tmp_path / "same.yaml"
    same.write_text("# another comment\n" + text)
    changed = tmp_path / "changed.yaml"
    changed.write_text(text.replace("  window: 50", "  window: 49"))
    base = load_recipe(DEFAULT).sha256()
    assert load_recipe(same).sha256() == base
    assert load_recipe(changed).sha256() != base
    # a field added later counts only away from its neutral default (old checkpoints stay current)
    for name, off, on in (("modality_dropout", "0.0", "0.5"), ("kinematics", "false", "true"),
                          ("mirror", "false", "true")):
        bare = "\n".join(line for line in text.splitlines() if not line.startswith(f"  {name}:")) + "\n"
        unset, neutral, changed = (tmp_path / f"{name}-{k}.yaml" for k in ("unset", "neutral", "changed"))
        unset.write_text(bare)
        neutral.write_text(bare.replace("  window: 50", f"  window: 50\n  {name}: {off}"))
        changed.write_text(bare.replace("  window: 50", f"  window: 50\n  {name}: {on}"))
        assert load_recipe(neutral).sha256() == load_recipe(unset).sha256(), name
        assert load_recipe(changed).sha256() != load_recipe(unset).sha256(), name
        assert getattr(load_recipe(changed).train, name) not in (0.0, False)


def test_bad_recipe_names_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEFAULT.read_text().replace("  window: 50", "  windoww: 50"))
    with pytest.raises(InputError) as err:
        load_recipe(bad)
    assert str(err.value).startswith(f"{bad}: train.windoww:")
    with pytest.raises(InputError, match="needs a 'test' split"):
        nosplit = tmp_path / "nosplit.yaml"
        nosplit.write_text(DEFAULT.read_text().replace("    test: {", "    held: {"))
        load_recipe(nosplit)


def test_estimated_inputs_train_on_the_state_estimates_with_both_encoders_shipped(tmp_path):
    """The shipped pixel recipe reads the state estimator's slots; its training run ships the crop encoder and the
    estimator, and the estimator's pretraining fields count in the hash only away from their defaults."""
    from testbed.recipe import STATE_WEIGHTS, dataset_kwargs, train_config

    recipe = load_recipe(DEFAULT)
    assert recipe.inputs == "estimated" and recipe.ego and not recipe.train.frame_features
    assert dataset_kwargs(recipe) == {"features": "objects", "objects": "estimated", "ego": True}  # no frame encoded
    cfg = train_config(recipe, tmp_path / "raw.safetensors")
    root = Path(recipe.data.root)
    assert cfg.crop_weights == root / "cropcnn.safetensors" and cfg.state_weights == root / STATE_WEIGHTS
    assert cfg.encoder_weights is None  # simcnn is not pretrained for a model that reads no frame features
    objects = load_recipe(DEFAULT.with_name("objects.yaml"))
    assert train_config(objects, tmp_path / "o.safetensors").state_weights is None
    assert "state_weights" not in train_config(objects, tmp_path / "o.safetensors").to_dict()
    text = DEFAULT.read_text()
    fewer = tmp_path / "fewer.yaml"
    fewer.write_text(text.replace("  state_epochs: 30", "  state_epochs: 10"))
    assert load_recipe(fewer).sha256() != recipe.sha256() and load_recipe(fewer).pretrain.state_epochs == 10
    unstated = tmp_path / "unstated.yaml"
    unstated.write_text(text.replace("  state_epochs: 30\n  state_folds: 2\n", ""))
    assert load_recipe(unstated).sha256() == recipe.sha256()
    frame = tmp_path / "frame.yaml"
    frame.write_text(text.replace("inputs: estimated", "inputs: frame"))
    with pytest.raises(InputError, match="needs inputs pixel, estimated or sensor"):
        load_recipe(frame)
