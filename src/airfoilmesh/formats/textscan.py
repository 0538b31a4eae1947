"""Reading text fast: the line scanner (:func:`scan_lines`), the bound on a token's length, and blocks of numbers
parsed in one call or, where they are laid out in the fixed columns of our writers (:mod:`.textio`), without a
per-number parse.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..errors import quote
from .textio import BLOCK_ROWS, POW10

__all__ = ["scan_lines", "LineScan", "parse_numbers", "fixed_width_ints", "fixed_format_floats", "long_token",
           "MAX_TOKEN"]

_X87 = np.finfo(np.longdouble).nmant == 63 and np.dtype(np.longdouble).itemsize == 16 and sys.byteorder == "little"

_CHUNK = 1 << 17  # bytes scanned at a time: the scan's scratch arrays stay in the cache
MAX_TOKEN = 256
"""Longest token (number or name) the text readers take: a longer one is refused before any conversion, so that no
token costs more than a bounded parse (Python's int() refuses 4,300 digits; a regular expression on a long token
can take seconds)."""


class LineScan(NamedTuple):
    """The lines of a text, as :func:`scan_lines` finds them (offsets absolute, into the data scanned)."""

    ends: np.ndarray
    """(L,) int64: where each line ends (its newline, or the end of the text for a last line without one)."""
    counts: np.ndarray
    """(L,) int32 (int64 for texts from 2 GiB): its number of whitespace-separated tokens."""
    numbers: np.ndarray | None
    """(L,) int64 1-based line numbers, counted from ``start``, when blank lines were dropped; None when line k
    is line k + 1."""
    last_line: int
    """The number of the line after the last newline."""
    start: int
    """Where the scan started."""
    long_token: int = -1
    """Where the first token longer than ``max_token`` starts (absolute offset), -1 for none (or not checked)."""

    def starts(self) -> np.ndarray:
        """(L,) int64: where each line starts (after the previous line's newline; with blank lines dropped, the
        blank lines before a line are part of it)."""
        starts = np.empty_like(self.ends)
        if starts.size:
            starts[0] = self.start
            starts[1:] = self.ends[:-1] + 1
        return starts


def scan_lines(data: bytes | memoryview, start: int = 0, end: int | None = None, *, drop_blank: bool = False,
               on_control: Callable[[np.ndarray, int], None] | None = None,
               max_token: int | None = None) -> LineScan:
    """The lines of ``data[start:end]`` and the number of tokens (split on ASCII whitespace) on each.

    One vectorised pass, chunk by chunk (docs/design/formats.md, "Scanning"). A last line without a newline
    counts as a line.

    Parameters
    ----------
    drop_blank : bool
        Leave out the lines without a token (and give their numbers in ``numbers``).
    on_control : callable, optional
        Called as ``on_control(chunk, lines_before)`` for a chunk (uint8) that holds a byte below 32 other than
        a newline (a tab, a CR, or a control character), ``lines_before`` the newlines before it; it may raise.
    max_token : int, optional
        Find the first token longer than this (``long_token``), from the gaps between token starts and newlines.

    Examples
    --------
    >>> scan = scan_lines(b"3 4\\n\\n 5 6 7\\nend")
    >>> scan.counts.tolist(), scan.ends.tolist(), scan.starts().tolist()
    ([2, 0, 3, 1], [3, 4, 11, 15], [0, 4, 5, 12])
    >>> scan_lines(b"3 4\\n\\n 5 6 7\\nend", drop_blank=True).numbers.tolist()
    [1, 3, 4]
    >>> scan_lines(b"3 4\\n12345678 5\\n", max_token=6).long_token
    4
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    end = buf.size if end is None else end
    word = np.zeros(_CHUNK + 1, dtype=bool)  # word[1 + i]: byte i is not whitespace; word[0]: the byte before
    event = np.empty(_CHUNK, dtype=bool)  # a token starts or a line ends
    newline = np.empty(_CHUNK, dtype=bool)
    low = np.empty(_CHUNK, dtype=bool) if on_control is not None else None
    count_type = np.int32 if end - start < 2**31 else np.int64
    ends, counts, numbers = [], [], []
    dense = True  # no blank line dropped yet: line k is line k + 1
    kept = 0
    pending = 0  # tokens since the last newline
    n_lines = 0  # newlines before the chunk
    long_at = -1  # the first token longer than max_token
    last_event = -1  # the last token start or newline before the chunk (absolute)
    last_newline = start - 1  # the last newline before the chunk (absolute; before the start: none)

    def keep(line_end: np.ndarray, c: np.ndarray):
        nonlocal dense, kept
        if drop_blank:
            full = c.all()
            if not full and dense:
                dense = False
                numbers.append(np.arange(1, kept + 1))
            if not dense:
                numbers.append(np.flatnonzero(c) + (n_lines + 1))
            if not full:
                line_end, c = line_end[c > 0], c[c > 0]
            kept += c.size
        ends.append(line_end)
        counts.append(c)

    for i in range(start, end, _CHUNK):
        b = buf[i : min(i + _CHUNK, end)]
        m = b.size
        np.greater(b, 32, out=word[1 : m + 1])
        np.greater(word[1 : m + 1], word[:m], out=event[:m])
        np.equal(b, 10, out=newline[:m])
        np.logical_or(event[:m], newline[:m], out=event[:m])
        ev = np.flatnonzero(event[:m])
        at = np.flatnonzero(newline[:m][ev])
        if low is not None:
            np.less(b, 32, out=low[:m])
            if np.count_nonzero(low[:m]) != at.size:  # tabs or CRs, or bytes that are not text
                on_control(b, n_lines)
        c = np.empty(at.size, dtype=count_type)
        if at.size:
            c[0] = at[0] + pending
            np.subtract(at[1:], at[:-1], out=c[1:], casting="unsafe")
            c[1:] -= 1
            pending = ev.size - 1 - int(at[-1])
        else:
            pending += ev.size
        line_end = ev[at] + i
        keep(line_end, c)
        n_lines += at.size
        if max_token is not None and long_at < 0 and ev.size:
            # no token is longer than its line: only a chunk with a line longer than max_token is looked at
            if at.size == 0 or line_end[0] - last_newline > max_token or i + m - 1 - line_end[-1] > max_token or (
                    at.size > 1 and int(np.diff(line_end).max()) > max_token):
                if last_event >= 0 and ev[0] + i - last_event > max_token:
                    long_at = _long_token_in(buf, last_event, ev[0] + i, max_token)
                if long_at < 0:
                    long_at = _long_token_of_chunk(b, word[1 : m + 1], ev, max_token, i)
            last_event = int(ev[-1]) + i
        if at.size:
            last_newline = int(line_end[-1])
        word[0] = word[m]
    if max_token is not None and long_at < 0 and last_event >= 0 and end - last_event > max_token:
        long_at = _long_token_in(buf, last_event, end, max_token)
    if end > start and buf[end - 1] != 10:  # the last line, without a newline
        keep(np.array([end], dtype=np.int64), np.array([pending], dtype=count_type))
    if not ends:
        return LineScan(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=count_type), None, n_lines + 1, start,
                        long_at)
    return LineScan(np.concatenate(ends), np.concatenate(counts), None if dense else np.concatenate(numbers),
                    n_lines + 1, start, long_at)


