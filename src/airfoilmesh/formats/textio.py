"""Fast, exact text tables (floats at 17 significant digits, integers, exact fixed point) and atomic writes.

The digits are computed with numpy over whole arrays; every number written reads back to the identical value
(docs/design/formats.md, "Exact text").
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import quote

__all__ = ["atomic_write", "atomic_write_parts", "check_output_path", "check_output_folder", "format_floats",
           "format_ints", "format_uints", "float_table", "int_table", "uint_table", "join_columns", "text_column",
           "FIXED_POINT_BITS", "scan_fixed_point", "fixed_point_rows", "float_rows", "scan_lines", "LineScan",
           "parse_numbers", "fixed_width_ints", "long_token", "MAX_TOKEN"]

_DIGITS = 17
_LONG_OK = np.finfo(np.longdouble).nmant >= 63  # 80-bit x87 or binary128: enough guard digits


def check_output_path(path: str | os.PathLike) -> Path:
    """Raise the error :func:`atomic_write` would raise for ``path`` because of where it points.

    Commands call it for each output before they compute anything, so that a wrong output path fails at once.

    Raises
    ------
    IsADirectoryError
        ``path`` is an existing folder.
    FileNotFoundError, NotADirectoryError
        Its folder does not exist, or is a file.
    """
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a folder; expected the name of a file to write", str(path))
    if not folder.is_dir():
        if folder.exists():
            raise NotADirectoryError(errno.ENOTDIR, f"{folder} is not a folder", str(path))
        raise FileNotFoundError(errno.ENOENT, f"the folder {folder} does not exist", str(path))
    return path


def check_output_folder(path: str | os.PathLike) -> Path:
    """Raise NotADirectoryError if ``path``, a folder to write into (created if needed), is an existing file."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "is a file; expected a folder to write into", str(path))
    return path


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename it into place.

    A failure (or an interruption) never leaves a half-written or clobbered file at ``path``. Errors name
    ``path``, never the temporary file.
    """
    return atomic_write_parts(path, [data.encode() if isinstance(data, str) else data])


def atomic_write_parts(path: str | os.PathLike, parts: Iterable, size: int | None = None) -> Path:
    """:func:`atomic_write` for data in pieces (bytes, or memoryviews of arrays cast to bytes), written one
    after another without joining them: a binary mesh file is not copied once more in memory.

    ``size``, the number of bytes the pieces hold (counted here when ``parts`` is a list), lets the file's
    blocks be reserved before the first byte is written.
    """
    path = check_output_path(path)
    if size is None and isinstance(parts, (list, tuple)):
        size = sum(len(part) for part in parts)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        reserved = _reserve(fd, size)
        with os.fdopen(fd, "wb") as f:
            written = 0
            for part in parts:
                written += f.write(part)
            if reserved and written != size:
                f.truncate(written)  # a wrong size given: the file holds what was written, no more
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes the file private; give it the usual permissions
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno is not None:
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
        raise
    return path


def _reserve(fd: int, size: int | None) -> bool:
    """Reserve the blocks of a new file of ``size`` bytes before it is written, when the file system can.

    ext4 writes the late-allocated blocks of a file renamed over an existing one inside the rename
    (docs/design/formats.md, "Atomic writes and block reservation").
    """
    if not size or size < _RESERVE_FROM or not hasattr(os, "posix_fallocate"):
        return False
    try:
        os.posix_fallocate(fd, 0, size)
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            raise
        return False  # not supported here: written as it comes
    return True


_RESERVE_FROM = 1 << 20
_PAIRS = np.array([[48 + i // 10, 48 + i % 10] for i in range(100)], dtype=np.uint8)
_POW10 = np.power(np.longdouble(10), np.arange(-340, 341).astype(np.longdouble))


def _digits_to_chars(values: np.ndarray, width: int, out: np.ndarray | None = None) -> np.ndarray:
    """(K, width) uint8 ASCII digits of non-negative int64 ``values`` (< 10**18), zero-padded on the left."""
    if out is None:
        out = np.empty((values.size, width), dtype=np.uint8)
    if width > 9:
        # Split into two halves that fit uint32, whose divisions numpy vectorises far better than int64's.
        high, low = np.divmod(values, 10**9)
        _digits_to_chars(high, width - 9, out[:, : width - 9])
        _digits_to_chars(low, 9, out[:, width - 9 :])
        return out
    v = values.astype(np.uint32)
    col = width
    while col >= 2:
        q = v // 100
        out[:, col - 2 : col] = _PAIRS[v - q * 100]
        v = q
        col -= 2
    if col == 1:
        out[:, 0] = (v % 10).astype(np.uint8) + 48
    return out


def _write_floats(v: np.ndarray, out: np.ndarray) -> None:
    """Write float64 values ``v`` (K,) as 24-character fields into the (K, 24) uint8 view ``out``."""
    a = np.abs(v)
    zero = a == 0
    special = ((a < 1e-290) & ~zero) | (a > 1e290) | ~np.isfinite(a)  # extreme or non-finite: rare, use repr
    if not _LONG_OK:
        special[:] = True
    any_special = bool(special.any())
    if any_special or zero.any():
        a = np.where(special | zero, 1.0, a)
    e10 = np.floor(np.log10(a)).astype(np.int64)
    mant = np.rint(a.astype(np.longdouble) * _POW10[_DIGITS - 1 - e10 + 340]).astype(np.int64)
    # log10 can be off by one next to a power of ten; fix the exponent so the mantissa has 17 digits.
    off = (mant >= 10**_DIGITS).astype(np.int64) - (mant < 10 ** (_DIGITS - 1))
    if off.any():
        fix = np.flatnonzero(off)
        e10[fix] += off[fix]
        m = np.rint(a[fix].astype(np.longdouble) * _POW10[_DIGITS - 1 - e10[fix] + 340]).astype(np.int64)
        over = m >= 10**_DIGITS
        m[over] //= 10
        e10[fix[over]] += 1
        mant[fix] = m
    if zero.any():
        mant[zero] = 0
        e10[zero] = 0
    digits = _digits_to_chars(mant, _DIGITS)
    out[:, 0] = np.where(np.signbit(v), 45, 32)
    out[:, 1] = digits[:, 0]
    out[:, 2] = 46
    out[:, 3:19] = digits[:, 1:]
    out[:, 19] = 101
    out[:, 20] = np.where(e10 < 0, 45, 43)
    ae = np.abs(e10)
    big = ae >= 100
    out[:, 21:23] = _PAIRS[np.where(big, ae // 10, ae)]
    out[:, 23] = np.where(big, 48 + ae % 10, 32)
    if any_special:
        for i in np.flatnonzero(special):
            text = repr(float(v[i])).encode()
            if not text.startswith(b"-"):
                text = b" " + text
            out[i] = 32
            out[i, : len(text)] = np.frombuffer(text, dtype=np.uint8)


def format_floats(values: np.ndarray) -> np.ndarray:
    """Format float64 values as fixed-width scientific text with 17 significant digits.

    Parameters
    ----------
    values : (K,) float64

    Returns
    -------
    (K, 24) uint8 ASCII, e.g. ``' 1.2345678901234567e+00'`` or ``'-1.2345678901234567e-05'``; every finite
    value reads back as the identical double.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    out = np.empty((v.size, 24), dtype=np.uint8)
    _write_floats(v, out)
    return out


