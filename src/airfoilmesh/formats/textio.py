"""Fast, exact text tables (floats at 17 significant digits, integers, exact fixed point) and atomic writes.

The digits are computed with numpy over whole arrays; every number written reads back to the identical value
(docs/design/formats.md, "Exact text").
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = ["atomic_write", "atomic_write_parts", "check_output_path", "check_output_folder", "format_floats",
           "format_ints", "format_uints", "float_table", "int_table", "uint_table", "join_columns", "text_column",
           "FIXED_POINT_BITS", "scan_fixed_point", "fixed_point_rows", "float_rows", "scan_lines", "LineScan",
           "parse_numbers", "fixed_width_ints", "fixed_format_floats"]

_DIGITS = 17
_LONG_OK = np.finfo(np.longdouble).nmant >= 63  # 80-bit x87 or binary128: enough guard digits
# x87 extended precision in 16 bytes: the 64-bit significand first (little-endian)
_X87 = np.finfo(np.longdouble).nmant == 63 and np.dtype(np.longdouble).itemsize == 16 and sys.byteorder == "little"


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
    if ((mant >= 10**_DIGITS) | (mant < 10 ** (_DIGITS - 1))).any():
        off = (mant >= 10**_DIGITS).astype(np.int64) - (mant < 10 ** (_DIGITS - 1))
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
    lead, rest = np.divmod(mant, 10 ** (_DIGITS - 1))
    high, low = np.divmod(rest, 10**8)  # the 16 digits after the point: two halves of 8, four groups of 4
    groups = np.empty((v.size, 4), dtype=np.uint32)
    for col, half in ((0, high.astype(np.uint32)), (2, low.astype(np.uint32))):
        q, r = np.divmod(half, 10**4)
        groups[:, col] = np.take(_DIGITS4, q + 10**4)  # the zero-padded half of the table
        groups[:, col + 1] = np.take(_DIGITS4, r + 10**4)
    out[:, 0] = np.where(np.signbit(v), 45, 32)
    out[:, 1] = lead + 48
    out[:, 2] = 46
    out[:, 3:19] = groups.view(np.uint8)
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
    for i in range(0, v.size, _ROWS):
        _write_floats(v[i : i + _ROWS], out[i : i + _ROWS])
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
    for r in range(0, k, _ROWS):  # block by block: the digits' temporaries stay in the cache
        rows = buf[r : r + _ROWS]
        for i in range(c):
            _write_floats(np.ascontiguousarray(a[r : r + _ROWS, i]), rows[:, 25 * i : 25 * i + 24])
            rows[:, 25 * i + 24] = 32
        rows[:, -1] = 10
    return buf.tobytes()


def int_table(a: np.ndarray) -> bytes:
    """A (K, C) int array as K text lines, columns right-aligned."""
    a = np.asarray(a, dtype=np.int64)
    if a.ndim == 1:
        a = a[:, None]
    if a.shape[0] == 0:
        return b""
    if a.min() >= 0:
        return _uint_lines(a).tobytes()
    return join_columns([format_ints(a[:, i]) for i in range(a.shape[1])])


def _uint_lines(a: np.ndarray) -> np.ndarray:
    """(K, W) uint8 text lines of the non-negative (K, C) int64 ``a``, each column right-aligned to its widest
    value (as :func:`format_ints` aligns it), one space between columns, block by block, four digits at a time."""
    k = a.shape[0]
    widths = [len(str(int(a[:, j].max()))) for j in range(a.shape[1])]
    out = np.empty((k, sum(widths) + len(widths)), dtype=np.uint8)
    for i in range(0, k, _ROWS):
        rows = out[i : i + _ROWS]
        at = 0
        for j, w in enumerate(widths):
            g = -(-w // 4)
            chars = _int_groups(a[i : i + _ROWS, j], g).view(np.uint8).reshape(rows.shape[0], 4 * g)
            rows[:, at : at + w] = chars[:, 4 * g - w :]
            rows[:, at + w] = 32
            at += w + 1
        rows[:, -1] = 10
    return out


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


def _int_groups(v: np.ndarray, groups: int | None = None) -> np.ndarray:
    """Non-negative integers (K,) as right-aligned ASCII in four-byte groups: (K, G) uint32 (G groups: ``groups``,
    by default enough for the largest), four digits at a time from a table: zero-padded below a non-zero group,
    else blank-padded."""
    if groups is None:
        groups = -(-len(str(int(v.max()))) // 4) if v.size else 1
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

    def starts(self) -> np.ndarray:
        """(L,) int64: where each line starts (after the previous line's newline; with blank lines dropped, the
        blank lines before a line are part of it)."""
        starts = np.empty_like(self.ends)
        if starts.size:
            starts[0] = self.start
            starts[1:] = self.ends[:-1] + 1
        return starts


def scan_lines(data: bytes | memoryview, start: int = 0, end: int | None = None, *, drop_blank: bool = False,
               on_control: Callable[[np.ndarray, int], None] | None = None) -> LineScan:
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

    Examples
    --------
    >>> scan = scan_lines(b"3 4\\n\\n 5 6 7\\nend")
    >>> scan.counts.tolist(), scan.ends.tolist(), scan.starts().tolist()
    ([2, 0, 3, 1], [3, 4, 11, 15], [0, 4, 5, 12])
    >>> scan_lines(b"3 4\\n\\n 5 6 7\\nend", drop_blank=True).numbers.tolist()
    [1, 3, 4]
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
        keep(ev[at] + i, c)
        n_lines += at.size
        word[0] = word[m]
    if end > start and buf[end - 1] != 10:  # the last line, without a newline
        keep(np.array([end], dtype=np.int64), np.array([pending], dtype=count_type))
    if not ends:
        return LineScan(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=count_type), None, n_lines + 1, start)
    return LineScan(np.concatenate(ends), np.concatenate(counts), None if dense else np.concatenate(numbers),
                    n_lines + 1, start)


def parse_numbers(text: bytes | memoryview, dtype, count: int) -> np.ndarray | None:
    """The ``count`` numbers of ``text`` in one numpy call, or None if the text holds anything else."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            a = np.fromstring(bytes(text) if isinstance(text, memoryview) else text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None
    return a if a.size == count else None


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
    for i in range(0, n, _ROWS):
        part = body[i : i + _ROWS]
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
    for i in range(0, n, _ROWS):
        cols = np.ascontiguousarray(body[i : i + _ROWS].T)  # (width, rows)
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
    for i in range(0, n, _ROWS):
        rows = np.frombuffer(data, dtype=np.uint8, count=min(_ROWS, n - i) * width, offset=start + i * width)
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
        x[up] *= _POW10[k[up] + 340]
    down = np.flatnonzero(~up)
    x[down] /= _POW10[340 - k[down]]  # each exact but for one rounding to 64 bits
    v = x.astype(np.float64)
    # Halfway between two doubles after that rounding (the 11 bits of the 64-bit significand below a double's 53
    # are 10000000000), rounding again may be wrong: float() the text instead.
    tie = (x.view(np.uint64)[::2] & 0x7FF) == 0x400
    for j in np.flatnonzero(tie | far):
        v[j] = abs(float(f[j].tobytes()))
    v[f[:, 0] == 45] *= -1
    return v
