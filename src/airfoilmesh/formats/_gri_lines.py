"""The lines of a ``.gri`` file as its reader sees them, and the reader's blocks of numbers and its messages."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from ..errors import QUOTE_LIMIT, GriError, quote
from .textscan import MAX_TOKEN, fixed_format_floats, fixed_width_ints, long_token, parse_numbers, scan_lines

__all__ = ["INTEGER", "GriLines", "GriReader", "first_true", "plural"]

INTEGER = re.compile(rb"[+-]?[0-9]+")
# no two adjacent repeats of one class (as "[0-9]+\.?[0-9]*" had): a failing match is linear, not quadratic
_FLOAT = re.compile(rb"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:e[+-]?[0-9]+)?|[+-]?(?:inf|infinity|nan)", re.IGNORECASE)


def _a(what: str) -> str:
    return f"an {what}" if what[0] in "aeiou" else f"a {what}"


def plural(count: int, noun: str) -> str:
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def _int_token(tok: bytes) -> int | None:
    """The integer a token writes (decimal digits, an optional sign), or None; None too beyond 18 digits, which
    no count or index of a real file has (and which int64 cannot always hold)."""
    if INTEGER.fullmatch(tok) is None or len(tok.lstrip(b"+-").lstrip(b"0")) > 18:
        return None
    return int(tok)


def _float_token(tok: bytes) -> float | None:
    return float(tok) if _FLOAT.fullmatch(tok) else None


def _fixed_block(lines: GriLines, k0: int, n: int, cols: int, dtype) -> np.ndarray | None:
    """Lines k0 .. k0 + n - 1 parsed without a per-number parse, where they are written in the fixed columns of
    our writer (:func:`fixed_format_floats`, :func:`fixed_width_ints`, which check every character), else None."""
    start = lines.start(k0)
    fixed = (fixed_format_floats(lines.data, start, n, cols) if dtype is np.float64 else
             fixed_width_ints(lines.data, start, n))
    if fixed is None or fixed[0].shape[1] != cols or fixed[1] != int(lines.ends[k0 + n - 1]) + 1:
        return None
    return fixed[0]


def _reject_control(path: str, b: np.ndarray, lines_before: int) -> None:
    """A control character other than whitespace is not text: an error naming its line."""
    control = (b < 9) | ((b > 13) & (b < 32))
    if control.any():
        p = first_true(control)
        line = lines_before + int(np.count_nonzero(b[:p] == 10)) + 1
        raise GriError(path, line, f"found the byte 0x{int(b[p]):02x}, a control character; expected text "
                                   "(a .gri file is text)")


class GriLines:
    """The non-blank lines of a file: where each ends, how many tokens it has, its 1-based number.

    Line k is taken to start after the end of line k - 1: the blank lines between them add only whitespace.
    """

    def __init__(self, path: str, data: bytes):
        self.data = data
        scan = scan_lines(data, drop_blank=True, on_control=partial(_reject_control, path), max_token=MAX_TOKEN)
        if scan.long_token >= 0:  # refused before any token is converted
            raise GriError(path, data.count(b"\n", 0, scan.long_token) + 1,
                           long_token(data, scan.long_token, "numbers and titles"))
        self.ends, self.counts, self.numbers, self.last_line = scan.ends, scan.counts, scan.numbers, scan.last_line
        self.n = self.ends.size

    def start(self, k: int) -> int:
        return int(self.ends[k - 1]) + 1 if k else 0

    def tokens(self, k: int) -> list[bytes]:
        return self.data[self.start(k) : self.ends[k]].split()

    def text(self, k: int) -> bytes:
        """The start of line k, enough to quote."""
        end = int(self.ends[k])
        start = max(self.start(k), self.data.rfind(b"\n", self.start(k), end) + 1)  # after any blank lines
        return self.data[start : min(end, start + 4 * QUOTE_LIMIT)]

    def span(self, k: int, n: int) -> bytes:
        return self.data[self.start(k) : self.ends[k + n - 1]]

    def number(self, k: int) -> int:
        if k >= self.n:
            return self.last_line
        return k + 1 if self.numbers is None else int(self.numbers[k])


@dataclass(frozen=True)
class _Block:
    """The last numeric block read: where it ends and what its header announced, so that a line after it that
    looks like one of its lines can be blamed on the header's count."""

    end: int
    width: int
    header: int
    what: str
    count: str
    n: int