def format_ints(values: np.ndarray, width: int | None = None) -> np.ndarray:
    """Format integers as right-aligned fixed-width ASCII (K, width) uint8; ``width`` defaults to the widest."""
    v = np.asarray(values, dtype=np.int64).ravel()
    neg = v < 0
    a = np.abs(v)
    ndig_max = len(str(int(a.max()))) if a.size else 1
    width = max(width or 0, ndig_max + int(neg.any()))
    out = _digits_to_chars(a, width)
    ndig = np.ones(v.size, dtype=np.int64)
    for k in range(1, ndig_max):
        ndig += a >= 10**k
    first = width - ndig  # column of the leading digit
    for col in range(width - 1):
        blank = first > col
        out[blank, col] = 32
    if neg.any():
        rows = np.flatnonzero(neg)
        out[rows, first[rows] - 1] = 45
    return out


def join_columns(cols: list[np.ndarray]) -> bytes:
    """Join (K, w_i) uint8 ASCII column blocks with single spaces and end each row with a newline."""
    k = cols[0].shape[0]
    if k == 0:
        return b""
    width = sum(c.shape[1] for c in cols) + len(cols)
    buf = np.full((k, width), 32, dtype=np.uint8)
    pos = 0
    for c in cols:
        buf[:, pos : pos + c.shape[1]] = c
        pos += c.shape[1] + 1
    buf[:, -1] = 10
    return buf.tobytes()


