"""Spec strings ``NAME[:key=value,...]``: the one grammar that names anticipators (``--anticipator``), policies
(``--policy``) and drivers (``--driver``)::

    ttc-oracle                              defaults
    noisy-oracle:shift_s=0.5,noise_std=1    keyword arguments of the class
    model:ckpt/best.pt,threshold=0.4        a learned checkpoint (path first, then keywords)

Values are coerced to the type of the factory's default (``float``, ``int``, ``bool``, ``str``; ``inf`` is a
float; a ``None`` default means an optional float, an ``int | None`` (``str | None``, ``bool | None``) annotation
an optional int (string, boolean)). Unknown keys raise :class:`envs.errors.InputError` listing the valid ones.

It lives in :mod:`envs`, the bottom of the import order, so that every package (``model``, ``policies``,
``testbed``) reads specs the same way without importing another's registry.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from contextlib import suppress
from typing import Any, TypeVar

from envs.errors import InputError

T = TypeVar("T")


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
    # strings, ``bool | None`` booleans, else floats
    optional = annotation.replace(" ", "").split("|")[0] if isinstance(annotation, str) else ""
    kind = {"int": int, "str": str, "bool": bool}.get(optional, float) if default is None else type(default)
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