@dataclass
class GriReader:
    path: str
    lines: GriLines
    pos: int = 0
    last: _Block | None = None
    notes: list[str] = field(default_factory=list)  # warnings, issued once the whole file has been read

    def fail(self, k: int | None, message: str):
        line = self.lines.number(k) if k is not None else None
        raise GriError(self.path, line, message)

    def quote_line(self, k: int) -> str:
        return quote(self.lines.text(k))

    def fail_at(self, k: int, message: str, wanted: str):
        """Fail at line k, where ``wanted`` was expected; blame the header of the block just read when line k
        has the shape of that block's lines (its count is too small)."""
        b = self.last
        if (b is not None and k == b.end and k < self.lines.n and int(self.lines.counts[k]) == b.width
                and all(_FLOAT.fullmatch(t) for t in self.lines.tokens(k))):
            self.fail(b.header, f"found {self.quote_line(b.header)}, announcing {plural(b.n, b.what + ' line')}, "
                                f"but line {self.lines.number(k)} after them ({self.quote_line(k)}) is one more by its "
                                f"shape, where {wanted} belongs; expected {b.count} to count all the {b.what} lines")
        self.fail(k, message)

    def header(self, what: str, expected: str, least: int, most: int) -> tuple[int, list[bytes]]:
        k = self.pos
        if k >= self.lines.n:
            self.fail(k, f"file ends where the {what} was expected ({expected})")
        c = int(self.lines.counts[k])
        if c < least or c > most:
            extra = f" ({c} tokens, at most {most})" if c > most else ""
            self.fail_at(k, f"found {self.quote_line(k)}{extra}; expected the {what} ({expected})", f"the {what}")
        self.pos += 1
        return k, self.lines.tokens(k)

    def integer(self, k: int, tok: bytes, what: str, expected: str, low: int = 0, high: int | None = None) -> int:
        value = _int_token(tok)
        if value is None:
            if INTEGER.fullmatch(tok):
                self.fail(k, f"found {what} = {quote(tok)}, too large; expected {expected}")
            self.fail(k, f"found {quote(tok)} where {what} belongs; expected {expected}")
        if value < low or (high is not None and value > high):
            self.fail(k, f"found {what} = {value}; expected {expected}")
        return value

    def block(self, n: int, width: int, dtype, what: str, header: int, count: str,
              extra_ok: bool = False) -> np.ndarray:
        """The next n lines of ``width`` numbers each, announced by the header on line index ``header``.

        Every line must have exactly ``width`` tokens (with ``extra_ok``, the same number >= width on every
        line: the extra columns are dropped). ``count`` names the header's fields that set n and width.
        """
        k0 = self.pos
        lines = self.lines
        if k0 + n > lines.n:
            self.fail(lines.n, f"file ends after {lines.n - k0} of the {n} {what} lines")
        if n == 0:
            values = np.zeros((0, width), dtype=dtype)
        else:
            c = lines.counts[k0 : k0 + n]
            cols = width
            if not (c == width).all():
                if extra_ok and c.min() > width and (c == c[0]).all():
                    cols = int(c[0])
                else:
                    self._misfit(k0, n, width, c, what, header, count)
            values = _fixed_block(lines, k0, n, cols, dtype)
            if values is None:
                values = parse_numbers(lines.span(k0, n), dtype)
            if values is None or values.size != n * cols:
                values = self._strict_block(k0, n, cols, dtype, what)
            values = values.reshape(n, cols)
            if cols != width:
                values = np.ascontiguousarray(values[:, :width])
        self.pos += n
        self.last = _Block(k0 + n, width, header, what, count, n)
        return values

    def _misfit(self, k0: int, n: int, width: int, c: np.ndarray, what: str, header: int, count: str):
        """A line of the block with the wrong number of tokens: tokens shifted between two lines, one bad line
        amid good ones, or (otherwise) a header whose counts disagree with the lines that follow."""
        bad = np.flatnonzero(c != width)
        j = int(bad[0])
        found = f"{plural(int(c[j]), 'value')} ({self.quote_line(k0 + j)})"
        if bad.size == 2 and bad[1] == j + 1 and int(c[j]) + int(c[j + 1]) == 2 * width:
            self.fail(k0 + j, f"found {found} on {_a(what)} line and {int(c[j + 1])} on the next; expected "
                              f"{width} on each (tokens shifted between lines)")
        if bad.size == 1 and j < n - 1:
            self.fail(k0 + j, f"found {found} on {_a(what)} line; expected {width} (line {j + 1} of the {n} "
                              f"{what} lines that line {self.lines.number(header)} announces)")
        self.fail(header, f"found {self.quote_line(header)}, announcing {plural(n, what + ' line')} of {width} values, "
                          f"but line {self.lines.number(k0 + j)} has {found}; expected {count} to match the lines that "
                          "follow")

    def _strict_block(self, k0: int, n: int, cols: int, dtype, what: str) -> np.ndarray:
        """A block numpy would not parse: find its first bad line by bisection and say what is wrong with it.
        Should no line be wrong token by token, the block is parsed token by token."""
        lo, hi = 0, n
        while hi - lo > 8:
            mid = (lo + hi) // 2
            v = parse_numbers(self.lines.span(k0 + lo, mid - lo), dtype)
            if v is not None and v.size == (mid - lo) * cols:
                lo = mid
            else:
                hi = mid
        for j in range(lo, hi):
            self.strict_line(k0 + j, dtype, what)
        return np.array([self.strict_line(k, dtype, what) for k in range(k0, k0 + n)], dtype=dtype)

    def strict_line(self, k: int, dtype, what: str) -> list:
        """The numbers of line k, token by token, failing at the first token that is not one."""
        integer = dtype is np.int64
        row = []
        for tok in self.lines.tokens(k):
            v = _int_token(tok) if integer else _float_token(tok)
            if v is None:
                if integer and INTEGER.fullmatch(tok):
                    self.fail(k, f"found {quote(tok)} on {_a(what)} line, too large; expected a node index")
                self.fail(k, f"found {quote(tok)} on {_a(what)} line; expected "
                             f"{'an integer' if integer else 'a number'}")
            row.append(v)
        return row


def first_true(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])
