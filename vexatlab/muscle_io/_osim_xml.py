"""A streaming reader of the parts of an ``.osim`` file the muscle importer needs.

An OpenSim model can be large (a full-body model with wrapping surfaces and meshes listed inline
runs to hundreds of MB), but importing one muscle needs only that muscle's element, the
templates in the model's ``<defaults>`` block and the names of the other muscles. The file is
read as a stream with expat (:func:`scan_osim`): every other element is seen once and dropped,
so the memory used is bounded by the kept elements, not by the file. Inside a kept muscle only
its properties and their sub-properties (the curve objects' properties) are kept; deeper
elements (path points, wrap objects, components) are skipped, since nothing there changes a
prescribed-path trial.

Each kept element carries the line it starts on, so an error can name it. Entity declarations
are refused (no entity expansion at all: OpenSim files have none), and so is nesting deeper
than ``max_depth``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

__all__ = ["MAX_TEXT_CHARS", "Node", "OsimScan", "OsimError", "parse_number", "scan_osim"]

#: Most characters kept in one property's text (an OpenSim property value is a few numbers).
MAX_TEXT_CHARS = 1 << 16
#: The root elements of an OpenSim model file.
ROOT_TAGS = ("OpenSimDocument", "Model")
#: A decimal number as OpenSim writes it: no underscores, no hexadecimal, no words.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class OsimError(ValueError):
    """An ``.osim`` file cannot be read or does not hold the requested muscle (the message
    names the file, and the line where there is one)."""


@dataclass
class Node:
    """One kept XML element: tag, attributes, the line it starts on, text and kept children."""

    tag: str
    attrib: dict[str, str]
    line: int
    text: str = ""
    children: list[Node] = field(default_factory=list)

    def get(self, key: str, default: str | None = None) -> str | None:
        return self.attrib.get(key, default)

    def find(self, tag: str) -> Node | None:
        """The first child named ``tag``."""
        return next((c for c in self.children if c.tag == tag), None)

    def __iter__(self):
        return iter(self.children)


@dataclass
class OsimScan:
    """What :func:`scan_osim` kept of a file.

    Attributes
    ----------
    root_tag, version : str
        The root element and its ``Version`` attribute ("unknown" without one).
    muscles : list of (name, class, line)
        Every named element of a muscle class outside the ``<defaults>`` block, in file order.
    wanted : list of Node
        The muscle elements named as asked (more than one is the caller's error to report).
    defaults : dict
        Class -> its template in the model's ``<defaults>`` block (OpenSim fills a muscle's
        missing properties from it).
    """

    root_tag: str = ""
    version: str = "unknown"
    muscles: list[tuple[str, str, int]] = field(default_factory=list)
    wanted: list[Node] = field(default_factory=list)
    defaults: dict[str, Node] = field(default_factory=dict)


def parse_number(text: str) -> float | None:
    """The decimal number ``text`` (surrounding blanks allowed), or None if it is not one.

    Stricter than :func:`float`, which also takes ``21_5`` (215), ``nan``, ``inf`` and
    ``infinity``: OpenSim reads ``21_5`` as 21, so such text is refused rather than guessed.
    """
    s = text.strip()
    if not _NUMBER.fullmatch(s):
        return None
    return float(s)


def scan_osim(
    path: str | os.PathLike,
    muscle_types: frozenset[str],
    wanted: str | None,
    *,
    max_depth: int,
    keep_depth: int = 2,
) -> OsimScan:
    """Stream ``path`` once, keeping the muscle named ``wanted`` and the ``<defaults>`` templates.

    Parameters
    ----------
    muscle_types : frozenset of str
        The element names that are muscles.
    wanted : str or None
        The muscle to keep (None: keep none, only list the muscles).
    max_depth : int
        Deepest nesting allowed (refused while reading, before it could matter).
    keep_depth : int
        Levels kept below a kept muscle (1: its properties; 2: also their sub-properties).

    Raises
    ------
    OsimError
        Not XML, not an OpenSim model, an entity declaration, nesting deeper than
        ``max_depth``, or a property text longer than :data:`MAX_TEXT_CHARS`.
    """
    p = Path(path)
    scan = OsimScan()
    parser = expat.ParserCreate()
    parser.buffer_text = True
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    # one entry per open element: the kept Node, or None for an element that is skipped
    stack: list[Node | None] = []
    kept_root: list[int] = []  # depth of the muscle being kept (empty: none)
    defaults_depth: list[int] = []  # depth of the <defaults> element (empty: outside it)

    def fail(message: str) -> None:
        raise OsimError(f"{p}:{parser.CurrentLineNumber}: {message}")

    def start(tag: str, attrs: dict[str, str]) -> None:
        depth = len(stack) + 1
        if depth > max_depth:
            fail(f"elements nested {depth} deep; allowed at most {max_depth}")
        line = parser.CurrentLineNumber
        if depth == 1:
            if tag not in ROOT_TAGS:
                fail(f"root element <{tag}> is not an OpenSim model (expected <OpenSimDocument>)")
            scan.root_tag = tag
            scan.version = attrs.get("Version", "unknown")
        if kept_root:
            parent = stack[-1]
            if parent is not None and depth - kept_root[0] <= keep_depth:
                node = Node(tag, dict(attrs), line)
                parent.children.append(node)
                stack.append(node)
            else:
                stack.append(None)
            return
        if tag == "defaults" and not defaults_depth and depth <= 3:
            defaults_depth.append(depth)
        elif tag in muscle_types and "name" in attrs:
            node = Node(tag, dict(attrs), line)
            if defaults_depth:
                if depth == defaults_depth[0] + 1:
                    scan.defaults.setdefault(tag, node)
                    kept_root.append(depth)
                    stack.append(node)
                    return
            else:
                scan.muscles.append((attrs["name"], tag, line))
                if attrs["name"] == wanted:
                    scan.wanted.append(node)
                    kept_root.append(depth)
                    stack.append(node)
                    return
        stack.append(None)

    def end(tag: str) -> None:
        depth = len(stack)
        stack.pop()
        if kept_root and kept_root[0] == depth:
            kept_root.clear()
        if defaults_depth and defaults_depth[0] == depth:
            defaults_depth.clear()

    def text(data: str) -> None:
        node = stack[-1] if stack else None
        if node is not None:
            if len(node.text) + len(data) > MAX_TEXT_CHARS:
                fail(f"<{node.tag}> (line {node.line}) holds more than {MAX_TEXT_CHARS} characters")
            node.text += data

    def no_entities(*_args) -> None:
        fail("entity declarations are not allowed in an .osim file")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.EntityDeclHandler = no_entities
    try:
        with p.open("rb") as f:
            parser.ParseFile(f)
    except expat.ExpatError as exc:
        raise OsimError(f"{p}: not an XML file ({exc})") from None
    except (LookupError, UnicodeError) as exc:  # an unknown or wrong declared encoding
        raise OsimError(f"{p}: not an XML file (its text cannot be decoded: {exc})") from None
    if not scan.root_tag:
        raise OsimError(f"{p}: not an XML file (no root element)")
    return scan