def _long_token_of_chunk(b: np.ndarray, word: np.ndarray, ev: np.ndarray, max_token: int, offset: int) -> int:
    """The first token of the chunk ``b`` (its bytes above the space: ``word``) longer than ``max_token``
    between two of its events ``ev`` (token starts and newlines), as an absolute offset; -1 for none.

    A token is no longer than the gap to the next event, so only the (rare) wide gaps are measured, all at
    once: the token ends where its run of ``word`` falls, before the next event."""
    wide = np.flatnonzero(np.diff(ev) > max_token)
    if wide.size == 0:
        return -1
    s = ev[wide]
    s = s[b[s] != 10]  # token starts, not newlines
    if s.size == 0:
        return -1
    fall = np.flatnonzero(word[:-1] > word[1:]) + 1  # the first byte after each run of token bytes
    e = fall[np.minimum(np.searchsorted(fall, s), fall.size - 1)]
    long = np.flatnonzero(e - s > max_token)
    return int(s[long[0]]) + offset if long.size else -1


def _long_token_in(buf: np.ndarray, a: int, b: int, max_token: int) -> int:
    """``a`` if a token starts there and runs more than ``max_token`` bytes before ``b``, else -1."""
    if buf[a] <= 32:
        return -1
    space = np.flatnonzero(buf[a : min(b, a + max_token + 1)] <= 32)
    return -1 if space.size else a


