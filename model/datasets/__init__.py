"""Dataset kinds behind one item type (:class:`ClipItem`) and a registry: ``get_dataset(kind, path, split, **kw)``.

Built in: ``dad``, ``ccd``, ``a3d``, ``paper`` and the simulator clips ``sim``. Another package adds a kind with
:func:`register_dataset`; a spec string ``KIND:PATH`` names a dataset on the command line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from envs.errors import InputError
from model.datasets.a3d import load_a3d
from model.datasets.base import ClipDataset, ClipItem, ClipRecord
from model.datasets.ccd import load_ccd
from model.datasets.dad import load_dad
from model.datasets.paper import load_paper
from model.datasets.sim import load_sim

Factory = Callable[..., ClipDataset]
_REGISTRY: dict[str, Factory] = {"dad": load_dad, "ccd": load_ccd, "a3d": load_a3d, "paper": load_paper, "sim": load_sim}


def register_dataset(kind: str, factory: Factory) -> None:
    """Add a dataset kind: ``factory(path, split, **kw) -> ClipDataset``."""
    _REGISTRY[kind] = factory


def dataset_kinds() -> list[str]:
    """The registered dataset kinds, sorted."""
    return sorted(_REGISTRY)


def get_dataset(kind: str, path: str | Path, split: str = "train", **kw: object) -> ClipDataset:
    """Open split ``split`` of the dataset of kind ``kind`` at ``path``."""
    if kind not in _REGISTRY:
        raise InputError(f"unknown dataset kind {kind!r} (known: {', '.join(dataset_kinds())})", field="dataset")
    if not Path(path).exists():
        raise InputError("dataset folder not found", file=str(path), field="dataset")
    return _REGISTRY[kind](path, split=split, **kw)


def parse_dataset_spec(spec: str) -> tuple[str, Path]:
    """``KIND:PATH`` → (kind, path)."""
    kind, sep, path = spec.partition(":")
    if not sep or not kind or not path:
        raise InputError(f"expected KIND:PATH, e.g. dad:data/dad (got {spec!r})", field="--dataset")
    return kind, Path(path)


__all__ = ["ClipDataset", "ClipItem", "ClipRecord", "dataset_kinds", "get_dataset", "parse_dataset_spec",
           "register_dataset"]
