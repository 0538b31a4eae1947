"""The sort that finds edges: every half-edge's node pair as an int64 key, sorted with the half-edge's index.

Only :mod:`airfoilmesh.topology` uses it; the packing of the keys, the fallback for meshes too large for one
packed sort and the measurements behind them are in docs/design/topology.md.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

__all__ = ["sorted_half_edges", "Pairs"]

# The fallback's parts of the node range (docs/design/topology.md, "Meshes too large for one packed sort").
_PARTS = 256

Pairs = Callable[[], Iterator[tuple[int, np.ndarray, np.ndarray]]]
"""A pass over the half-edges: each call yields ``(start, lo, hi)`` blocks in order, ``lo <= hi`` the node pair of
half-edges ``start, start + 1, ...`` as int64 scratch arrays (the sort overwrites them)."""


def _bits(n: int) -> int:
    """Bits needed to hold the integers 0..n."""
    return max(int(n).bit_length(), 1)


def sorted_half_edges(pairs: Pairs, n: int, n_nodes: int,
                      spread: Callable[[], int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The keys ``lo * N + hi`` of ``n`` half-edges, sorted, and the half-edge at each place (ties by index).

    One sort of an int64 packing the key with the index when they fit 63 bits together: the key itself, or
    ``lo`` with ``hi - lo`` where the node numbers are local; otherwise a sort per part of the node range.
    ``spread()`` gives the largest ``hi - lo`` (by default a pass over the pairs finds it); N^2 < 2^63.

    Returns
    -------
    keys : (n,) int64
    order : (n,) int64
    """
    base = max(int(n_nodes), 1)
    idx_bits = _bits(n - 1)
    if _bits(base * base - 1) + idx_bits <= 63:
        return _sort_packed(pairs, n, base, idx_bits, None)
    if spread is not None:
        delta = spread()
    else:
        delta = max((int((hi - lo).max(initial=0)) for _, lo, hi in pairs()), default=0)
    if _bits(base - 1) + _bits(delta) + idx_bits <= 63:
        return _sort_packed(pairs, n, base, idx_bits, _bits(delta))
    return _sort_by_parts(pairs, n, base)


def _sort_packed(pairs: Pairs, n: int, base: int, idx_bits: int, delta_bits: int | None):
    """One sort of ``key << idx_bits | h``: the key ``lo * N + hi``, or ``lo << delta_bits | hi - lo``."""
    packed = np.empty(n, dtype=np.int64)
    index = None
    for start, lo, hi in pairs():
        if index is None or index.size < lo.size:
            index = np.arange(lo.size, dtype=np.int64)  # the index within a block, made once
        out = packed[start : start + lo.size]
        if delta_bits is None:
            lo *= base
            lo += hi
        else:
            hi -= lo
            lo <<= delta_bits
            lo |= hi
        np.left_shift(lo, idx_bits, out=out)
        out += index[: lo.size]
        out += start
    packed.sort()
    order = packed & ((1 << idx_bits) - 1)
    packed >>= idx_bits
    if delta_bits is not None:  # lo * N + hi = lo * (N + 1) + (hi - lo)
        d = packed & ((1 << delta_bits) - 1)
        packed >>= delta_bits
        packed *= base + 1
        packed += d
    return packed, order


def _sort_by_parts(pairs: Pairs, n: int, base: int):
    """Sort the half-edges by part of the node range of ``lo``, then each part by one packed sort of its key
    (relative to the part) with its place in the part: a stable partition keeps the half-edges of a part in
    index order, so that place breaks ties as the index does."""
    shift = max(_bits(base - 1) - _bits(_PARTS - 1), 0)
    keys = np.empty(n, dtype=np.int64)
    part = np.empty(n, dtype=np.uint8)  # (base - 1) >> shift < _PARTS = 256
    for start, lo, hi in pairs():
        np.right_shift(lo, shift, out=part[start : start + lo.size], casting="unsafe")
        lo *= base
        lo += hi
        keys[start : start + lo.size] = lo
    counts = np.bincount(part)
    order = np.argsort(part, kind="stable")
    del part
    sorted_keys = np.take(keys, order)
    del keys
    ends = np.cumsum(counts)
    for p in np.flatnonzero(counts).tolist():
        a, b = int(ends[p] - counts[p]), int(ends[p])
        offset = (p << shift) * base  # a Python int: the part's smallest possible key
        place_bits = _bits(b - a - 1)
        if _bits(((1 << shift) * base) - 1) + place_bits > 63:  # a part too large to pack: never met in practice
            sub = np.lexsort((np.arange(b - a), sorted_keys[a:b]))
            sorted_keys[a:b] = sorted_keys[a:b][sub]
            order[a:b] = order[a:b][sub]
            continue
        packed = sorted_keys[a:b]
        packed -= offset
        packed <<= place_bits
        packed |= np.arange(b - a, dtype=np.int64)
        packed.sort()
        place = packed & ((1 << place_bits) - 1)
        packed >>= place_bits
        packed += offset
        order[a:b] = np.take(order[a:b], place)
    return sorted_keys, order