def float_table(a: np.ndarray) -> bytes:
    """A (K, C) float array as K text lines of C values at full double precision (17 digits)."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    k, c = a.shape
    if k == 0:
        return b""
    buf = np.empty((k, 25 * c), dtype=np.uint8)
    for i in range(c):
        _write_floats(np.ascontiguousarray(a[:, i]), buf[:, 25 * i : 25 * i + 24])
        buf[:, 25 * i + 24] = 32
    buf[:, -1] = 10
    return buf.tobytes()


def int_table(a: np.ndarray) -> bytes:
    """A (K, C) int array as K text lines, columns right-aligned."""
    a = np.asarray(a, dtype=np.int64)
    if a.ndim == 1:
        a = a[:, None]
    if a.shape[0] == 0:
        return b""
    return join_columns([format_ints(a[:, i]) for i in range(a.shape[1])])


# ------------------------------------------------------------------------ exact fixed-point rows
FIXED_POINT_BITS = 10
"""Values that are multiples of 2^-FIXED_POINT_BITS below 2^20 in magnitude are written in fixed point."""
_FIXED_LIMIT = 2**30  # 2^20 in units of 2^-10
_ROWS = 1 << 14  # rows per block of the passes over a table (their temporaries stay in the cache)


def _four_digit_table() -> np.ndarray:
    """(20000,) uint32, each four ASCII bytes: 0-9999 blank-padded (0 all blank), then 0-9999 zero-padded."""
    z = np.array([[48 + (i // 10**k) % 10 for k in (3, 2, 1, 0)] for i in range(10**4)], dtype=np.uint8)
    b = z.copy()
    for col in range(4):
        b[np.arange(10**4) < 10 ** (3 - col), col] = 32
    return np.ascontiguousarray(np.concatenate([b, z])).view(np.uint32).ravel()


_DIGITS4 = _four_digit_table()
_ZERO = np.frombuffer(b"   0", dtype=np.uint32)[0]


def _int_groups(v: np.ndarray) -> np.ndarray:
    """Non-negative integers (K,) as right-aligned ASCII in four-byte groups: (K, G) uint32 (G groups, enough for
    the largest), four digits at a time from a table: zero-padded below a non-zero group, else blank-padded."""
    width = len(str(int(v.max()))) if v.size else 1
    groups = -(-width // 4)
    out = np.empty((v.size, groups), dtype=np.uint32)
    small = v < 2**32
    high = v.astype(np.uint32) if small.all() else v  # uint32 divisions are the quicker
    for g in range(groups - 1, -1, -1):
        high, low = np.divmod(high, 10**4)
        pad = v >= 10**4 if g == groups - 1 else high > 0
        out[:, g] = np.take(_DIGITS4, low + pad * 10**4)
    out[v == 0, -1] = _ZERO
    return out


def _int_column(values: np.ndarray) -> np.ndarray:
    """Non-negative integers (K,) as right-aligned ASCII (K, width) uint8, the width of the largest."""
    v = np.asarray(values, dtype=np.int64)
    width = len(str(int(v.max()))) if v.size else 1
    chars = _int_groups(v).view(np.uint8).reshape(v.size, -1)
    return chars[:, chars.shape[1] - width :]


def _fixed_point(n: np.ndarray, d: int) -> np.ndarray:
    """Exact fixed-point text of the values ``n / 2^d`` (n (K,) int64, |n| < 2^30): (K, w) uint8 with d
    decimals, the sign just before the first digit. ``n / 2^d = n 5^d / 10^d``: its d decimals are exact."""
    ip, fp = np.divmod(np.abs(n) * 5**d, 10**d)
    digits = _int_column(ip)
    w_i = digits.shape[1]
    out = np.empty((n.size, w_i + 2 + d), dtype=np.uint8)
    out[:, 0] = 32
    out[:, 1 : 1 + w_i] = digits
    neg = np.flatnonzero(n < 0)
    first = (digits[neg] != 32).argmax(axis=1)  # column of the lead digit
    out[neg, first] = 45  # just before it (column 0 of ``out`` is the sign's place for the widest)
    out[:, 1 + w_i] = 46
    out[:, 2 + w_i :] = _int_column(fp + 10**d)[:, 1:]  # d digits, zero-padded: 10^d + fp without its 1
    return out


def _units(block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A block of values in units of 2^-10 as int64, and where that is exact and below the limit."""
    s = block * 2.0**FIXED_POINT_BITS  # exact: a power of two
    with np.errstate(invalid="ignore"):
        n = s.astype(np.int64)
    ok = n == s
    ok &= n < _FIXED_LIMIT
    ok &= n > -_FIXED_LIMIT
    return n, ok


