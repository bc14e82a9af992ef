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
    neutral, dropped = tmp_path / "neutral.yaml", tmp_path / "dropped.yaml"
    neutral.write_text(text.replace("  window: 50", "  window: 50\n  modality_dropout: 0.0"))
    dropped.write_text(text.replace("  window: 50", "  window: 50\n  modality_dropout: 0.5"))
    assert load_recipe(neutral).sha256() == base
    assert load_recipe(dropped).sha256() != base and load_recipe(dropped).train.modality_dropout == 0.5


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
