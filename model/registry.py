"""Spec strings ``NAME[:key=value,...]`` and the anticipator registry.

The same spec grammar names anticipators (``--anticipator``) and policies (``--policy``)::

    ttc-oracle                              defaults
    noisy-oracle:shift_s=0.5,noise_std=1    keyword arguments of the class
    model:ckpt/best.pt,threshold=0.4        a learned checkpoint (path first, then keywords)
    objects                                 the shipped perception-free reference checkpoint

Values are coerced to the type of the constructor's default (``float``, ``int``, ``bool``, ``str``; ``inf`` is a
float; a ``None`` default means an optional float). Unknown names and keys raise :class:`envs.errors.InputError` listing the valid ones.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Callable, Mapping
from contextlib import suppress
from pathlib import Path
from typing import Any, TypeVar

from envs.errors import InputError
from model.anticipator import Anticipator
from model.oracles import NoisyOracle, TTCOracle

T = TypeVar("T")

ANTICIPATORS: dict[str, type[Anticipator]] = {"ttc-oracle": TTCOracle, "noisy-oracle": NoisyOracle}
LEARNED_PREFIX = "model"
OBJECTS_NAME = "objects"
OBJECTS_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "objects" / "model.safetensors"
"""``objects[:checkpoint=PATH,threshold=..]``: the perception-free reference (object-list sensor readings per detected
object through the same temporal model), shipped in ``model/checkpoints/objects/``."""


def parse_spec(spec: str, source: str) -> tuple[str, list[str], dict[str, str]]:
    """Split ``NAME[:item,...]`` into the name, positional items and ``key=value`` items (raw strings).

    :param source: where the spec came from (``"--policy"``), for error messages
    """
    spec = spec.strip()
    name, _, rest = spec.partition(":")
    name = name.strip()
    if not name:
        raise InputError(f"empty spec {spec!r}", file=source)
    positional: list[str] = []
    keywords: dict[str, str] = {}
    for item in (part.strip() for part in rest.split(",")) if rest else ():
        if not item:
            raise InputError(f"empty item in spec {spec!r}", file=source)
        key, eq, value = item.partition("=")
        if not eq:
            if keywords:
                raise InputError(f"positional item {item!r} after keyword items in {spec!r}", file=source)
            positional.append(item)
            continue
        key = key.strip()
        if key in keywords:
            raise InputError(f"given twice in {spec!r}", file=source, field=key)
        keywords[key] = value.strip()
    return name, positional, keywords


def _coerce(raw: str, default: Any, source: str, key: str, annotation: Any = None) -> Any:
    # optional values default to None ("not set"): an ``int | None`` annotation makes them ints, ``str | None``
    # strings, else floats
    optional = annotation.replace(" ", "").split("|")[0] if isinstance(annotation, str) else ""
    kind = {"int": int, "str": str}.get(optional, float) if default is None else type(default)
    try:
        if kind is bool:
            lowered = raw.lower()
            if lowered in ("1", "true", "yes", "on"):
                return True
            if lowered in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if kind is int:
            return int(raw)
        if kind is float:
            value = float(raw)
            if math.isnan(value):
                raise ValueError
            return value
    except ValueError:
        raise InputError(f"expected {kind.__name__}, got {raw!r}", file=source, field=key) from None
    return raw


def _guess(raw: str) -> Any:
    """Type of a value for a factory that takes ``**kwargs``: bool, int, float or str, in that order."""
    if raw.lower() in ("true", "false"):
        return raw.lower() == "true"
    for kind in (int, float):
        with suppress(ValueError):
            return kind(raw)
    return raw


def typed_kwargs(
    factory: Callable[..., Any], keywords: Mapping[str, str], source: str, *, skip: tuple[str, ...] = ()
) -> dict[str, Any]:
    """``keywords`` coerced to the types of ``factory``'s defaults; unknown keys raise, listing the valid ones.

    A factory with ``**kwargs`` accepts any further key, typed by :func:`_guess`.
    """
    signature = inspect.signature(factory).parameters.values()
    params = {
        p.name: (p.default, p.annotation)
        for p in signature
        if p.default is not inspect.Parameter.empty and p.name not in skip
    }
    open_ended = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature)
    kwargs: dict[str, Any] = {}
    for key, raw in keywords.items():
        if key in params:
            default, annotation = params[key]
            kwargs[key] = _coerce(raw, default, source, key, annotation)
        elif open_ended:
            kwargs[key] = _guess(raw)
        else:
            valid = ", ".join(params) or "none"
            raise InputError(f"unknown key (valid: {valid})", file=source, field=key)
    return kwargs


def build(factory: Callable[..., T], keywords: Mapping[str, str], source: str) -> T:
    """Call ``factory`` with ``keywords`` coerced by :func:`typed_kwargs`."""
    return factory(**typed_kwargs(factory, keywords, source))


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
