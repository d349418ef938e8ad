"""Parse XML into a light tree that remembers, for every element, its file, source line and the
chain of ``<include>`` elements that brought that file in.

Error messages must point at ``file:line <element>``, and for included files also at who included
them ("..., included from demo.world.xml:12"); xml.etree does not keep lines, so we drive expat
ourselves. The tree is plain data (:class:`Node`) that the loader can copy and re-root, which
MVSim's class mechanism (``vehicle:class`` merged into instances) needs.

Untrusted files: a DOCTYPE that declares anything (entities, an external DTD) is refused before
expat expands or fetches anything, so entity bombs ("billion laughs", quadratic blowup) and
external entities (``file:///etc/passwd``) cannot work. MVSim's parser (rapidxml) ignores DTDs,
so no MVSim world can depend on one; a bare ``<!DOCTYPE name>`` declares nothing and is allowed.
This is what defusedxml does, with the same expat handlers, for the ElementTree/SAX/minidom APIs;
we drive expat directly (for line numbers and rapidxml's tolerated quirks), so the handlers are
installed here rather than adding that dependency. File size, nesting depth and element counts
are bounded too (see :mod:`.limits`).
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from ..spec import WorldFileError
from .limits import (
    MAX_MESSAGE_CHARS,
    MAX_XML_DEPTH,
    MAX_XML_FILE_BYTES,
    PARSED_ELEMENTS,
    XML_CHARS,
    Budget,
    LimitExceeded,
    fresh_budget,
    read_at_most,
)

_WRAPPER = "practica-include-root"
_BLANKS = re.compile(r"\s*")
_XML_DECL = re.compile(r"^\s*<\?xml[^>]*\?>", re.DOTALL)
MAX_ELEMENT_CHARS = 100  # an element name longer than this is shortened in messages
ELEMENT_BATCH = 1000  # parsed elements charged to the budget at a time
CHAIN_ENDS = 3  # include sites shown at each end of a long include chain
DOCTYPE_REFUSED = (
    "DOCTYPE declarations (entities, external DTDs) are not allowed in world files: MVSim "
    "ignores them, and they can exhaust memory or read other files"
)


@dataclass(frozen=True, slots=True)
class IncludeSite:
    """Where an ``<include>`` element is: the file that holds it and its line."""

    file: Path
    line: int


class LocatedError(WorldFileError):
    """A WorldFileError that also keeps, as data, the include chain its message names."""

    def __init__(
        self,
        file: str | Path,
        line: int | None,
        element: str | None,
        message: str,
        included_from: tuple[IncludeSite, ...],
    ):
        super().__init__(file, line, element, message)
        self.included_from = included_from


def located_error(
    file: str | Path,
    line: int | None,
    element: str | None,
    message: str,
    included_from: tuple[IncludeSite, ...] = (),
) -> LocatedError:
    """The one way loader errors are built: one line, located, with the include chain.

    ``included_from`` lists the include sites innermost first; each is appended as
    ", included from <file>:<line>" (paths relative to the top-level world's folder when inside
    it). The message is flattened to one line and long quoted values are shortened.
    """
    text = one_line(message)
    if element is not None and len(element) > MAX_ELEMENT_CHARS:
        element = element[:MAX_ELEMENT_CHARS] + "..."
    if included_from:
        base = included_from[-1].file.parent
        shown = [f", included from {_shown(site.file, base)}:{site.line}" for site in included_from]
        if len(shown) > 2 * CHAIN_ENDS + 1:  # a runaway chain: its two ends tell the story
            hidden = len(shown) - 2 * CHAIN_ENDS
            shown = [*shown[:CHAIN_ENDS], f", ... ({hidden} more)", *shown[-CHAIN_ENDS:]]
        text += "".join(shown)
    return LocatedError(file, line, element, text, included_from)


def one_line(message: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` on one line (blanks collapsed), its middle cut out if longer than ``limit``:
    a quoted value of a megabyte, or with newlines, must not flood a terminal."""
    text = " ".join(message.split())
    if len(text) > limit:
        half = limit // 2
        text = f"{text[:half]} ... {text[-half:]}"
    return text


def _shown(path: Path, base: Path) -> str:
    try:
        return str(path.relative_to(base))
    except ValueError:
        return str(path)