def long_token(data: bytes | memoryview, offset: int, expected: str) -> str:
    """The message for the token longer than :data:`MAX_TOKEN` that starts at ``offset`` (``expected``: what the
    reader takes there, e.g. "numbers"), quoting its start."""
    buf = np.frombuffer(data, dtype=np.uint8)
    space = np.flatnonzero(buf[offset:] <= 32)
    length = int(space[0]) if space.size else buf.size - offset
    return (f"found a token of {length} characters ({quote(bytes(data[offset : offset + 200]).split()[0])}); "
            f"expected {expected} of at most {MAX_TOKEN} characters")


def parse_numbers(text: bytes | memoryview, dtype, count: int | None = None) -> np.ndarray | None:
    """The numbers of ``text`` in one numpy call, or None if the text holds anything else (or, ``count`` given,
    not ``count`` numbers).

    Text of whitespace only holds no number (numpy 2.4's ``fromstring`` finds one there: ``[0]`` or ``[-1.]``).

    Examples
    --------
    >>> parse_numbers(b" 1 2\\n3 ", np.int64, 3).tolist(), parse_numbers(b"\\n", np.int64, 0).tolist()
    ([1, 2, 3], [])
    >>> parse_numbers(b"1 x", np.float64) is None
    True
    """
    text = bytes(text) if isinstance(text, memoryview) else text
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            a = np.fromstring(text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):  # numpy < 2 warns where 2 raises
            return None
    if a.size == 1 and not text.strip():
        a = a[:0]
    return a if count is None or a.size == count else None


def _columns_any(a: np.ndarray) -> np.ndarray:
    """``a.any(axis=0)`` of a (K, W) bool array, by halving its rows (each step one vector operation over a
    contiguous half): numpy's reduction over the rows of a narrow array costs a call per row."""
    while a.shape[0] > 1:
        half = a.shape[0] // 2
        folded = a[:half] | a[half : 2 * half]
        if a.shape[0] % 2:
            folded[0] |= a[-1]
        a = folded
    return a[0] if a.shape[0] else np.zeros(a.shape[1], dtype=bool)


def fixed_width_ints(data: bytes, start: int, n: int) -> tuple[np.ndarray, int] | None:
    """Parse ``n`` lines of right-aligned non-negative integer columns of one fixed width (as our writers and
    :func:`int_table` write them) starting at byte ``start``, without a per-number parse.

    Every line must have the first line's length, a space in every column between tokens on every line, and
    each token's digits right-aligned in its column: that is the whole structure checked, so tokens cannot shift
    between lines. Returns ``(values (n, columns) int64, end offset)``, or None where the lines are not so
    (the caller then parses them the general way).
    """
    if n == 0:
        return None
    nl = data.find(b"\n", start)
    if nl < 0:
        return None
    width = nl - start + 1
    end = start + n * width
    if width < 2 or end > len(data):
        return None
    a = np.frombuffer(data, dtype=np.uint8, count=n * width, offset=start).reshape(n, width)
    if (a[:, -1] != 10).any():
        return None
    body = a[:, :-1]
    if body.shape[1] and body[0, -1] == 13:  # CRLF, on every line (or a digit would be taken for the CR)
        if (body[:, -1] != 13).any():
            return None
        body = body[:, :-1]
    # Block by block, two passes: which columns are blank on every line (the separators), then each block's
    # tokens, transposed so that each column of the text is contiguous.
    used = np.zeros(body.shape[1], dtype=bool)
    for i in range(0, n, BLOCK_ROWS):
        part = body[i : i + BLOCK_ROWS]
        other = part != 32
        if ((part - np.uint8(48) > 9) & other).any():
            return None
        used |= _columns_any(other)
    at = np.flatnonzero(used)
    if at.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(at) > 1)
    first_col = np.concatenate([[at[0]], at[breaks + 1]])
    last_col = np.concatenate([at[breaks], [at[-1]]])
    if (last_col - first_col >= 18).any():
        return None
    out = np.empty((n, first_col.size), dtype=np.int64)
    for i in range(0, n, BLOCK_ROWS):
        cols = np.ascontiguousarray(body[i : i + BLOCK_ROWS].T)  # (width, rows)
        digit = cols - np.uint8(48)  # wraps below '0': a digit is <= 9, a blank is not
        is_digit = digit <= 9
        # right-aligned: a token's last column is a digit on every line, and inside a token no blank follows a digit
        if not is_digit[last_col].all():
            return None
        for s_, e_ in zip(first_col, last_col):
            if e_ > s_ and (is_digit[s_:e_] & ~is_digit[s_ + 1 : e_ + 1]).any():
                return None
        digit *= is_digit
        for t, (s_, e_) in enumerate(zip(first_col, last_col)):
            v = digit[s_].astype(np.int64)
            for c in range(s_ + 1, e_ + 1):
                v *= 10
                v += digit[c]
            out[i : i + cols.shape[1], t] = v
    return out, end


