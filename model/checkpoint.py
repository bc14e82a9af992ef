"""Checkpoints: one ``.safetensors`` file with the tensors and the JSON metadata in its header.

Tensors: ``model.*`` (the :class:`DualBranchModel`, text-bank embeddings included; an ensemble's K members as
``model.members.<i>.*``, with ``members: K`` in the metadata, :mod:`model.ensemble`), ``loss.*`` (learned loss weights),
``encoder.*`` (the frame encoder when it is small enough to ship, i.e. simcnn). Metadata (``testbed`` key): format,
model config, frame encoder, fps, window, text bank (hash, encoder, classes), learned threshold (τ and σ(τ)), data
summary, metrics, training config, and for a resumed training its lineage (``resume``: parent checkpoint sha256, the
parent's and the new text-bank hashes). Nothing time-dependent is written, so the same training gives the same bytes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import torch

from envs.errors import InputError
from model.dual_branch import DualBranchConfig, DualBranchModel
from model.ensemble import AnyDualBranch, DualBranchEnsemble

FORMAT = "testbed-dual-branch/1"
REQUIRED_META = ("format", "config", "encoder", "fps", "text_bank", "threshold")


@dataclass
class Checkpoint:
    """A loaded checkpoint: the model in eval mode, its metadata, the frame encoder's tensors (if shipped) and the
    learned loss weights (``loss.*``, empty when absent; what a resumed training starts from)."""

    model: AnyDualBranch
    meta: dict
    encoder_state: dict[str, torch.Tensor]
    path: Path
    loss_state: dict[str, torch.Tensor] = field(default_factory=dict)

    @property
    def fps(self) -> float:
        return float(self.meta["fps"])

    @property
    def encoder(self) -> str | None:
        return self.meta["encoder"].get("name")


def save_checkpoint(path: str | Path, model: AnyDualBranch, meta: dict,
                    loss_state: dict[str, torch.Tensor] | None = None,
                    encoder_state: dict[str, torch.Tensor] | None = None) -> Path:
    """Write ``path`` (``.safetensors`` appended when missing); ``meta`` gets format, config and threshold filled in."""
    from safetensors.torch import save_file

    path = Path(path)
    if path.suffix != ".safetensors":
        path = path.with_suffix(path.suffix + ".safetensors") if path.suffix else path.with_suffix(".safetensors")
    path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {f"model.{k}": v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    tensors.update({f"loss.{k}": v.detach().contiguous().clone() for k, v in (loss_state or {}).items()})
    tensors.update({f"encoder.{k}": v.detach().contiguous().clone() for k, v in (encoder_state or {}).items()})
    full = {**meta, "format": FORMAT, "config": model.config.to_dict(), "window": model.config.window,
            "threshold": {"tau": float(model.tau.detach()), "probability": model.threshold_probability}}
    if isinstance(model, DualBranchEnsemble):
        full["members"] = len(model.members)
    save_file(tensors, str(path), metadata={"testbed": json.dumps(full, sort_keys=True)})
    return path


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes: the identity of a parent checkpoint or of pretrained encoder weights."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_metadata(path: str | Path) -> dict:
    """The metadata of a checkpoint without loading its tensors."""
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise InputError("checkpoint not found", file=str(path), field="checkpoint")
    try:
        with safe_open(str(path), framework="pt") as fh:
            raw = (fh.metadata() or {}).get("testbed")
    except Exception as err:
        raise InputError(f"not a safetensors checkpoint ({str(err).splitlines()[0][:120]})", file=str(path),
                         field="checkpoint") from None
    if raw is None:
        raise InputError("no testbed metadata in the safetensors header", file=str(path), field="checkpoint")
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError as err:
        raise InputError(f"metadata is not JSON: {err}", file=str(path), field="checkpoint") from None
    missing = [k for k in REQUIRED_META if k not in meta]
    if missing:
        raise InputError(f"metadata lacks {', '.join(missing)}", file=str(path), field="checkpoint")
    if meta["format"] != FORMAT:
        raise InputError(f"unsupported format {meta['format']!r} (expected {FORMAT})", file=str(path), field="checkpoint")
    return meta


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Rebuild the model from a checkpoint; any corruption or mismatch is one InputError naming the file."""
    from safetensors.torch import load_file

    path = Path(path)
    meta = read_metadata(path)
    try:
        tensors = load_file(str(path))
    except Exception as err:
        raise InputError(f"cannot read tensors ({str(err).splitlines()[0][:120]})", file=str(path),
                         field="checkpoint") from None
    try:
        config = DualBranchConfig(**meta["config"])
    except (TypeError, ValueError) as err:
        raise InputError(f"bad model config: {err}", file=str(path), field="config") from None
    state = {k[len("model."):]: v for k, v in tensors.items() if k.startswith("model.")}
    count = meta.get("members", 1)
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise InputError(f"members must be a positive integer (got {count!r})", file=str(path), field="members")
    prefixes = [""] if count == 1 else [f"members.{i}." for i in range(count)]
    models = []
    for prefix in prefixes:
        part = {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}
        text = part.get("text_embeddings")
        if text is None:
            raise InputError(f"no model.{prefix}text_embeddings tensor", file=str(path), field="checkpoint")
        try:
            member = DualBranchModel(config, text)
            member.load_state_dict(part, strict=True)
        except (RuntimeError, ValueError) as err:
            raise InputError(f"tensors do not match the config: {str(err).splitlines()[0][:200]}", file=str(path),
                             field="checkpoint") from None
        models.append(member)
    if count > 1 and len(state) != sum(len(m.state_dict()) for m in models):
        raise InputError(f"model tensors beyond the {count} members", file=str(path), field="checkpoint")
    try:
        model: AnyDualBranch = models[0] if count == 1 else DualBranchEnsemble(models)
    except ValueError as err:
        raise InputError(str(err), file=str(path), field="checkpoint") from None
    encoder_state = {k[len("encoder."):]: v for k, v in tensors.items() if k.startswith("encoder.")}
    loss_state = {k[len("loss."):]: v for k, v in tensors.items() if k.startswith("loss.")}
    return Checkpoint(model.eval(), meta, encoder_state, path, loss_state)