@dataclass(slots=True)
class Node:
    """One XML element. ``text`` is its own character data (children's text excluded).

    ``included_from`` is the chain of include sites (innermost first) that brought this element's
    file into the world; empty for elements of the top-level world file.
    """

    tag: str
    attrib: dict[str, str]
    file: Path
    line: int
    text: str = ""
    children: list[Node] = field(default_factory=list)
    included_from: tuple[IncludeSite, ...] = ()

    def find(self, tag: str) -> Node | None:
        """First direct child called ``tag`` (rapidxml's ``first_node(name)``)."""
        for c in self.children:
            if c.tag == tag:
                return c
        return None

    def findall(self, tag: str) -> list[Node]:
        return [c for c in self.children if c.tag == tag]

    def error(self, message: str) -> LocatedError:
        """A WorldFileError located at this element, naming the includes that led here."""
        return located_error(self.file, self.line, self.tag, message, self.included_from)

    def site(self) -> IncludeSite:
        """This element as an include site (for the files it includes)."""
        return IncludeSite(self.file, self.line)

    def last_line(self) -> int:
        """The line of the last element of this subtree (its own line if it has no children)."""
        node = self
        while node.children:
            node = node.children[-1]
        return node.line

    def spans(self, file: str | Path, line: int | None) -> bool:
        """Whether ``file:line`` lies within this element (its subtree's lines, same file)."""
        return (
            line is not None and Path(file) == self.file and self.line <= line <= self.last_line()
        )

    def count(self) -> int:
        """Number of elements in this subtree, itself included."""
        total, pending = 0, [self]
        while pending:
            node = pending.pop()
            total += 1
            pending.extend(node.children)
        return total

    def copy(self) -> Node:
        return Node(
            self.tag,
            dict(self.attrib),
            self.file,
            self.line,
            self.text,
            [c.copy() for c in self.children],
            self.included_from,
        )


def parse_xml_text(
    text: str,
    file: Path,
    *,
    multiple_roots: bool = False,
    included_from: tuple[IncludeSite, ...] = (),
    budget: Budget | None = None,
) -> Node:
    """Parse ``text`` (the content of ``file``) into a :class:`Node` tree.

    With ``multiple_roots`` the text may hold several top-level elements (MVSim allows that in
    included files); they become the children of a synthetic root node. Malformed XML raises
    :class:`WorldFileError` with the line expat reports and the element being parsed; so do a
    DOCTYPE with declarations, nesting deeper than MAX_XML_DEPTH and ``budget`` overruns (the
    characters and elements parsed count against the load's budget, retries included).
    ``included_from`` is stored in every node (and named by every error).
    """
    budget = fresh_budget(budget)
    body = text
    if multiple_roots:
        # Drop the XML declaration (it must stay first) but keep its newlines so lines still match.
        m = _XML_DECL.match(body)
        if m:
            body = "\n" * m.group(0).count("\n") + body[m.end() :]
        doctype = _leading_doctype(body)
        if doctype >= 0:
            line = body.count("\n", 0, doctype) + 1
            raise located_error(file, line, None, DOCTYPE_REFUSED, included_from)
        body = f"<{_WRAPPER}>{body}</{_WRAPPER}>"

    parse = _Parser(file, included_from, budget)
    try:
        return parse(body)
    except _Malformed as strict_error:
        # rapidxml (MVSim's parser) tolerates '<' inside attribute values and closing tags whose
        # name does not match; bundled worlds rely on that. Retry with those two repaired.
        repaired = _ATTR_VALUE.sub(lambda m: m.group(0).replace("<", "&lt;"), body)
        for _ in range(MAX_REPAIRS):
            try:
                return parse(repaired)
            except _TagMismatch as mismatch:
                fixed = _rename_closing_tag(
                    repaired, mismatch.line, mismatch.column, mismatch.open_tag
                )
                if fixed is None:
                    break
                repaired = fixed
            except _Malformed:
                break
        raise strict_error.located() from None


def _leading_doctype(text: str) -> int:
    """Index of a ``<!DOCTYPE`` that comes before any element (only blanks, comments and
    processing instructions before it), else -1. A plain scan, linear in the text: a regular
    expression with nested repetition here would backtrack exponentially on many comments."""
    i, n = 0, len(text)
    while i < n:
        i = _BLANKS.match(text, i).end()
        if text.startswith("<!--", i):
            end = text.find("-->", i + 4)
            if end < 0:
                return -1
            i = end + 3
        elif text.startswith("<?", i):
            end = text.find("?>", i + 2)
            if end < 0:
                return -1
            i = end + 2
        else:
            return i if text.startswith("<!DOCTYPE", i) else -1
    return -1


MAX_REPAIRS = 50
_ATTR_VALUE = re.compile(r"""=\s*("[^"]*"|'[^']*')""")
_CLOSING = re.compile(r"</\s*[^\s>]*\s*>")


class _Malformed(Exception):
    """Expat's verdict on one attempt (the repair loop may still fix it)."""

    def __init__(
        self,
        file: Path,
        line: int,
        element: str | None,
        message: str,
        included_from: tuple[IncludeSite, ...],
    ):
        super().__init__(message)
        self.file, self.line, self.element, self.message = file, line, element, message
        self.included_from = included_from

    def located(self) -> WorldFileError:
        return located_error(self.file, self.line, self.element, self.message, self.included_from)


