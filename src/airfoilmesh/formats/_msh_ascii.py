"""Reading the ASCII sections of Gmsh ``.msh`` files, 4.1 and 2.2: each checked line by line, parsed at once."""

from __future__ import annotations

import re

import numpy as np

from ..errors import quote
from ._gmsh import MAX_TAG, OTHER_TYPES, Raw, Source, dim_of, nodes_per_element, unsupported
from .common import FormatError
from .textscan import MAX_TOKEN, long_token, parse_numbers, scan_lines

__all__ = ["physical_names", "entities_ascii", "nodes41_ascii", "elements41_ascii", "periodic41_ascii", "nodes22",
           "elements22", "periodic22"]


def _bounded_tokens(src: Source, scan) -> None:
    """Refuse a token longer than MAX_TOKEN before any is converted (``scan`` made with ``max_token``)."""
    if scan.long_token >= 0:
        src.fail(scan.long_token, long_token(src.data, scan.long_token, "numbers and names"))


def physical_names(src: Source, start: int, end: int, raw: Raw) -> None:
    _bounded_tokens(src, scan_lines(src.data, start, end, max_token=MAX_TOKEN))
    text = src.data[start:end].decode("utf-8", "replace").splitlines()
    body = [(i, ln) for i, ln in enumerate(text) if ln.strip()]
    line0 = src.line_of(start)
    if not body:
        return
    try:
        count = int(body[0][1])
    except ValueError:
        raise FormatError(src.path, line0 + body[0][0], f"found {body[0][1].strip()[:40]!r}; expected the number of "
                                                        "physical names") from None
    if count != len(body) - 1:
        raise FormatError(src.path, line0 + body[0][0], f"$PhysicalNames announces {count} names but holds "
                                                        f"{len(body) - 1}; expected as many as announced")
    for i, ln in body[1:]:
        m = re.match(r'\s*(\d+)\s+(-?\d+)\s+"(.*)"\s*$', ln)
        if m is None:
            raise FormatError(src.path, line0 + i, f"found {ln.strip()[:60]!r}; expected 'dim tag \"name\"'")
        raw.names[(int(m.group(1)), int(m.group(2)))] = m.group(3)


# ------------------------------------------------------------------------------------------ 4.1 ASCII
class _TextBlock:
    """The lines of an ASCII section: their offsets and token counts, and all its numbers parsed at once."""

    def __init__(self, src: Source, start: int, end: int, dtype, what: str):
        self.src = src
        scan = scan_lines(src.data, start, end, max_token=MAX_TOKEN)
        _bounded_tokens(src, scan)
        starts, counts = scan.starts(), scan.counts
        keep = counts > 0
        self.starts, self.counts = starts[keep], counts[keep]
        self.first = np.zeros(self.counts.size + 1, dtype=np.int64)
        np.cumsum(self.counts, out=self.first[1:])
        self.values = parse_numbers(src.data[start:end], dtype, int(self.first[-1]))
        if self.values is None:
            self._bad_number(dtype, what)
        self.n = self.counts.size

    def _bad_number(self, dtype, what: str):
        data = self.src.data
        for k in range(self.starts.size):  # only on failure: find the line
            s = int(self.starts[k])
            e = data.find(b"\n", s)
            line = data[s : e if e >= 0 else len(data)]
            if parse_numbers(line, dtype, int(self.counts[k])) is None:
                self.src.fail(s, f"found {line.strip()[:60].decode('utf-8', 'replace')!r} in ${what}; expected "
                                 f"{'numbers' if dtype == np.float64 else 'whole numbers'}")
        self.src.fail(int(self.starts[0]) if self.starts.size else None, f"${what} holds something that is not a "
                                                                          "number; expected numbers")

    def need(self, k: int, what: str):
        if k >= self.n:
            self.src.fail(int(self.starts[-1]) if self.n else None, f"${what} ends early; expected {what.lower()} "
                                                                     "as announced by its headers")

    def line(self, k: int, tokens: int, what: str) -> np.ndarray:
        self.need(k, what)
        if self.counts[k] != tokens:
            self.src.fail(int(self.starts[k]), f"line has {self.counts[k]} values; expected {tokens} ({what})")
        return self.values[self.first[k] : self.first[k + 1]]

    def lines(self, k: int, n: int, tokens: int, what: str) -> np.ndarray:
        """(n, tokens) values of lines k .. k+n-1, each checked to hold ``tokens`` values."""
        if n == 0:
            return self.values[:0].reshape(0, tokens)
        self.need(k + n - 1, what)
        bad = np.flatnonzero(self.counts[k : k + n] != tokens)
        if bad.size:
            i = k + int(bad[0])
            self.src.fail(int(self.starts[i]), f"line has {self.counts[i]} values; expected {tokens} ({what})")
        return self.values[self.first[k] : self.first[k + n]].reshape(n, tokens)

    def done(self, k: int, what: str):
        if k != self.n:
            self.src.fail(int(self.starts[k]), f"${what} has more lines than its headers announce; expected "
                                               f"{k} lines")


