"""``mascot plan``'s table and lines off a terminal, byte for byte as rich prints them,
without importing rich (about a sixth of the command's start-up).

Off a terminal rich prints no colour or style: a table is its box-drawing characters
around cells padded to each column's widest entry, a line is word-wrapped at the console's
width. :class:`PlainConsole` writes exactly that for what it can render the same way
(plain ASCII text without markup or emoji codes, a table that fits the width, words no
longer than a line) and hands everything else to a rich console it makes then, so the
output is rich's in every case; tests/test_cli_plain.py compares the two.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["PlainTable", "PlainConsole", "plain_width"]

_SAFE = re.compile(r"[ -~]*")  # printable ASCII: one cell a character, no tabs or newlines
_EMOJI = re.compile(r":\S*?:")  # what rich would read as an emoji code
_WORD = re.compile(r"\s*\S+\s*")  # rich's word (rich._wrap.words)


def plain_width(stream: Any = None) -> int | None:
    """The width rich's ``Console()`` would use on ``stream`` (standard output by default)
    when it would print no control codes there, else ``None`` (then use rich).

    Parameters
    ----------
    stream
        The output stream.
    """
    stream = sys.stdout if stream is None else stream
    env = os.environ
    if sys.platform == "win32" or any(
        k in env for k in ("FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE", "JUPYTER_COLUMNS")
    ):
        return None
    try:
        if stream.isatty():
            return None
    except (AttributeError, ValueError):
        return None
    if not (getattr(stream, "encoding", None) or "utf-8").lower().startswith("utf"):
        return None  # rich draws ASCII boxes for other encodings
    columns = env.get("COLUMNS")
    width: int | None = int(columns) if columns is not None and columns.isdigit() else None
    if width is None:
        for fd in (0, 1, 2):  # rich asks standard input, output and error in this order
            try:
                width = os.get_terminal_size(fd).columns
            except (AttributeError, ValueError, OSError):
                continue
            break
        width = width or 80
    return width if width >= 20 else None


def _safe(text: str) -> bool:
    return bool(_SAFE.fullmatch(text)) and "[" not in text and not _EMOJI.search(text)


@dataclass
class PlainTable:
    """A table as ``rich.table.Table(title=...)`` with ``add_column`` and ``add_row`` of
    strings draws it (heavy head, one space of padding).

    Parameters
    ----------
    title
        The title, centred above the table.
    columns
        ``(header, justify)`` per column.
    rows
        The cells, one tuple of strings per row.
    """

    title: str
    columns: Sequence[tuple[str, Literal["left", "right"]]]
    rows: Sequence[Sequence[str]]

    def rich(self) -> Any:
        """The same table as a ``rich.table.Table``."""
        from rich.table import Table

        table = Table(title=self.title)
        for header, justify in self.columns:
            table.add_column(header, justify=justify)
        for row in self.rows:
            table.add_row(*row)
        return table

    def render(self, width: int) -> str | None:
        """The table's lines as rich draws them at ``width``, or ``None`` where rich would
        wrap or shrink something (then rich draws it).

        Parameters
        ----------
        width
            The console's width.
        """
        cells = [self.title] + [h for h, _ in self.columns] + [c for r in self.rows for c in r]
        if not all(_safe(c) and c == c.strip() for c in cells) or any(
            len(r) != len(self.columns) for r in self.rows
        ):
            return None
        widths = [
            max(len(h), *(len(r[i]) for r in self.rows)) if self.rows else len(h)
            for i, (h, _) in enumerate(self.columns)
        ]
        total = sum(widths) + 3 * len(widths) + 1
        if not self.columns or total > width or len(self.title) > total:
            return None

        def row(items: Sequence[str], bar: str) -> str:
            out = [
                (c.rjust(w) if j == "right" else c.ljust(w))
                for c, w, (_, j) in zip(items, widths, self.columns, strict=True)
            ]
            return bar + bar.join(f" {c} " for c in out) + bar

        def rule(left: str, fill: str, mid: str, right: str) -> str:
            return left + mid.join(fill * (w + 2) for w in widths) + right

        lines = []
        if self.title:
            pad = total - len(self.title)
            lines.append(" " * (pad // 2) + self.title + " " * (pad - pad // 2))
        lines.append(rule("┏", "━", "┳", "┓"))
        lines.append(row([h for h, _ in self.columns], "┃"))
        lines.append(rule("┡", "━", "╇", "┩"))
        lines += [row(r, "│") for r in self.rows]
        lines.append(rule("└", "─", "┴", "┘"))
        return "".join(line + "\n" for line in lines)


def wrap_line(text: str, width: int) -> str | None:
    """``text`` word-wrapped as rich's ``Console.print`` wraps it at ``width`` (each line
    keeps its words' trailing spaces up to the width), or ``None`` where rich would do more
    (markup, emoji codes, a word longer than a line, anything but printable ASCII).

    Parameters
    ----------
    text
        One line of text.
    width
        The console's width.
    """
    if not _safe(text):
        return None
    breaks: list[int] = []
    offset = 0
    for m in _WORD.finditer(text):
        start, word = m.start(), m.group(0)
        length = len(word.rstrip())
        if width - offset >= length:
            offset += len(word)
        elif length > width:
            return None  # rich folds the word across lines
        elif offset and start:
            breaks.append(start)
            offset = len(word)
    lines = []
    for a, b in zip([0, *breaks], [*breaks, len(text)], strict=True):
        line = text[a:b]
        if len(line) > width:  # rich's rstrip_end: trailing spaces past the width go
            spaces = len(line) - len(line.rstrip(" "))
            line = line[: len(line) - min(spaces, len(line) - width)][:width]
        lines.append(line)
    return "".join(line + "\n" for line in lines)


class PlainConsole:
    """What ``rich.console.Console(quiet=quiet)`` prints on standard output, for the
    strings and :class:`PlainTable` s it can render without rich; anything else goes to
    a rich console made on first need.

    Parameters
    ----------
    width
        The console's width (:func:`plain_width`).
    quiet
        Print nothing.
    """

    def __init__(self, width: int, quiet: bool = False) -> None:
        self.width = width
        self.quiet = quiet
        self._rich: Any = None

    def _console(self) -> Any:
        if self._rich is None:
            from rich.console import Console

            self._rich = Console(quiet=self.quiet, width=self.width)  # the width it finds
        return self._rich

    def print(self, obj: Any, **kwargs: Any) -> None:
        """Print ``obj`` as rich would.

        Parameters
        ----------
        obj
            A string, a :class:`PlainTable` or any rich renderable.
        **kwargs
            rich's ``Console.print`` options (``markup=False`` is accepted for a string).
        """
        if self.quiet:
            return
        text: str | None = None
        if isinstance(obj, PlainTable) and not kwargs:
            text = obj.render(self.width)
            if text is None:
                obj = obj.rich()
        elif isinstance(obj, str) and set(kwargs) <= {"markup"}:
            text = wrap_line(obj, self.width)
        if text is None:
            self._console().print(obj, **kwargs)
            return
        try:
            sys.stdout.write(text)
            sys.stdout.flush()
        except BrokenPipeError:  # as rich's Console.on_broken_pipe: quiet, exit status 1
            self.quiet = True
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            raise SystemExit(1) from None
