"""Parameters, catalogs and the resolved element tree of an OpenSCENARIO file.

:func:`resolve_tree` returns a copy of a parsed file in which every attribute that is a ``$name`` reference or a
``${...}`` expression holds its value, every ``CatalogReference`` is replaced by its catalog entry (with the
entry's own parameters and the reference's ``ParameterAssignments``), and every ``ParameterDeclarations`` block
has been evaluated in order (a declaration sees those before it, in its own element and above) and checked
against its ``ValueConstraint`` s. Values are typed by ``parameterType``: numbers become floats (integers must be
integral), booleans bools, everything else strings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from envs.errors import InputError
from envs.openscenario.expr import ExpressionError, Value, substitute
from envs.openscenario.xmlsafe import Node, parse_xml

NUMBER_TYPES = ("double", "int", "integer", "unsignedInt", "unsignedShort")
"""``parameterType`` values that hold numbers."""
MAX_CATALOG_FILES = 500
"""Most ``*.xosc`` files read from one catalog directory."""
MAX_CATALOG_DEPTH = 8
"""Deepest nesting of catalog references (an entry that references another entry ...)."""


def where(node: Node, path: str) -> str:
    """An element path with the element's line: ``Storyboard/Init/... (line 42)``."""
    return f"{path} (line {node.line})" if node.line else path


def fail(node: Node, path: str, reason: str) -> InputError:
    """The one-line error ``FILE: element/path (line N): reason``."""
    return InputError(reason, file=node.file or None, field=where(node, path))


@dataclass
class Scope:
    """Parameter values visible at one element: its own declarations, then its parents' (``parent``)."""

    values: dict[str, Value] = field(default_factory=dict)
    parent: Scope | None = None

    def lookup(self, name: str) -> Value:
        """The value of ``name`` (``KeyError`` if no scope declares it)."""
        scope: Scope | None = self
        while scope is not None:
            if name in scope.values:
                return scope.values[name]
            scope = scope.parent
        raise KeyError(name)


def typed(raw: Value | str, kind: str, node: Node, path: str) -> Value:
    """A declared value converted to its ``parameterType``."""
    if kind in NUMBER_TYPES:
        number = raw if isinstance(raw, float) else number_value(raw, node, path)
        if kind != "double" and abs(number - round(number)) > 1e-9:
            raise fail(node, path, f"{kind} parameter needs a whole number (got {number:g})")
        if kind in ("unsignedInt", "unsignedShort") and number < 0:
            raise fail(node, path, f"{kind} parameter must be >= 0 (got {number:g})")
        return float(round(number)) if kind != "double" else number
    if kind == "boolean":
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.strip().lower() in ("true", "false", "1", "0"):
            return raw.strip().lower() in ("true", "1")
        raise fail(node, path, f"boolean parameter needs true or false (got {raw!r})")
    if isinstance(raw, bool):
        return "true" if raw else "false"
    if isinstance(raw, float):
        return f"{raw:g}"
    return raw


def number_value(raw: Value | str, node: Node, path: str, what: str = "") -> float:
    """``raw`` (a resolved attribute or parameter value) as a finite float, else the one-line error at ``path``
    ("``what`` needs a number ...": ``what`` names the attribute, if any). The one numeric check of the importer."""
    needs = f"{what} needs" if what else "needs"
    if isinstance(raw, bool):
        raise fail(node, path, f"{needs} a number (got {'true' if raw else 'false'})")
    try:
        number = float(raw)
    except (TypeError, ValueError):
        raise fail(node, path, f"{needs} a number (got {str(raw)[:60]!r})") from None
    if not math.isfinite(number):
        raise fail(node, path, f"{needs} a finite number (got {raw!r})")
    return number + 0.0


def attr_value(text: str, scope: Scope, node: Node, path: str) -> Value | str:
    """One attribute value with its ``$`` reference or ``${}`` expression evaluated."""
    try:
        return substitute(text, scope.lookup)
    except ExpressionError as err:
        raise fail(node, path, f"{text[:80]!r}: {err}") from None


