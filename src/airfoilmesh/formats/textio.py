"""Fast, exact text tables (floats at 17 significant digits, integers, exact fixed point) and atomic writes.

The digits are computed with numpy over whole arrays; every number written reads back to the identical value
(docs/design/formats.md, "Exact text").
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

__all__ = ["atomic_write", "atomic_write_parts", "check_output_path", "check_output_folder", "format_floats",
           "format_ints", "format_uints", "float_table", "int_table", "uint_table", "join_columns", "text_column",
           "FIXED_POINT_BITS", "scan_fixed_point", "fixed_point_rows", "float_rows", "BLOCK_ROWS",
           "POW10"]

_DIGITS = 17
_LONG_OK = np.finfo(np.longdouble).nmant >= 63  # 80-bit x87 or binary128: enough guard digits
# x87 extended precision in 16 bytes: the 64-bit significand first (little-endian)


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
POW10 = np.power(np.longdouble(10), np.arange(-340, 341).astype(np.longdouble))
"""10^k in extended precision at index k + 340, for k = -340 .. 340."""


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
    mant = np.rint(a.astype(np.longdouble) * POW10[_DIGITS - 1 - e10 + 340]).astype(np.int64)
    # log10 can be off by one next to a power of ten; fix the exponent so the mantissa has 17 digits.
    if ((mant >= 10**_DIGITS) | (mant < 10 ** (_DIGITS - 1))).any():
        off = (mant >= 10**_DIGITS).astype(np.int64) - (mant < 10 ** (_DIGITS - 1))
        fix = np.flatnonzero(off)
        e10[fix] += off[fix]
        m = np.rint(a[fix].astype(np.longdouble) * POW10[_DIGITS - 1 - e10[fix] + 340]).astype(np.int64)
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
    for i in range(0, v.size, BLOCK_ROWS):
        _write_floats(v[i : i + BLOCK_ROWS], out[i : i + BLOCK_ROWS])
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
    for r in range(0, k, BLOCK_ROWS):  # block by block: the digits' temporaries stay in the cache
        rows = buf[r : r + BLOCK_ROWS]
        for i in range(c):
            _write_floats(np.ascontiguousarray(a[r : r + BLOCK_ROWS, i]), rows[:, 25 * i : 25 * i + 24])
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
    for i in range(0, k, BLOCK_ROWS):
        rows = out[i : i + BLOCK_ROWS]
        at = 0
        for j, w in enumerate(widths):
            g = -(-w // 4)
            chars = _int_groups(a[i : i + BLOCK_ROWS, j], g).view(np.uint8).reshape(rows.shape[0], 4 * g)
            rows[:, at : at + w] = chars[:, 4 * g - w :]
            rows[:, at + w] = 32
            at += w + 1
        rows[:, -1] = 10
    return out


# ------------------------------------------------------------------------ exact fixed-point rows
FIXED_POINT_BITS = 10
"""Values that are multiples of 2^-FIXED_POINT_BITS below 2^20 in magnitude are written in fixed point."""
_FIXED_LIMIT = 2**30  # 2^20 in units of 2^-10
BLOCK_ROWS = 1 << 14
"""Rows per block of the passes over a table (their temporaries stay in the cache)."""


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
    for i in range(0, k, BLOCK_ROWS):
        n, ok = _units(ref[i : i + BLOCK_ROWS])
        if ok.all():  # the usual block: one reduction, not one per row
            short[i : i + BLOCK_ROWS] = True
        else:
            ok = ok[:, 0] & ok[:, 1] & ok[:, 2] & ok[:, 3] & ok[:, 4] & ok[:, 5]
            short[i : i + BLOCK_ROWS] = ok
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
    for i in range(0, k, BLOCK_ROWS):
        if g == 6:
            code = codes(vals[i : i + BLOCK_ROWS]) if index is None else np.take(of_row, index[i : i + BLOCK_ROWS])
            out64[i : i + BLOCK_ROWS, wi // 8 :] = np.take(table64, code, axis=0, mode="clip")  # clip: long rows
        else:
            n = units(vals[i : i + BLOCK_ROWS]) if index is None else np.take(of_row, index[i : i + BLOCK_ROWS], axis=0)
            rows = out[i : i + BLOCK_ROWS]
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
