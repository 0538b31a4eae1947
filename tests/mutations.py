"""Mutated files for the readers' property tests: a valid file with one to three random edits of its tokens,
lines or bytes (shared by the .gri test and the other formats' tests).

Every choice is drawn from booleans only (:func:`index`). Hypothesis draws integers, floats, bytes and strings now
and then from the constants it finds in the source of the modules imported so far (its "local constants"), so a
strategy of ``st.integers``/``st.sampled_from`` gives other examples when another set of modules was imported (the
whole suite against one file) or when the code changed (a bug planted): ``derandomize=True`` then does not make a
test deterministic. Booleans are never drawn from constants.
"""

import re

from hypothesis import strategies as st

EDITS = ["token", "token", "token", "drop token", "copy token", "drop line", "copy line", "swap lines",
         "blank line", "join lines", "byte", "insert byte", "drop byte", "truncate", "8 bytes"]


def index(draw, n: int) -> int:
    """An index in 0..n-1 from booleans (it shrinks to 0)."""
    v = 0
    for _ in range(max(n - 1, 0).bit_length()):
        v = 2 * v + draw(st.booleans())
    return v % n if n else 0


def pick(draw, items):
    """One of ``items`` (a sequence), from booleans."""
    return items[index(draw, len(items))]


def integer(draw, low: int, high: int) -> int:
    """An integer in low..high, from booleans."""
    return low + index(draw, high - low + 1)


@st.composite
def mutated(draw, bases: list[bytes], junk: list[bytes], edits: list[str] = EDITS) -> bytes:
    """One of ``bases`` with 1 to 3 of ``edits``: a token replaced by one of ``junk``, dropped or doubled; a
    line dropped, doubled, swapped, blanked or joined to the next; a byte changed, inserted or dropped; the
    file cut short; 8 bytes overwritten."""
    data = pick(draw, bases)
    for _ in range(integer(draw, 1, 3)):
        how = pick(draw, edits)
        if how.endswith("token"):
            tokens = [(m.start(), m.end()) for m in re.finditer(rb"\S+", data)] or [(0, 0)]
            a, b = pick(draw, tokens)
            new = {"token": pick(draw, junk) if how == "token" else b"", "drop token": b"",
                   "copy token": data[a:b] + b" " + data[a:b]}
            data = data[:a] + new[how] + data[b:]
        elif how.endswith(("line", "lines")):
            lines = data.split(b"\n")
            i, j = index(draw, len(lines)), index(draw, len(lines))
            if how == "drop line":
                del lines[i]
            elif how == "copy line":
                lines.insert(i, lines[i])
            elif how == "swap lines":
                lines[i], lines[j] = lines[j], lines[i]
            elif how == "blank line":
                lines.insert(i, b"  ")
            elif i + 1 < len(lines):
                lines[i : i + 2] = [lines[i] + b" " + lines[i + 1]]
            data = b"\n".join(lines)
        else:
            p = index(draw, max(len(data), 1))
            if how == "truncate":
                data = data[:p]
            elif how == "8 bytes":
                data = data[:p] + bytes(index(draw, 256) for _ in range(8)) + data[p + 8 :]
            else:
                v = bytes([index(draw, 256)])
                data = {"byte": data[:p] + v + data[p + 1 :], "insert byte": data[:p] + v + data[p:],
                        "drop byte": data[:p] + data[p + 1 :]}[how]
    return data
