"""A PNG encoder for opaque figures: RGB, rows unfiltered, zlib level 1 (docs/design/study.md)."""

from __future__ import annotations

import struct
import zlib

import numpy as np

__all__ = ["encode_png"]


def encode_png(rgb: np.ndarray, dpi: int) -> bytes:
    """PNG bytes of an (h, w, 3) uint8 image (any strides) at ``dpi``: RGB, rows unfiltered, zlib level 1.

    The pixels are those of matplotlib's own PNG; the figures are opaque, so no alpha channel is written.

    Examples
    --------
    >>> encode_png(np.zeros((2, 3, 3), dtype=np.uint8), 150)[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
    """
    h, w, _ = rgb.shape
    raw = np.empty((h, 3 * w + 1), dtype=np.uint8)
    raw[:, 0] = 0  # filter type "None" on every row
    out = raw[:, 1:].reshape(h, w, 3)
    for c in range(3):  # a channel at a time: five times faster than one copy of a strided (h, w, 3) view
        out[..., c] = rgb[..., c]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    per_metre = round(dpi / 0.0254)
    return b"".join([b"\x89PNG\r\n\x1a\n", chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)),
                     chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
                     chunk(b"IDAT", zlib.compress(raw, 1)), chunk(b"IEND", b"")])