def scan_fixed_point(ref: np.ndarray) -> tuple[np.ndarray, int, int, int]:
    """Which rows of ``ref`` (K, 6) float64 can be written in fixed point (:func:`fixed_point_rows`).

    Returns
    -------
    short : (K,) bool
        The rows whose values are all multiples of 2^-FIXED_POINT_BITS below 2^20 in magnitude.
    d : int
        The fewest decimals (>= 1) that write the values of those rows exactly (they are multiples of 2^-d).
    lo, hi : int
        Their smallest and largest value, in units of 2^-FIXED_POINT_BITS.
    """
    k = ref.shape[0]
    short = np.empty(k, dtype=bool)
    bits, lo, hi = 0, _FIXED_LIMIT, -_FIXED_LIMIT
    for i in range(0, k, _ROWS):
        n, ok = _units(ref[i : i + _ROWS])
        if ok.all():  # the usual block: one reduction, not one per row
            short[i : i + _ROWS] = True
        else:
            ok = ok[:, 0] & ok[:, 1] & ok[:, 2] & ok[:, 3] & ok[:, 4] & ok[:, 5]
            short[i : i + _ROWS] = ok
            n = n[ok]
        if n.size:
            bits |= int(np.bitwise_or.reduce(n, axis=None))
            lo, hi = min(lo, int(n.min())), max(hi, int(n.max()))
    zeros = (bits & -bits).bit_length() - 1 if bits else FIXED_POINT_BITS  # trailing zero bits common to all
    return short, max(1, FIXED_POINT_BITS - zeros), lo, hi


