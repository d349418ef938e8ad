"""A CSV cell a spreadsheet shows as text: every CSV practica writes or reads goes through here.

A gradebook, an LMS export, the similarity table, the hand-scoring sheet and the roster report
carry text that students chose (their names, their IDs, their files' names, Assignment 2's
headings). A spreadsheet that opens a CSV evaluates a cell that begins with ``=``, ``+``, ``-`` or
``@`` as a formula (``=HYPERLINK("http://x","click")`` sends a click anywhere, ``=cmd|...`` ran
programs in older Excel), and some also after a leading tab or carriage return: OWASP's "CSV
Injection" and CWE-1236. Quoting the cell does not help (a quote is CSV syntax, not part of the
cell: ``"=1+1"`` is still a formula).

The rule (:func:`neutral`), OWASP's advice: a text cell whose first character is one of
:data:`DANGEROUS` gets a single quote in front (``'=HYPERLINK(...)``), which every spreadsheet
shows as text. A plain number is left alone, so ``-1.5`` in a points column stays the number
-1.5 (:func:`is_number`: digits, one sign, a decimal point, an exponent; nothing a spreadsheet
can call). The csv module quotes a cell that holds a comma, a double quote or a line break, so a
cell cannot spill into the next one; the other cells are written as before, byte for byte.

Reading back is lossless (:func:`original`): practica reads its own gradebook again (``--resume``,
``practica grades rescore``, ``export``, ``template``) and the sheet the instructor filled in, so
the readers here drop the quote the writer added, and a name, an ID or a comment is the same
text after any number of rounds. For that, a text that itself begins with quotes and then a
dangerous character (``'=x``) is also marked (``''=x``), and only a quote followed by such a
text is ever dropped: a name like ``'Ahmed`` is written and read unchanged.

Use :func:`writer`, :class:`DictWriter`, :func:`reader` and :class:`DictReader` as the csv
module's; the project's tests fail on a ``csv.writer`` or ``csv.reader`` anywhere else in
practica, so a new CSV cannot forget the rule.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

#: a cell beginning with one of these is evaluated by some spreadsheet (OWASP's list, and NUL as
#: OWASP's ASVS 5.0 (1.2.10) adds)
DANGEROUS = ("=", "+", "-", "@", "\t", "\r", "\0")
#: what :func:`neutral` puts in front of such a cell
MARK = "'"
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def is_number(text: str) -> bool:
    """``text`` is a plain decimal number (``-1.5``, ``+3``, ``2e-3``): a spreadsheet reads its
    value, never a formula, so it is written as it is."""
    return _NUMBER.fullmatch(text) is not None


def _needs_mark(text: str) -> bool:
    """After any quotes, the text begins with a dangerous character (the quotes count so that
    :func:`original` can tell a mark from a quote the text had)."""
    rest = text.lstrip(MARK)
    return bool(rest) and rest[0] in DANGEROUS


def neutral(value: Any) -> Any:
    """The cell to write for ``value``: a text that would start a formula behind a single quote
    (``'=SUM(1)``), anything else unchanged (numbers, None, ordinary text)."""
    if isinstance(value, str) and _needs_mark(value) and not is_number(value):
        return MARK + value
    return value


def original(cell: str) -> str:
    """The text a cell read from a CSV stands for: :func:`neutral` undone (``'=SUM(1)`` is
    ``=SUM(1)``); a cell practica did not mark is returned as it is."""
    if cell.startswith(MARK) and _needs_mark(cell[1:]):
        return cell[1:]
    return cell


class _Writer:
    """``csv.writer`` with every cell through :func:`neutral`."""

    def __init__(self, f: IO[str], dialect: Any = "excel", **fmt: Any) -> None:
        self._w = csv.writer(f, dialect, **fmt)

    @property
    def dialect(self) -> Any:
        return self._w.dialect

    def writerow(self, row: Iterable[Any]) -> Any:
        return self._w.writerow([neutral(c) for c in row])

    def writerows(self, rows: Iterable[Iterable[Any]]) -> None:
        for r in rows:
            self.writerow(r)


def writer(f: IO[str], dialect: Any = "excel", **fmt: Any) -> _Writer:
    """``csv.writer(f, ...)`` whose cells cannot start a formula (:func:`neutral`)."""
    return _Writer(f, dialect, **fmt)


class DictWriter(csv.DictWriter):
    """``csv.DictWriter`` whose cells, the header's too, cannot start a formula (:func:`neutral`)."""

    def __init__(self, f: IO[str], fieldnames: Any, restval: Any = "", extrasaction: str = "raise",
                 dialect: Any = "excel", **fmt: Any) -> None:
        super().__init__(f, fieldnames, restval, extrasaction, dialect, **fmt)
        self.writer = _Writer(f, dialect, **fmt)  # every row goes through self.writer


class _Reader:
    """``csv.reader`` with every cell through :func:`original`."""

    def __init__(self, f: Iterable[str], dialect: Any = "excel", **fmt: Any) -> None:
        self._r = csv.reader(f, dialect, **fmt)

    @property
    def dialect(self) -> Any:
        return self._r.dialect

    @property
    def line_num(self) -> int:
        return self._r.line_num

    def __iter__(self) -> Iterator[list[str]]:
        return self

    def __next__(self) -> list[str]:
        return [original(c) for c in next(self._r)]


def reader(f: Iterable[str], dialect: Any = "excel", **fmt: Any) -> _Reader:
    """``csv.reader(f, ...)`` giving each cell's text (:func:`original`)."""
    return _Reader(f, dialect, **fmt)


class DictReader(csv.DictReader):
    """``csv.DictReader`` giving each cell's text, the header's too (:func:`original`)."""

    def __init__(self, f: Iterable[str], fieldnames: Any = None, restkey: Any = None, restval: Any = None,
                 dialect: Any = "excel", **fmt: Any) -> None:
        super().__init__(f, fieldnames, restkey, restval, dialect, **fmt)
        self.reader = _Reader(f, dialect, **fmt)  # nothing is read before the first row


class UnreadableCSV(ValueError):
    """A file :func:`read_dicts` could not read as CSV (the message says why, not which option)."""


def read_dicts(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """The header (each name stripped) and the rows of the CSV file ``path`` as a spreadsheet saves
    it (a byte order mark read past), every cell its text (:class:`DictReader`). One reader for the
    instructor's sheets (manual scores, extensions, an LMS's grade sheet), so each reads the same
    encodings and fails the same way: :class:`UnreadableCSV`, which the caller words with its own
    option and error class."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = DictReader(f)
            header = [(h or "").strip() for h in reader.fieldnames or []]
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UnreadableCSV(str(exc)) from None
    return header, rows


__all__ = ["DANGEROUS", "MARK", "DictReader", "DictWriter", "is_number", "neutral", "original", "read_dicts", "reader", "UnreadableCSV", "writer"]