_FIELD = 24  # characters of a float_table value: ' d.dddddddddddddddde+dd' (a third exponent digit in the last)
_DIGIT_AT = np.r_[1, 3:19]  # the 17 significant digits of a field


def fixed_format_floats(data: bytes, start: int, n: int, cols: int) -> tuple[np.ndarray, int] | None:
    """Parse ``n`` lines of ``cols`` values exactly as :func:`float_table` writes them, starting at byte ``start``,
    without a per-number parse; None where the text is not exactly so (the caller parses it the general way).

    Every character is checked in its place (sign or blank, 17 digits with the point after the first, ``e``,
    the exponent's sign and two or three digits, a blank between values, a newline after the last). Each value
    is its 17 digits divided (or multiplied) by a power of ten in 64-bit extended precision, then rounded to a
    double: the correctly rounded value, as ``float()`` of the text gives it, unless the extended result falls
    exactly halfway between two doubles (about once in 2,000 values), and those are parsed by ``float()``.

    Returns
    -------
    (values (n, cols) float64, end offset) or None.
    """
    width = (_FIELD + 1) * cols
    end = start + n * width
    if not _X87 or n == 0 or end > len(data):
        return None
    out = np.empty((n, cols))
    for i in range(0, n, BLOCK_ROWS):
        rows = np.frombuffer(data, dtype=np.uint8, count=min(BLOCK_ROWS, n - i) * width, offset=start + i * width)
        rows = rows.reshape(-1, width)
        if (rows[:, -1] != 10).any() or (cols > 1 and (rows[:, _FIELD : -1 : _FIELD + 1] != 32).any()):
            return None
        for c in range(cols):
            v = _fixed_field(rows[:, (_FIELD + 1) * c : (_FIELD + 1) * c + _FIELD])
            if v is None:
                return None
            out[i : i + rows.shape[0], c] = v
    return out, end


def _fixed_field(f: np.ndarray) -> np.ndarray | None:
    """The doubles of (K, 24) uint8 fields ' d.dddddddddddddddde+dd', or None if one is not of that form."""
    digits = f[:, _DIGIT_AT] - np.uint8(48)
    e1 = f[:, 21:23] - np.uint8(48)
    e3 = f[:, 23]
    if ((digits > 9).any() or (e1 > 9).any() or ((e3 != 32) & (e3 - np.uint8(48) > 9)).any()
            or (f[:, 2] != 46).any() or (f[:, 19] != 101).any() or ((f[:, 20] != 43) & (f[:, 20] != 45)).any()
            or ((f[:, 0] != 32) & (f[:, 0] != 45)).any()):
        return None
    mant = digits[:, 0].astype(np.int64)
    for d in range(1, 17):
        mant *= 10
        mant += digits[:, d]
    exp = e1[:, 0].astype(np.int64) * 10 + e1[:, 1]
    three = e3 != 32
    exp[three] = exp[three] * 10 + (e3[three] - 48)
    exp[f[:, 20] == 45] *= -1
    k = exp - 16  # value = mant * 10**k
    far = np.abs(k) > 27  # beyond the powers of ten exact in extended precision: float() the text
    k[far] = 0
    x = mant.astype(np.longdouble)
    up = k > 0
    if up.any():
        x[up] *= POW10[k[up] + 340]
    down = np.flatnonzero(~up)
    x[down] /= POW10[340 - k[down]]  # each exact but for one rounding to 64 bits
    v = x.astype(np.float64)
    # Halfway between two doubles after that rounding (the 11 bits of the 64-bit significand below a double's 53
    # are 10000000000), rounding again may be wrong: float() the text instead.
    tie = (x.view(np.uint64)[::2] & 0x7FF) == 0x400
    for j in np.flatnonzero(tie | far):
        v[j] = abs(float(f[j].tobytes()))
    v[f[:, 0] == 45] *= -1
    return v