def fixed_point_rows(ints: np.ndarray, vals: np.ndarray, index: np.ndarray | None, d: int, lo: int,
                     hi: int) -> np.ndarray:
    """Text lines of a non-negative integer and six values in exact fixed point with ``d`` decimals.

    Parameters
    ----------
    ints : (K,) int64
        The integer that starts each line (right-aligned).
    vals : (K, 6) or (R, 6) float64
        Multiples of 2^-d (``d``, ``lo``, ``hi`` as :func:`scan_fixed_point` gives them for ``vals``).
    index : (K,) int64 or None
        Line i holds ``vals[index[i]]`` (``vals`` then the R different rows), or ``vals[i]`` when None.

    Returns
    -------
    (K, W) uint8
        The lines, each ending in a newline; every value reads back exactly.
    """
    k = ints.shape[0]
    shift = FIXED_POINT_BITS - d
    base = lo >> shift
    r = (hi >> shift) - base + 1
    one = _fixed_point(np.arange(base, base + r, dtype=np.int64), d)
    one = np.concatenate([np.full((r, 1), 32, dtype=np.uint8), one], axis=1)  # each field after a space
    wf = one.shape[1]
    g = 6 if r**6 <= 1 << 17 else 1  # values per gather
    combo = one
    for _ in range(g - 1):  # row c0 r^5 + c1 r^4 + ... + c5 holds the fields of the codes c0 .. c5
        combo = np.concatenate([np.repeat(combo, r, axis=0), np.tile(one, (combo.shape[0], 1))], axis=1)
    body = 6 * wf + 1
    pad = -body % 8
    groups = _int_groups(ints)
    wi = 4 * groups.shape[1]
    wi += -wi % 8
    out = np.empty((k, wi + pad + body), dtype=np.uint8)
    out32 = out.view(np.uint32)
    out32[:, : wi // 4 - groups.shape[1]] = 0x20202020
    out32[:, wi // 4 - groups.shape[1] : wi // 4] = groups
    if g == 6:
        table = np.full((combo.shape[0], pad + body), 32, dtype=np.uint8)
        table[:, pad : pad + 6 * wf] = combo
        table[:, -1] = 10
        table64 = table.view(np.uint64)
        out64 = out.view(np.uint64)
    else:
        out[:, wi : wi + pad] = 32
        out[:, -1] = 10
    # The code of a line, sum of (v_c 2^d - base) r^(5-c), as one matrix-vector product: every term and
    # partial sum is an integer below 2^53, so it is exact in any order of summation.
    weights = (float(r) ** np.arange(5, -1, -1)) * 2.0**d
    offset = base * float(r) ** np.arange(5, -1, -1)

    def codes(v):
        with np.errstate(invalid="ignore"):
            return (v @ weights - offset.sum()).astype(np.int64)

    def units(v):
        with np.errstate(invalid="ignore"):
            return (v * 2.0**d).astype(np.int64) - base

    if index is not None:  # each different row once, then a gather per line
        of_row = codes(vals) if g == 6 else units(vals)
    for i in range(0, k, _ROWS):
        if g == 6:
            code = codes(vals[i : i + _ROWS]) if index is None else np.take(of_row, index[i : i + _ROWS])
            out64[i : i + _ROWS, wi // 8 :] = np.take(table64, code, axis=0, mode="clip")  # clip: long rows
        else:
            n = units(vals[i : i + _ROWS]) if index is None else np.take(of_row, index[i : i + _ROWS], axis=0)
            rows = out[i : i + _ROWS]
            for c in range(6):
                at = wi + pad + c * wf
                rows[:, at : at + wf] = np.take(one, n[:, c], axis=0, mode="clip")
    return out


def float_rows(ints: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Text lines (K, W) uint8 of a non-negative integer (K,) and the values (K, C) at 17 significant digits
    (:func:`float_table`), each line ending in a newline."""
    digits = _int_column(ints)
    body = np.frombuffer(float_table(values), dtype=np.uint8).reshape(values.shape[0], -1)
    w = digits.shape[1]
    out = np.empty((values.shape[0], w + 1 + body.shape[1]), dtype=np.uint8)
    out[:, :w] = digits
    out[:, w] = 32
    out[:, w + 1 :] = body
    return out


# ------------------------------------------------------------------------ non-negative integer columns


def text_column(text: bytes, k: int) -> np.ndarray:
    """(k, len(text)) uint8: the same text on every row (a constant column for :func:`join_columns`)."""
    return np.broadcast_to(np.frombuffer(text, dtype=np.uint8), (k, len(text)))


def format_uints(values: np.ndarray) -> np.ndarray:
    """Non-negative integers as right-aligned ASCII columns, (K, width) uint8 (a transposed view).

    Arithmetic on whole columns of digits (one divide by 10 per digit), the quicker for the millions of
    indices of an SU2 or OpenFOAM file (docs/design/formats.md, "Performance notes").
    """
    v = np.asarray(values).ravel()
    k = v.size
    if k and int(v.min()) < 0:
        raise ValueError("format_uints takes non-negative integers")
    top = int(v.max()) if k else 0
    width = len(str(top))
    x = v.astype(np.uint32 if top < 2**32 else np.uint64)
    out = np.empty((width, k), dtype=np.uint8)  # column-major: each digit column is contiguous
    q = np.empty_like(x)
    for c in range(width - 1, -1, -1):
        np.floor_divide(x, 10, out=q)
        d = x - q * 10
        d += 48
        out[c] = d
        x, q = q, x
    orig = v.astype(np.uint64, copy=False)
    for c in range(width - 1):  # leading zeros become spaces (the last column always shows a digit)
        blank = orig < 10 ** (width - 1 - c)
        if not blank.any():
            break
        out[c][blank] = 32
    return out.T


def uint_table(a: np.ndarray) -> bytes:
    """A (K, C) non-negative int array as K text lines of right-aligned columns (as :func:`int_table`)."""
    a = np.asarray(a)
    if a.ndim == 1:
        a = a[:, None]
    return join_columns([format_uints(a[:, i]) for i in range(a.shape[1])]) if len(a) else b""


# ------------------------------------------------------------------------------------------ reading text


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
    if body.shape[1] and body[0, -1] == 13:  # CRLF
        body = body[:, :-1]
    cols = np.ascontiguousarray(body.T)  # (width, n): each column of the text contiguous
    digit = cols - np.uint8(48)  # wraps below '0': a digit is <= 9
    is_digit = digit <= 9
    space = cols == 32
    if not (is_digit | space).all():
        return None
    sep = space.all(axis=1)
    at = np.flatnonzero(~sep)
    if at.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(at) > 1)
    first_col = np.concatenate([[at[0]], at[breaks + 1]])
    last_col = np.concatenate([at[breaks], [at[-1]]])
    if (last_col - first_col >= 18).any():
        return None
    # right-aligned: a token's last column is a digit on every line, and inside a token no space follows a digit
    if not is_digit[last_col].all():
        return None
    for s_, e_ in zip(first_col, last_col):
        if e_ > s_ and (is_digit[s_:e_] & space[s_ + 1 : e_ + 1]).any():
            return None
    digit[space] = 0
    out = np.empty((n, first_col.size), dtype=np.int64)
    for t, (s_, e_) in enumerate(zip(first_col, last_col)):
        v = digit[s_].astype(np.int64)
        for c in range(s_ + 1, e_ + 1):
            v *= 10
            v += digit[c]
        out[:, t] = v
    return out, end