def declare(decls: Node | None, scope: Scope, path: str, overrides: Mapping[str, Value | str] | None = None,
            override_source: str = "ParameterAssignment") -> Scope:
    """A child scope holding the parameters of a ``ParameterDeclarations`` element, in order, with ``overrides``
    (distribution values or catalog assignments) replacing declared values; constraints checked."""
    inner = Scope({}, scope)
    overrides = dict(overrides or {})
    declared: set[str] = set()
    for k, d in enumerate(decls.all("ParameterDeclaration") if decls is not None else []):
        p = f"{path}/ParameterDeclaration[{d.attrs.get('name', k)}]"
        name, kind = d.attrs.get("name"), d.attrs.get("parameterType", "double")
        if not name:
            raise fail(d, p, "a ParameterDeclaration needs a name")
        if kind not in (*NUMBER_TYPES, "boolean", "string", "dateTime"):
            raise fail(d, p, f"unknown parameterType {kind!r}")
        if name in overrides:
            raw = overrides.pop(name)
            if isinstance(raw, str):
                raw = attr_value(raw, inner, d, p)
        elif "value" in d.attrs:
            raw = attr_value(d.attrs["value"], inner, d, p)
        else:
            raise fail(d, p, "a ParameterDeclaration needs a value")
        value = typed(raw, kind, d, p)
        _check_constraints(d, value, p)
        inner.values[name] = value
        declared.add(name)
    if overrides:
        name = sorted(overrides)[0]
        node = decls if decls is not None else Node("ParameterDeclarations")
        raise fail(node, path, f"{override_source} of {name!r}: no such parameter is declared "
                               f"(declared: {', '.join(sorted(declared)) or 'none'})")
    return inner


_RULES = {
    "equalTo": lambda a, b: a == b, "notEqualTo": lambda a, b: a != b,
    "greaterThan": lambda a, b: a > b, "greaterOrEqual": lambda a, b: a >= b,
    "lessThan": lambda a, b: a < b, "lessOrEqual": lambda a, b: a <= b,
}
"""OpenSCENARIO ``Rule`` names → comparison."""


def compare(rule: str, a: Value, b: Value, node: Node, path: str) -> bool:
    """``a RULE b`` for numbers (strings compare with ``equalTo`` / ``notEqualTo`` only)."""
    if rule not in _RULES:
        raise fail(node, path, f"unknown rule {rule!r} (one of {', '.join(_RULES)})")
    if isinstance(a, str) or isinstance(b, str) or isinstance(a, bool) or isinstance(b, bool):
        if rule not in ("equalTo", "notEqualTo"):
            raise fail(node, path, f"rule {rule} needs numbers (got {a!r}, {b!r})")
    return bool(_RULES[rule](a, b))


def coerce_like(value: Value | str, like: Value, node: Node, path: str) -> Value:
    """A literal from a condition or constraint converted to the type of the value it is compared with."""
    if isinstance(like, bool):
        return typed(value, "boolean", node, path)
    if isinstance(like, float):
        return typed(value, "double", node, path)
    return typed(value, "string", node, path)


def _check_constraints(d: Node, value: Value, path: str) -> None:
    groups = d.all("ConstraintGroup")
    if not groups:
        return
    for group in groups:
        ok = True
        for c in group.all("ValueConstraint"):
            bound = coerce_like(c.attrs.get("value", ""), value, c, path)
            if not compare(c.attrs.get("rule", ""), value, bound, c, path):
                ok = False
        if ok:
            return
    shown = " or ".join(" and ".join(f"{c.attrs.get('rule')} {c.attrs.get('value')}" for c in g.all("ValueConstraint"))
                        for g in groups)
    raise fail(d, path, f"value {value!r} violates its ValueConstraint ({shown})")


# ---------------------------------------------------------------------------------------------- catalogs