def _int(v, src: Source, offset: int, what: str, low: int = 0) -> int:
    if not np.isfinite(v) or v != int(v) or not low <= v <= MAX_TAG:
        src.fail(offset, f"found {float(v)!r} for {what}; expected a whole number >= {low}")
    return int(v)


def entities_ascii(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.float64, "Entities")
    head = b.line(0, 4, "numPoints numCurves numSurfaces numVolumes")
    counts = [_int(v, src, int(b.starts[0]), "an entity count") for v in head]
    k = 1
    for dim, count in enumerate(counts):
        for _ in range(count):
            b.need(k, "Entities")
            v = b.values[b.first[k] : b.first[k + 1]]
            s = int(b.starts[k])
            fixed = 5 if dim == 0 else 8  # tag, box (or a point), number of physical tags
            if v.size < fixed:
                src.fail(s, f"entity line has {v.size} values; expected at least {fixed}")
            n_phys = _int(v[fixed - 1], src, s, "numPhysicalTags")
            want = fixed + n_phys + (0 if dim == 0 else 1)
            if dim and v.size >= want:
                want += _int(v[fixed + n_phys], src, s, "numBounding")
            if v.size != want:
                src.fail(s, f"entity line has {v.size} values; expected {want}")
            tag = _int(abs(v[0]), src, s, "an entity tag")
            raw.entity_physicals[(dim, tag)] = [_int(abs(x), src, s, "a physical tag") * (1 if x >= 0 else -1)
                                                for x in v[fixed : fixed + n_phys]]
            k += 1
    b.done(k, "Entities")


def nodes41_ascii(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.float64, "Nodes")
    head = b.line(0, 4, "numEntityBlocks numNodes minNodeTag maxNodeTag")
    n_blocks, n_nodes = (_int(v, src, int(b.starts[0]), "a count") for v in head[:2])
    k, total = 1, 0
    for _ in range(n_blocks):
        dim, _tag, parametric, n = (_int(v, src, int(b.starts[min(k, b.n - 1)]), "a block header value")
                                    for v in b.line(k, 4, "entityDim entityTag parametric numNodesInBlock"))
        k += 1
        tags = b.lines(k, n, 1, "nodeTag").ravel()
        k += n
        width = 3 + (dim if parametric and dim else 0)
        xyz = b.lines(k, n, width, "x y z" + (" u" * (width - 3)))
        k += n
        raw.nodes_tags.append(tags.astype(np.int64))
        raw.nodes_xyz.append(xyz[:, :3])
        total += n
    b.done(k, "Nodes")
    if total != n_nodes:
        src.fail(int(b.starts[0]), f"$Nodes announces {n_nodes} nodes but its blocks hold {total}")


def elements41_ascii(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.int64, "Elements")
    head = b.line(0, 4, "numEntityBlocks numElements minElementTag maxElementTag")
    n_blocks, n_elems = int(head[0]), int(head[1])
    k, total = 1, 0
    for _ in range(n_blocks):
        hk = k
        dim, tag, etype, n = (int(v) for v in b.line(k, 4, "entityDim entityTag elementType numElementsInBlock"))
        k += 1
        nn = nodes_per_element(etype)
        if nn is None or etype in OTHER_TYPES:
            raise unsupported(src.path, src.line_of(int(b.starts[hk])), etype, n)
        rows = b.lines(k, n, 1 + nn, f"elementTag and {nn} node tags of type {etype}")
        raw.blocks.append((dim, tag, etype, rows[:, 1:], int(b.starts[hk])))
        k += n
        total += n
    b.done(k, "Elements")
    if total != n_elems:
        src.fail(int(b.starts[0]), f"$Elements announces {n_elems} elements but its blocks hold {total}")


def periodic41_ascii(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.float64, "Periodic")
    n_links = _int(b.line(0, 1, "numPeriodicLinks")[0], src, int(b.starts[0]), "numPeriodicLinks")
    k = 1
    for _ in range(n_links):
        b.line(k, 3, "entityDim entityTag entityTagMaster")
        k += 1
        b.need(k, "Periodic")
        v = b.values[b.first[k] : b.first[k + 1]]
        n_aff = _int(v[0], src, int(b.starts[k]), "numAffine")
        v = b.line(k, 1 + n_aff, "numAffine and its values")
        affine = v[1:].tolist() if n_aff == 16 else None
        k += 1
        n = _int(b.line(k, 1, "numCorrespondingNodes")[0], src, int(b.starts[k]), "numCorrespondingNodes")
        k += 1
        raw.links.append((affine, b.lines(k, n, 2, "nodeTag nodeTagMaster").astype(np.int64)))
        k += n
    b.done(k, "Periodic")


