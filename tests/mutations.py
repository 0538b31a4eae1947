"""Mutated files for the readers' property tests: a valid file with one to three random edits of its tokens,
lines or bytes (shared by the .gri test and the other formats' tests)."""

import re

from hypothesis import strategies as st

EDITS = ["token", "token", "token", "drop token", "copy token", "drop line", "copy line", "swap lines",
         "blank line", "join lines", "byte", "insert byte", "drop byte", "truncate", "8 bytes"]


@st.composite
def mutated(draw, bases: list[bytes], junk: list[bytes], edits: list[str] = EDITS) -> bytes:
    """One of ``bases`` with 1 to 3 of ``edits``: a token replaced by one of ``junk``, dropped or doubled; a
    line dropped, doubled, swapped, blanked or joined to the next; a byte changed, inserted or dropped; the
    file cut short; 8 bytes overwritten."""
    data = draw(st.sampled_from(bases))
    for _ in range(draw(st.integers(1, 3))):
        how = draw(st.sampled_from(edits))
        if how.endswith("token"):
            tokens = [(m.start(), m.end()) for m in re.finditer(rb"\S+", data)] or [(0, 0)]
            a, b = draw(st.sampled_from(tokens))
            new = {"token": draw(st.sampled_from(junk)), "drop token": b"", "copy token": data[a:b] + b" " + data[a:b]}
            data = data[:a] + new[how] + data[b:]
        elif how.endswith(("line", "lines")):
            lines = data.split(b"\n")
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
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
            p = draw(st.integers(0, max(len(data) - 1, 0)))
            if how == "truncate":
                data = data[:p]
            elif how == "8 bytes":
                data = data[:p] + draw(st.binary(min_size=8, max_size=8)) + data[p + 8 :]
            else:
                v = bytes([draw(st.integers(0, 255))])
                data = {"byte": data[:p] + v + data[p + 1 :], "insert byte": data[:p] + v + data[p:],
                        "drop byte": data[:p] + data[p + 1 :]}[how]
    return data
