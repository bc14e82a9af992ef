"""The anticipator registry: spec strings (grammar in :mod:`envs.specs`) → :class:`model.anticipator.Anticipator`::

    ttc-oracle                              defaults
    noisy-oracle:shift_s=0.5,noise_std=1    keyword arguments of the class
    model:ckpt/best.pt,threshold=0.4        a learned checkpoint (path first, then keywords)
    objects                                 the shipped perception-free reference checkpoint

Unknown names and keys raise :class:`envs.errors.InputError` listing the valid ones.
"""

from __future__ import annotations

import os
from pathlib import Path

from envs.errors import InputError
from envs.specs import build, parse_spec, typed_kwargs
from model.anticipator import Anticipator
from model.oracles import NoisyOracle, TTCOracle

ANTICIPATORS: dict[str, type[Anticipator]] = {"ttc-oracle": TTCOracle, "noisy-oracle": NoisyOracle}
LEARNED_PREFIX = "model"
OBJECTS_NAME = "objects"
OBJECTS_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "objects" / "model.safetensors"
"""``objects[:checkpoint=PATH,threshold=..]``: the perception-free reference (object-list sensor readings per detected
object through the same temporal model), shipped in ``model/checkpoints/objects/``."""


def make_anticipator(spec: str, source: str = "--anticipator") -> Anticipator:
    """Build an anticipator from a spec string, e.g. ``"noisy-oracle:shift_s=0.3"`` or ``"model:ckpt.pt"``."""
    name, positional, keywords = parse_spec(spec, source)
    if name == OBJECTS_NAME:  # the shipped perception-free reference, or another objects checkpoint
        if positional:
            raise InputError(f"unexpected item {positional[0]!r}: use checkpoint=PATH", file=source)
        path = keywords.pop("checkpoint", str(OBJECTS_CHECKPOINT))
        return make_anticipator(",".join([f"{LEARNED_PREFIX}:{path}", *(f"{k}={v}" for k, v in keywords.items())]),
                                source)
    if name == LEARNED_PREFIX:
        if len(positional) != 1:
            raise InputError("expected model:<checkpoint>[,key=value,...]", file=source)
        if not os.path.isfile(positional[0]):
            raise InputError("checkpoint not found", file=positional[0], field=source)
        from model.learned import LearnedAnticipator  # torch-heavy: imported only when asked for

        kwargs = typed_kwargs(LearnedAnticipator.from_checkpoint, keywords, source, skip=("path",))
        return LearnedAnticipator.from_checkpoint(positional[0], **kwargs)
    if name not in ANTICIPATORS:
        valid = ", ".join([*ANTICIPATORS, OBJECTS_NAME, f"{LEARNED_PREFIX}:<checkpoint>"])
        raise InputError(f"unknown anticipator {name!r} (valid: {valid})", file=source)
    if positional:
        raise InputError(f"unexpected item {positional[0]!r}: use key=value", file=source)
    return build(ANTICIPATORS[name], keywords, source)