@dataclass
class Catalogs:
    """Catalog directories by kind (``VehicleCatalog`` ...) and the catalogs read from them, by name."""

    base: Path
    directories: list[tuple[str, Path]] = field(default_factory=list)
    _loaded: dict[str, dict[str, Node]] | None = None

    @classmethod
    def from_locations(cls, locations: Node | None, scope: Scope, base: Path, path: str) -> Catalogs:
        """The directories of a ``CatalogLocations`` element, relative to the scenario file's folder."""
        cat = cls(base)
        for kind_node in locations.children if locations is not None else []:
            directory = kind_node.child("Directory")
            p = f"{path}/{kind_node.tag}/Directory"
            if directory is None or "path" not in directory.attrs:
                raise fail(kind_node, p, "a catalog location needs Directory path=...")
            text = str(attr_value(directory.attrs["path"], scope, directory, p))
            folder = Path(text) if Path(text).is_absolute() else base / text
            cat.directories.append((kind_node.tag, folder))
        return cat

    def entry(self, catalog: str, entry: str, node: Node, path: str) -> Node:
        """The raw catalog entry ``catalog``/``entry`` (a ``Vehicle``, ``Maneuver``, ``Environment`` ...)."""
        catalogs = self._load(node, path)
        if catalog not in catalogs:
            found = ", ".join(sorted(catalogs)) or "none"
            dirs = ", ".join(str(d) for _, d in self.directories) or "no CatalogLocations"
            raise fail(node, path, f"no catalog named {catalog!r} (catalogs found: {found}; in {dirs})")
        entries = catalogs[catalog]
        if entry not in entries:
            raise fail(node, path, f"catalog {catalog!r} has no entry {entry!r} "
                                   f"(entries: {', '.join(sorted(entries)[:20]) or 'none'})")
        return entries[entry]

    def _load(self, node: Node, path: str) -> dict[str, dict[str, Node]]:
        if self._loaded is not None:
            return self._loaded
        loaded: dict[str, dict[str, Node]] = {}
        for _kind, folder in self.directories:
            if not folder.is_dir():
                continue  # a declared but absent catalog kind is only an error once a reference needs it
            files = sorted(folder.glob("*.xosc"))
            if len(files) > MAX_CATALOG_FILES:
                raise fail(node, path, f"catalog directory {folder} holds more than {MAX_CATALOG_FILES} files")
            for f in files:
                root = parse_xml(f, "OpenSCENARIO catalog")
                cat = root.child("Catalog")
                if cat is None:
                    continue
                name = cat.attrs.get("name", "")
                entries = loaded.setdefault(name, {})
                for e in cat.children:
                    entries.setdefault(e.attrs.get("name", ""), e)
        self._loaded = loaded
        return loaded


# ------------------------------------------------------------------------------------------- resolution


@dataclass(frozen=True)
class Resolver:
    """Resolves a parsed file: parameters, expressions and catalog references (see the module docs)."""

    catalogs: Catalogs
    root_scope: Scope

    def tree(self, node: Node, scope: Scope, path: str, depth: int = 0) -> Node:
        """A copy of ``node`` with its attributes evaluated and its catalog references replaced."""
        if node.tag == "CatalogReference":
            return self.reference(node, scope, path, depth)
        decls = node.child("ParameterDeclarations")
        if decls is not None:
            scope = declare(decls, scope, f"{path}/ParameterDeclarations")
        attrs = {k: attr_value(v, scope, node, f"{path}@{k}") for k, v in node.attrs.items()}
        children = []
        for child in node.children:
            if child.tag in ("ParameterDeclarations", "ParameterAssignments"):
                continue
            children.append(self.tree(child, scope, f"{path}/{child.label}", depth))
        # A resolved tree holds evaluated values (float | bool | str) where the parsed one held text; its readers
        # convert them (str(), float(), isinstance). Node.attrs keeps the parser's type for the raw trees.
        return replace(node, attrs=attrs, children=tuple(children))  # type: ignore[arg-type]  # see above

    def reference(self, node: Node, scope: Scope, path: str, depth: int) -> Node:
        """A ``CatalogReference`` replaced by its resolved entry."""
        if depth >= MAX_CATALOG_DEPTH:
            raise fail(node, path, f"catalog references nest deeper than {MAX_CATALOG_DEPTH} levels")
        catalog = str(attr_value(node.attrs.get("catalogName", ""), scope, node, path))
        name = str(attr_value(node.attrs.get("entryName", ""), scope, node, path))
        if not catalog or not name:
            raise fail(node, path, "a CatalogReference needs catalogName and entryName")
        assignments: dict[str, Value | str] = {}
        block = node.child("ParameterAssignments")
        for a in block.all("ParameterAssignment") if block is not None else []:
            ref = a.attrs.get("parameterRef", "")
            assignments[ref] = attr_value(a.attrs.get("value", ""), scope, a, f"{path}/ParameterAssignment[{ref}]")
        entry = self.catalogs.entry(catalog, name, node, path)
        entry_path = f"{path}->{catalog}/{entry.label}"
        inner = declare(entry.child("ParameterDeclarations"), self.root_scope, entry_path, assignments)
        body = replace(entry, children=tuple(c for c in entry.children if c.tag != "ParameterDeclarations"))
        return self.tree(body, inner, entry_path, depth + 1)
