"""A safe XML reader for OpenSCENARIO and OpenDRIVE files: expat, with every DTD feature refused.

OpenSCENARIO and OpenDRIVE files never need a document type declaration, so any ``<!DOCTYPE`` (and with it every
entity declaration, internal or external, the "billion laughs" and external-entity attacks) is refused before
a single entity is expanded. An undefined entity reference (``&foo;``) is a well-formedness error of expat.
Files are read in full first and capped at :data:`MAX_BYTES`; elements nest at most :data:`MAX_DEPTH` deep and
number at most :data:`MAX_ELEMENTS`. The result is a tree of frozen :class:`Node` s that remember their line.
"""

from __future__ import annotations

import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

from envs.errors import InputError

MAX_BYTES = 16 * 1024 * 1024
"""Largest XML file read [bytes]."""
MAX_DEPTH = 64
"""Deepest element nesting accepted."""
MAX_ELEMENTS = 200_000
"""Most elements one file may hold."""


@dataclass(frozen=True)
class Node:
    """One XML element: tag, attributes, child elements (text is ignored: OpenSCENARIO keeps data in attributes).

    :param line: line of the start tag in its file (for error messages)
    :param file: the file the element was read from
    """

    tag: str
    attrs: dict[str, str] = field(default_factory=dict)
    children: tuple[Node, ...] = ()
    line: int = 0
    file: str = ""

    def child(self, tag: str) -> Node | None:
        """The first child with this tag (None if there is none)."""
        return next((c for c in self.children if c.tag == tag), None)

    def all(self, tag: str) -> list[Node]:
        """Every child with this tag, in file order."""
        return [c for c in self.children if c.tag == tag]

    @property
    def label(self) -> str:
        """The tag, with the element's ``name`` (or ``entityRef``) in brackets when it has one: ``Act[Brake]``."""
        name = self.attrs.get("name", self.attrs.get("entityRef"))
        return f"{self.tag}[{name}]" if name else self.tag


class _Refused(Exception):
    """Raised inside expat callbacks; turned into an :class:`InputError` with the parser's line."""


def parse_xml(path: Path, what: str = "XML") -> Node:
    """Read and parse ``path`` safely; every problem is an :class:`InputError` naming the file and line."""
    fname = str(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise InputError("no such file", file=fname) from None
    except OSError as err:
        raise InputError(f"cannot read ({err.__class__.__name__}: {err.strerror or err})", file=fname) from None
    if len(data) > MAX_BYTES:
        raise InputError(f"larger than {MAX_BYTES // (1024 * 1024)} MiB; not read", file=fname)
    return parse_xml_bytes(data, fname, what)


def parse_xml_bytes(data: bytes, fname: str, what: str = "XML") -> Node:
    """Parse XML text (``fname`` names it in errors) into a :class:`Node` tree, refusing any DTD."""
    parser = xml.parsers.expat.ParserCreate()
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[tuple[str, dict[str, str], list[Node], int]] = []
    roots: list[Node] = []
    count = 0

    def refuse(reason: str):
        def handler(*_args):
            raise _Refused(reason)
        return handler

    def start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal count
        count += 1
        if count > MAX_ELEMENTS:
            raise _Refused(f"more than {MAX_ELEMENTS:,} elements")
        if len(stack) >= MAX_DEPTH:
            raise _Refused(f"elements nest deeper than {MAX_DEPTH} levels")
        stack.append((tag, dict(attrs), [], parser.CurrentLineNumber))

    def end(_tag: str) -> None:
        tag, attrs, children, line = stack.pop()
        node = Node(tag, attrs, tuple(children), line, fname)
        (stack[-1][2] if stack else roots).append(node)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = refuse("a DOCTYPE declaration (DTDs and entity declarations are refused)")
    parser.EntityDeclHandler = refuse("an entity declaration (refused)")
    parser.ExternalEntityRefHandler = refuse("an external entity reference (refused)")
    parser.UnparsedEntityDeclHandler = refuse("an unparsed entity declaration (refused)")
    parser.NotationDeclHandler = refuse("a notation declaration (refused)")
    parser.SkippedEntityHandler = refuse("an undefined entity reference")
    try:
        parser.Parse(data, True)
    except _Refused as err:
        raise InputError(f"invalid {what}: line {parser.CurrentLineNumber}: {err}", file=fname) from None
    except xml.parsers.expat.ExpatError as err:
        message = xml.parsers.expat.ErrorString(err.code)
        raise InputError(f"invalid {what}: line {err.lineno}: {message}", file=fname) from None
    except (LookupError, UnicodeError) as err:  # an unknown encoding in the XML declaration, undecodable bytes
        raise InputError(f"invalid {what}: {err}", file=fname) from None
    except RecursionError:
        raise InputError(f"invalid {what}: nested too deeply", file=fname) from None
    if len(roots) != 1:
        raise InputError(f"invalid {what}: no root element", file=fname)
    return roots[0]