class _TagMismatch(_Malformed):
    def __init__(self, malformed: _Malformed, column: int):
        super().__init__(
            malformed.file,
            malformed.line,
            malformed.element,
            malformed.message,
            malformed.included_from,
        )
        self.column = column
        self.open_tag = malformed.element or ""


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


class _Refused(Exception):
    """Raised from inside an expat handler to stop parsing at once (DOCTYPE, depth, budget)."""


class _Parser:
    """One file's expat parse into Nodes, with the untrusted-input guards installed."""

    def __init__(self, file: Path, included_from: tuple[IncludeSite, ...], budget: Budget):
        self.file = file
        self.included_from = included_from
        self.budget = budget

    def __call__(self, body: str) -> Node:
        file, included_from, budget = self.file, self.included_from, self.budget
        try:
            budget.charge(XML_CHARS, len(body))
        except LimitExceeded as exc:
            raise located_error(file, None, None, str(exc), included_from) from None
        parser = expat.ParserCreate()
        parser.buffer_text = True
        parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
        stack: list[Node] = []
        texts: list[list[str]] = []
        root: list[Node] = []
        uncharged = [0]  # elements not yet charged to the budget (charged in batches: speed)

        def start(tag: str, attrs: dict[str, str]) -> None:
            if len(stack) >= MAX_XML_DEPTH:
                raise _Refused(f"elements nested deeper than the limit of {MAX_XML_DEPTH} levels")
            uncharged[0] += 1
            if uncharged[0] >= ELEMENT_BATCH:
                charge_elements()
            node = Node(tag, attrs, file, parser.CurrentLineNumber, "", [], included_from)
            if stack:
                stack[-1].children.append(node)
            else:
                root.append(node)
            stack.append(node)
            texts.append([])

        def charge_elements() -> None:
            n, uncharged[0] = uncharged[0], 0
            try:
                budget.charge(PARSED_ELEMENTS, n)
            except LimitExceeded as exc:
                raise _Refused(str(exc)) from None

        def end(tag: str) -> None:
            stack.pop().text = "".join(texts.pop())

        def chars(data: str) -> None:
            if texts:
                texts[-1].append(data)

        def doctype(name: str, system_id: str | None, public_id: str | None, internal: int):
            # A bare <!DOCTYPE name> declares nothing; anything else is refused before expat
            # reads a single declaration (so no entity is ever defined, expanded or fetched).
            if system_id or public_id or internal:
                raise _Refused(DOCTYPE_REFUSED)

        def entity(*_args: object) -> None:
            raise _Refused(DOCTYPE_REFUSED)

        parser.StartElementHandler = start
        parser.EndElementHandler = end
        parser.CharacterDataHandler = chars
        parser.StartDoctypeDeclHandler = doctype
        parser.EntityDeclHandler = entity
        parser.UnparsedEntityDeclHandler = entity
        parser.ExternalEntityRefHandler = entity
        try:
            parser.Parse(body, True)
            charge_elements()
        except _Refused as exc:
            element = stack[-1].tag if stack and stack[-1].tag != _WRAPPER else None
            raise located_error(
                file, parser.CurrentLineNumber, element, str(exc), included_from
            ) from None
        except expat.ExpatError as exc:
            element = stack[-1].tag if stack else None
            if element == _WRAPPER:
                element = None
            msg = f"malformed XML: {expat.ErrorString(exc.code)}"
            malformed = _Malformed(file, exc.lineno, element, msg, included_from)
            if exc.code == expat.errors.codes[expat.errors.XML_ERROR_TAG_MISMATCH] and element:
                raise _TagMismatch(malformed, exc.offset) from None
            raise malformed from None
        if not root:
            raise located_error(
                file, None, None, "no XML element found (empty file?)", included_from
            )
        return root[0]


def read_xml_file(
    path: Path,
    text: str | None = None,
    *,
    multiple_roots: bool = False,
    budget: Budget | None = None,
) -> Node:
    """Read and parse ``path`` (or the already substituted ``text`` of it)."""
    if text is None:
        text = read_text(path)
    return parse_xml_text(text, path, multiple_roots=multiple_roots, budget=budget)


def read_text(
    path: Path,
    included_from: tuple[IncludeSite, ...] = (),
    max_bytes: int = MAX_XML_FILE_BYTES,
) -> str:
    """File content as text; a missing, unreadable, special or too large file is a
    WorldFileError naming it (at most ``max_bytes`` are ever read; FIFOs and devices are never
    opened, so reading cannot block)."""

    def fail(message: str) -> WorldFileError:
        return located_error(path, None, None, message, included_from)

    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise fail("not a regular file")
        with open(path, "rb") as f:
            data = read_at_most(f, max_bytes)
    except FileNotFoundError:
        raise fail("file not found") from None
    except OSError as exc:
        raise fail(f"cannot read file: {exc}") from None
    if len(data) > max_bytes:
        raise fail(f"file is larger than the limit of {max_bytes} bytes")
    return data.decode("utf-8", errors="replace")