# ------------------------------------------------------------------------------------------------- 2.2
def nodes22(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.float64, "Nodes")
    n = _int(b.line(0, 1, "number-of-nodes")[0], src, int(b.starts[0]), "number-of-nodes")
    rows = b.lines(1, n, 4, "node-number x y z")
    b.done(1 + n, "Nodes")
    raw.nodes_tags.append(rows[:, 0].astype(np.int64))
    raw.nodes_xyz.append(rows[:, 1:4])


def elements22(src: Source, start: int, end: int, raw: Raw) -> None:
    b = _TextBlock(src, start, end, np.int64, "Elements")
    n = _int(b.line(0, 1, "number-of-elements")[0], src, int(b.starts[0]), "number-of-elements")
    if n == 0:
        b.done(1, "Elements")
        return
    b.need(n, "Elements")
    b.done(1 + n, "Elements")
    first = b.first[1 : 1 + n]
    counts = b.counts[1 : 1 + n]
    short = np.flatnonzero(counts < 3)
    if short.size:
        src.fail(int(b.starts[1 + short[0]]), "element line has fewer than 3 values; expected 'elm-number "
                                              "elm-type number-of-tags tags... nodes...'")
    v = b.values
    etype = v[first + 1]
    ntags = v[first + 2]
    # split into runs of one (type, number of tags): Gmsh writes them in blocks
    change = np.flatnonzero((etype[1:] != etype[:-1]) | (ntags[1:] != ntags[:-1])) + 1
    bounds = np.concatenate([[0], change, [n]])
    for r0, r1 in zip(bounds[:-1], bounds[1:]):
        t, nt = int(etype[r0]), int(ntags[r0])
        nn = nodes_per_element(t)
        if nn is None or t in OTHER_TYPES:
            raise unsupported(src.path, src.line_of(int(b.starts[1 + r0])), t, int(np.count_nonzero(etype == t)))
        width = 3 + nt + nn
        bad = np.flatnonzero(counts[r0:r1] != width)
        if nt < 0 or bad.size:
            i = 1 + r0 + (int(bad[0]) if bad.size else 0)
            src.fail(int(b.starts[i]), f"element line has {b.counts[i]} values; expected {width} (type {t} has "
                                       f"{nn} nodes, after {nt} tags)")
        rows = v[first[r0] : first[r0] + (r1 - r0) * width].reshape(r1 - r0, width)
        phys = rows[:, 3] if nt >= 1 else np.zeros(r1 - r0, dtype=np.int64)
        ent = rows[:, 4] if nt >= 2 else phys
        # an entity per run of one elementary tag
        cut = np.flatnonzero(ent[1:] != ent[:-1]) + 1
        for s0, s1 in zip(np.concatenate([[0], cut]), np.concatenate([cut, [r1 - r0]])):
            raw.blocks.append((dim_of(t), int(ent[s0]), t, rows[s0:s1, 3 + nt :], int(b.starts[1 + r0 + s0])))
            raw.element_physicals.append(phys[s0:s1])


def periodic22(src: Source, start: int, end: int, raw: Raw) -> None:
    _bounded_tokens(src, scan_lines(src.data, start, end, max_token=MAX_TOKEN))
    text = src.data[start:end]
    # the optional 'Affine ...' lines are the only words: take them out, then the rest is numbers
    affines = []
    lines = text.split(b"\n")
    body = []
    at = start
    for ln in lines:
        s = ln.strip()
        if s.startswith(b"Affine"):
            try:
                affines.append([float(x) for x in s.split()[1:]])
            except ValueError:
                src.fail(at, f"an Affine line of $Periodic holds {quote(s)}; expected 'Affine' and 16 numbers")
            body.append(b"A")
        elif s:
            body.append(s)
        at += len(ln) + 1
    k = 0
    line0 = src.line_of(start)

    def number(tok: bytes) -> int:
        try:
            return int(tok)
        except ValueError:
            raise FormatError(src.path, line0, f"found {tok[:40]!r} in $Periodic; expected a whole number") from None

    n_links = number(body[k]) if body else 0
    k += 1
    a = 0
    for _ in range(n_links):
        k += 1  # dim slave master
        affine = None
        if k < len(body) and body[k] == b"A":
            affine = affines[a] if len(affines[a]) == 16 else None
            a += 1
            k += 1
        if k >= len(body):
            raise FormatError(src.path, line0, "$Periodic ends early; expected its announced links")
        n = number(body[k])
        k += 1
        chunk = b" ".join(body[k : k + n])
        pairs = parse_numbers(chunk, np.int64, 2 * n)
        if pairs is None:
            raise FormatError(src.path, line0, f"$Periodic link holds fewer than {n} node pairs; expected as many "
                                               "as announced")
        raw.links.append((affine, pairs.reshape(n, 2)))
        k += n
