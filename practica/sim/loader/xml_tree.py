"""Parse XML into a light tree that remembers, for every element, its file and source line.

Error messages must point at ``file:line <element>``; xml.etree does not keep lines, so we drive
expat ourselves. The tree is plain data (:class:`Node`) that the loader can copy and re-root,
which MVSim's class mechanism (``vehicle:class`` merged into instances) needs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from ..spec import WorldFileError

_WRAPPER = "practica-include-root"
_XML_DECL = re.compile(r"^\s*<\?xml[^>]*\?>", re.DOTALL)


@dataclass(slots=True)
class Node:
    """One XML element. ``text`` is its own character data (children's text excluded)."""

    tag: str
    attrib: dict[str, str]
    file: Path
    line: int
    text: str = ""
    children: list[Node] = field(default_factory=list)

    def find(self, tag: str) -> Node | None:
        """First direct child called ``tag`` (rapidxml's ``first_node(name)``)."""
        for c in self.children:
            if c.tag == tag:
                return c
        return None

    def findall(self, tag: str) -> list[Node]:
        return [c for c in self.children if c.tag == tag]

    def error(self, message: str) -> WorldFileError:
        """A WorldFileError located at this element."""
        return WorldFileError(self.file, self.line, self.tag, message)

    def copy(self) -> Node:
        return Node(
            self.tag,
            dict(self.attrib),
            self.file,
            self.line,
            self.text,
            [c.copy() for c in self.children],
        )


def parse_xml_text(text: str, file: Path, *, multiple_roots: bool = False) -> Node:
    """Parse ``text`` (the content of ``file``) into a :class:`Node` tree.

    With ``multiple_roots`` the text may hold several top-level elements (MVSim allows that in
    included files); they become the children of a synthetic root node. Malformed XML raises
    :class:`WorldFileError` with the line expat reports and the element being parsed.
    """
    body = text
    if multiple_roots:
        # Drop the XML declaration (it must stay first) but keep its newlines so lines still match.
        m = _XML_DECL.match(body)
        if m:
            body = "\n" * m.group(0).count("\n") + body[m.end() :]
        body = f"<{_WRAPPER}>{body}</{_WRAPPER}>"

    try:
        return _parse(body, file)
    except WorldFileError as strict_error:
        # rapidxml (MVSim's parser) tolerates '<' inside attribute values and closing tags whose
        # name does not match; bundled worlds rely on that. Retry with those two repaired.
        repaired = _ATTR_VALUE.sub(lambda m: m.group(0).replace("<", "&lt;"), body)
        for _ in range(MAX_REPAIRS):
            try:
                return _parse(repaired, file)
            except _TagMismatch as mismatch:
                fixed = _rename_closing_tag(
                    repaired, mismatch.line, mismatch.column, mismatch.open_tag
                )
                if fixed is None:
                    break
                repaired = fixed
            except WorldFileError:
                break
        raise strict_error from None


MAX_REPAIRS = 50
_ATTR_VALUE = re.compile(r"""=\s*("[^"]*"|'[^']*')""")
_CLOSING = re.compile(r"</\s*[^\s>]*\s*>")


class _TagMismatch(WorldFileError):
    def __init__(self, file: Path, line: int, column: int, open_tag: str, message: str):
        super().__init__(file, line, open_tag, message)
        self.column = column
        self.open_tag = open_tag


def _rename_closing_tag(text: str, line: int, column: int, open_tag: str) -> str | None:
    lines = text.split("\n")
    if not 1 <= line <= len(lines):
        return None
    src = lines[line - 1]
    m = _CLOSING.search(src, max(0, column - 2))
    if m is None:
        return None
    lines[line - 1] = src[: m.start()] + f"</{open_tag}>" + src[m.end() :]
    return "\n".join(lines)


def _parse(body: str, file: Path) -> Node:
    parser = expat.ParserCreate()
    stack: list[Node] = []
    root: list[Node] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        node = Node(tag, dict(attrs), file, parser.CurrentLineNumber)
        if stack:
            stack[-1].children.append(node)
        else:
            root.append(node)
        stack.append(node)

    def end(tag: str) -> None:
        stack.pop()

    def chars(data: str) -> None:
        if stack:
            stack[-1].text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(body, True)
    except expat.ExpatError as exc:
        element = stack[-1].tag if stack else None
        if element == _WRAPPER:
            element = None
        msg = f"malformed XML: {expat.ErrorString(exc.code)}"
        if exc.code == expat.errors.codes[expat.errors.XML_ERROR_TAG_MISMATCH] and element:
            raise _TagMismatch(file, exc.lineno, exc.offset, element, msg) from None
        raise WorldFileError(file, exc.lineno, element, msg) from None
    if not root:
        raise WorldFileError(file, None, None, "no XML element found (empty file?)")
    return root[0]


def read_xml_file(path: Path, text: str | None = None, *, multiple_roots: bool = False) -> Node:
    """Read and parse ``path`` (or the already substituted ``text`` of it)."""
    if text is None:
        text = read_text(path)
    return parse_xml_text(text, path, multiple_roots=multiple_roots)


def read_text(path: Path) -> str:
    """File content as text; a missing or unreadable file is a WorldFileError naming it."""
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise WorldFileError(path, None, None, "file not found") from None
    except OSError as exc:
        raise WorldFileError(path, None, None, f"cannot read file: {exc}") from None
