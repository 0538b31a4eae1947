"""OpenFOAM ``polyMesh`` folders (``CASE/constant/polyMesh``): the 2D mesh extruded one cell thick, written and
read by our own code, and :func:`check_polymesh`, the checker of OpenFOAM's mesh rules that every write passes
(face order, patches and cyclic pairs: docs/design/formats.md, "OpenFOAM face order"). The folder's files are
:mod:`._polymesh_files`.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, quote
from ..mesh import Mesh
from ..topology import match_faces, mesh_edges
from ._polymesh_files import Patch, PolyMesh, load_polymesh, polymesh_files
from .cells import interleaved, mesh_cells, paired_triangles
from .common import BOUND_EXPECTED, FormatError, counter_clockwise, curved_loss, linear_mesh, safe_name, unbounded_node
from .textio import check_output_folder

__all__ = ["write_openfoam", "read_openfoam", "PolyMesh", "polymesh", "check_polymesh", "PolyMeshReport",
           "strict_refusal", "load_polymesh"]

EMPTY_PATCHES = ("front", "back")
_GENERATED = re.compile(r"periodic\d+_[ab]$")


# =============================================================================================== building
def _cyclic_pairs(mesh: Mesh, topo, one_sided: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per periodic group: (image edges, source edges), edge ids paired in order, among the one-sided edges.

    Edge (u, v) is the image of (u', v') when the group pairs u with u' and v with v' (node a = image of b)."""
    out = []
    ends = topo.nodes_of(one_sided)
    is_one = np.zeros(topo.n_edges, dtype=bool)
    is_one[one_sided] = True
    for _, pairs in mesh.periodic:
        order = np.argsort(pairs[:, 0], kind="stable")
        src, dst = pairs[order, 0], pairs[order, 1]
        if src.size == 0:
            out.append((np.zeros(0, np.int64), np.zeros(0, np.int64)))
            continue
        pos = [np.minimum(np.searchsorted(src, ends[:, k]), src.size - 1) for k in (0, 1)]
        ok = (src[pos[0]] == ends[:, 0]) & (src[pos[1]] == ends[:, 1])
        image = np.stack([dst[pos[0][ok]], dst[pos[1][ok]]], axis=1)
        partner = match_faces(topo, image, mesh.n_nodes)
        a = one_sided[ok]
        hit = (partner >= 0) & is_one[np.maximum(partner, 0)] & (partner != a)
        out.append((a[hit], partner[hit]))
    return out


def strict_refusal(order: int, periodic: bool) -> str | None:
    """What ``strict=True`` refuses in a mesh of geometric order ``order`` (OpenFOAM's cells are straight; periodic
    pairs become cyclic patches), or None.

    Examples
    --------
    >>> strict_refusal(1, True) is None, strict_refusal(3, False).split(";")[0]
    (True, 'OpenFOAM holds straight cells only and the mesh has curved elements (order 3)')
    """
    return curved_loss("OpenFOAM holds straight cells only", order) if order > 1 else None


def polymesh(mesh: Mesh, thickness: float = 1.0, strict: bool = False, notes: list[str] | None = None,
             triangles: bool = False) -> tuple[PolyMesh, np.ndarray]:
    """The one-cell-thick polyMesh of a 2D mesh (see the module docstring), and the original index of each node.

    Each quad of :attr:`~airfoilmesh.Mesh.quads` becomes one hexahedron (its diagonal face left out), every other
    element a prism; ``triangles=True`` makes every element a prism. Cells are numbered in
    :func:`~airfoilmesh.formats.cells.mesh_cells` order.

    Raises
    ------
    InputError
        ``strict`` and curved elements; a group named ``front`` or ``back``.
    """
    refusal = strict_refusal(mesh.order, bool(mesh.periodic)) if strict else None
    if refusal:
        raise InputError(refusal)
    if not thickness > 0:
        raise InputError(f"thickness {thickness!r}: expected a positive extrusion depth")
    lin, kept, lost = linear_mesh(mesh, "OpenFOAM")
    if notes is not None:
        notes += lost
    n = lin.n_nodes
    cells = mesh_cells(lin, triangles)
    cell_of = cells.cell_of
    m = len(cells.is_quad)
    corners = np.asarray(lin.corners)
    flat = corners.ravel()
    topo = mesh_edges(lin)
    nxt = np.array([1, 2, 0])

    def edge_points(h: np.ndarray) -> np.ndarray:
        """(K, 4) quad of half-edges h (corner j -> j+1 with its element on the left): normal out of the element."""
        a = flat[h]
        b = flat[3 * (h // 3) + nxt[h % 3]]
        return np.stack([a, b, b + n, a + n], axis=1)

    # internal faces between two cells (not a quad's diagonal), owned by the lower cell, upper-triangular
    two = topo.second >= 0
    h1, h2 = topo.first[two], topo.second[two]
    c1, c2 = cell_of[h1 // 3], cell_of[h2 // 3]
    apart = c1 != c2
    h1, h2, c1, c2 = h1[apart], h2[apart], c1[apart], c2[apart]
    h_own = np.where(c1 < c2, h1, h2)
    own, nb = np.minimum(c1, c2), np.maximum(c1, c2)
    order = np.lexsort((nb, own))
    h_own, own, nb = h_own[order], own[order], nb[order]

    # boundary groups (names as OpenFOAM words), with the periodic faces taken out into cyclic patches
    names = [safe_name(g) for g in lin.boundaries]
    for clash in set(names) & set(EMPTY_PATCHES):
        raise InputError(f"boundary group {clash!r} has the name of an empty patch OpenFOAM needs (front, back); "
                         "rename the group")
    if len(set(names)) < len(names):
        raise InputError(f"boundary group names {list(lin.boundaries)} are not distinct as OpenFOAM words")
    if notes is not None and names != list(lin.boundaries):
        notes.append("group names made OpenFOAM words: " + ", ".join(
            f"{a!r} -> {b!r}" for a, b in zip(lin.boundaries, names) if a != b))
    group_edges = [match_faces(topo, f, n) for f in lin.boundaries.values()]
    edge_group = np.full(topo.n_edges, -1, dtype=np.int64)
    for g, ids in enumerate(group_edges):
        edge_group[ids] = g
    one_sided = np.flatnonzero(~two)
    cyclic = _cyclic_pairs(lin, topo, one_sided) if lin.periodic else []
    in_cyclic = np.zeros(topo.n_edges, dtype=bool)
    # a periodic group whose two sides are exactly two boundary groups becomes those groups' patches
    side_of_group: dict[int, tuple[int, str, int]] = {}  # group -> (periodic group, side "a"/"b", other group)
    for k, (a, b) in enumerate(cyclic):
        in_cyclic[a] = in_cyclic[b] = True
        ga, gb = np.unique(edge_group[a]), np.unique(edge_group[b])
        if (len(a) and ga.size == 1 and gb.size == 1 and min(ga[0], gb[0]) >= 0 and ga[0] != gb[0]
                and ga[0] not in side_of_group and gb[0] not in side_of_group
                and len(group_edges[ga[0]]) == len(a) and len(group_edges[gb[0]]) == len(b)):
            ga, gb = int(ga[0]), int(gb[0])
            rank = np.full(topo.n_edges, -1, dtype=np.int64)
            rank[group_edges[ga]] = np.arange(len(group_edges[ga]))
            order = np.argsort(rank[a], kind="stable")  # the image side keeps its group's order
            cyclic[k] = (a[order], b[order])
            side_of_group[ga] = (k, "a", gb)
            side_of_group[gb] = (k, "b", ga)
    patches: list[tuple[str, str, np.ndarray, dict]] = []  # name, type ("patch", "cyclic_a", "cyclic_b"), edges
    for g, ids in enumerate(group_edges):
        if g in side_of_group:
            k, side, other = side_of_group[g]
            patches.append((names[g], f"cyclic_{side}", cyclic[k][0 if side == "a" else 1],
                            {"neighbourPatch": names[other]}))
        else:
            patches.append((names[g], "patch", ids[~in_cyclic[ids]], {}))
    taken = {k for k, _, _ in side_of_group.values()}
    moved = 0
    for k, (a, b) in enumerate(cyclic):
        if k in taken or not len(a):
            continue
        moved += int((edge_group[a] >= 0).sum() + (edge_group[b] >= 0).sum())
        pa, pb = f"periodic{k + 1}_a", f"periodic{k + 1}_b"
        patches.append((pa, "cyclic_a", a, {"neighbourPatch": pb}))
        patches.append((pb, "cyclic_b", b, {"neighbourPatch": pa}))
    if notes is not None:
        if moved:
            notes.append(f"{moved} periodic face(s) of boundary groups written in the cyclic patches periodic<k>_a/b "
                         "(not in their groups)")
        if lin.periodic and not any(len(a) for a, _ in cyclic):
            notes.append("the periodic pairs pair no boundary faces; no cyclic patch written")

    blocks = [edge_points(h_own)]
    sizes = [np.full(len(h_own), 4)]
    owner = [own]
    start = len(h_own)
    patch_list = []
    for name, kind, edges, extra in patches:
        h = topo.first[edges]
        quads = edge_points(h)
        if kind == "cyclic_b":
            # point 0 against point 0 of the image face: (u, v, v', u') on side a faces (u*, u*', v*', v*) here
            quads = quads[:, [1, 2, 3, 0]]
        blocks.append(quads)
        sizes.append(np.full(len(h), 4))
        owner.append(cell_of[h // 3])
        kind = "cyclic" if kind.startswith("cyclic") else kind
        patch_list.append(Patch(name, kind, start, len(h), dict(extra, **({"matchTolerance": "0.0001"}
                                                                          if kind == "cyclic" else {}))))
        start += len(h)
    # front (z = 0, normal -z) and back (z = thickness, normal +z)
    front, back = np.empty((m, 4), dtype=np.int64), np.empty((m, 4), dtype=np.int64)
    tri = corners[cells.triangles]
    front[~cells.is_quad] = np.column_stack([tri[:, [0, 2, 1]], tri[:, 1]])  # a triangle repeats its last point
    back[~cells.is_quad] = np.column_stack([tri + n, tri[:, 2] + n])
    front[cells.is_quad] = cells.quad_nodes[:, [0, 3, 2, 1]]
    back[cells.is_quad] = cells.quad_nodes + n
    every = np.arange(m)
    blocks += [front, back]
    sizes += [np.where(cells.is_quad, 4, 3)] * 2
    owner += [every, every]
    for name in EMPTY_PATCHES:
        patch_list.append(Patch(name, "empty", start, m))
        start += m
    points = np.zeros((2 * n, 3))
    points[:n, :2] = points[n:, :2] = lin.nodes
    points[n:, 2] = thickness
    return PolyMesh(points, np.concatenate(blocks), np.concatenate(sizes), np.concatenate(owner), nb,
                    patch_list), kept


# ================================================================================================ checker
@dataclass
class PolyMeshReport:
    """What :func:`check_polymesh` found: each entry a broken rule and how many faces, cells or points break it."""

    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def _face_geometry(pm: PolyMesh) -> tuple[np.ndarray, np.ndarray]:
    """Area vectors (Newell: half the sum of p_i x p_i+1, exact for planar polygons) and centroids of the
    points, for faces of 3 or 4 points (a triangle repeats its last point, which adds nothing).

    The area vectors are computed from each face's own first point, so that their rounding error is relative to
    the face's size, not to its distance from the origin (docs/design/formats.md, "OpenFOAM face order")."""
    p = pm.points[pm.faces]  # (F, 4, 3)
    centre = p.sum(axis=1)
    centre -= np.where(pm.sizes[:, None] == 3, p[:, 3], 0.0)
    centre /= pm.sizes[:, None]
    d = p[:, 1:] - p[:, :1]  # (F, 3, 3): points 1..3 from point 0, which contributes nothing from itself
    area = 0.5 * (np.cross(d[:, 0], d[:, 1]) + np.cross(d[:, 1], d[:, 2]))
    return area, centre


def check_polymesh(pm: PolyMesh, closure_tolerance: float = 1e-12) -> PolyMeshReport:
    """Check OpenFOAM's rules on a polyMesh: index ranges, no unused points, owner < neighbour, internal faces in
    upper-triangular order (by owner, then neighbour), patches contiguous after the internal faces and covering
    every boundary face, cyclic patches in matched pairs, closed cells (sum of each cell's outward face area
    vectors = 0, relative to the sum of their magnitudes), internal normals from owner to neighbour and patch
    normals out of their cell.

    Returns
    -------
    PolyMeshReport
        ``ok`` when every rule holds; ``problems`` lists each broken rule with a count.
    """
    probs = []
    n_pts = len(pm.points)
    n_faces = len(pm.faces)
    n_int = len(pm.neighbour)
    own, nb = pm.owner, pm.neighbour
    if len(own) != n_faces:
        return PolyMeshReport([f"owner has {len(own)} entries for {n_faces} faces"])
    if n_int > n_faces:
        return PolyMeshReport([f"neighbour has {n_int} entries, more than the {n_faces} faces"])
    if pm.faces.size and (pm.faces.min() < 0 or pm.faces.max() >= n_pts):
        return PolyMeshReport([f"faces refer to points outside 0..{n_pts - 1}"])
    bad = unbounded_node(pm.points)  # before any arithmetic on the coordinates
    if bad is not None:
        i, not_finite = bad
        return PolyMeshReport([f"point {i} is {pm.points[i].tolist()}; "
                               f"{'expected finite coordinates' if not_finite else BOUND_EXPECTED}"])
    n_cells = pm.n_cells
    if own.size and own.min() < 0 or nb.size and nb.min() < 0:
        return PolyMeshReport(["negative cell labels in owner or neighbour"])
    if 4 * n_cells > 2 * n_faces:  # every cell has 4 faces or more, and every face at most 2 cells
        return PolyMeshReport([f"cell labels up to {n_cells - 1} for {n_faces} faces; expected at most "
                               f"{n_faces // 2} cells, each with 4 faces or more"])
    used = np.zeros(n_pts, dtype=bool)
    used[pm.faces.ravel()] = True
    if not used.all():
        probs.append(f"{int((~used).sum())} point(s) used by no face")
    bad = own[:n_int] >= nb
    if bad.any():
        probs.append(f"{int(bad.sum())} internal face(s) with owner >= neighbour")
    if n_int > 1:
        step_own = np.diff(own[:n_int])
        step_nb = np.diff(nb)
        wrong = (step_own < 0) | ((step_own == 0) & (step_nb <= 0))
        if wrong.any():
            probs.append(f"{int(wrong.sum())} internal face(s) out of upper-triangular order (by owner, then "
                         "neighbour)")
    start = n_int
    names = {p.name: p for p in pm.patches}
    for p in pm.patches:
        if p.start != start:
            probs.append(f"patch {p.name!r} starts at face {p.start}; expected {start} (patches follow each other)")
        start = p.start + p.n_faces
        if p.type == "cyclic":
            other = names.get(p.extra.get("neighbourPatch"))
            if other is None or other.extra.get("neighbourPatch") != p.name or other.n_faces != p.n_faces:
                probs.append(f"cyclic patch {p.name!r} has no matching neighbourPatch of as many faces")
    if start != n_faces:
        probs.append(f"the patches end at face {start}; expected {n_faces} (every boundary face in one patch)")
    cells_seen = np.bincount(own, minlength=n_cells) + np.bincount(nb, minlength=n_cells)
    if (cells_seen < 4).any():
        probs.append(f"{int((cells_seen < 4).sum())} cell(s) with fewer than 4 faces")
    if probs:
        return PolyMeshReport(probs)
    area, centre = _face_geometry(pm)
    # closed cells: outward area vectors of a cell add up to zero
    total = np.zeros((n_cells, 3))
    size = np.zeros(n_cells)
    mag = np.linalg.norm(area, axis=1)
    for d in range(3):
        total[:, d] = np.bincount(own, area[:, d], minlength=n_cells) - np.bincount(nb, area[:n_int, d],
                                                                                     minlength=n_cells)
    size = np.bincount(own, mag, minlength=n_cells) + np.bincount(nb, mag[:n_int], minlength=n_cells)
    open_cells = np.linalg.norm(total, axis=1) > closure_tolerance * size
    if open_cells.any():
        probs.append(f"{int(open_cells.sum())} cell(s) not closed (sum of outward face area vectors above "
                     f"{closure_tolerance:g} of their total)")
    if (mag == 0).any():
        probs.append(f"{int((mag == 0).sum())} face(s) of zero area")
    # cell centres: the mean of their face centres (inside a convex cell)
    count = np.maximum(cells_seen, 1)
    cc = np.stack([(np.bincount(own, centre[:, d], minlength=n_cells)
                    + np.bincount(nb, centre[:n_int, d], minlength=n_cells)) / count for d in range(3)], axis=1)
    d_int = np.einsum("ij,ij->i", area[:n_int], cc[nb] - cc[own[:n_int]])
    if (d_int <= 0).any():
        probs.append(f"{int((d_int <= 0).sum())} internal face(s) whose normal does not point from owner to "
                     "neighbour")
    d_b = np.einsum("ij,ij->i", area[n_int:], centre[n_int:] - cc[own[n_int:]])
    if (d_b <= 0).any():
        probs.append(f"{int((d_b <= 0).sum())} boundary face(s) whose normal does not point out of their cell")
    return PolyMeshReport(probs)


# ================================================================================================ writing
def _write_folder(target: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a temporary folder beside ``target`` and rename it into place: a failure leaves the
    old folder (or none) there, never a half-written one."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    old = None
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        os.chmod(tmp, 0o777 & ~_umask())
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
            os.rmdir(old)
            os.replace(target, old)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
        if old is not None and old.exists() and not target.exists():
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _verdict(mesh: Mesh) -> str:
    """What :func:`airfoilmesh.verify` says of the straight mesh that was extruded, for the writer's refusal: the
    user is sent to verify only when verify fails too."""
    from ..verification import verify

    lin, _, _ = linear_mesh(mesh, "OpenFOAM")
    if not verify(lin).ok:
        return "airfoilmesh verify names what is wrong with the mesh"
    return ("the mesh passes airfoilmesh verify, so this is a fault of the OpenFOAM writer: please report it with "
            "the mesh")


def write_openfoam(mesh: Mesh, case: str | os.PathLike, strict: bool = False, thickness: float = 1.0,
                   patches: Mapping[str, Mapping[str, object]] | None = None, triangles: bool = False) -> Path:
    """Write a mesh as ``CASE/constant/polyMesh`` (the folder returned), extruded, checked, atomically.

    Parameters
    ----------
    case : str or os.PathLike
        The case folder (created if needed); a path ending in ``polyMesh`` is taken as the polyMesh folder itself.
    strict : bool
        Refuse curved elements (InputError) instead of writing their corners with one warning.
    thickness : float
        Extrusion depth in z.
    patches : mapping of str to mapping, optional
        Entries of the ``boundary`` file per patch name (a group's name made an OpenFOAM word): ``type`` (e.g.
        ``"wall"``), ``inGroups`` (a sequence of group names) and any other entry written as given (e.g.
        ``transform``, ``separationVector``). A patch not listed keeps what the writer gives it.
    triangles : bool
        Write each quad of :attr:`~airfoilmesh.Mesh.quads` as two prisms instead of one hexahedron.

    Raises
    ------
    InputError
        If the mesh breaks OpenFOAM's rules once extruded (e.g. clockwise elements, a face that is no edge):
        :func:`check_polymesh` names the rule; a name in ``patches`` that is no patch, or a changed type of a
        cyclic or empty patch.
    """
    case = Path(case)
    target = case if case.name == "polyMesh" else case / "constant" / "polyMesh"
    for folder in (case, target.parent):
        check_output_folder(folder)
    bad = unbounded_node(mesh.nodes)  # before any arithmetic on the coordinates
    if bad is not None:
        i = bad[0]
        raise InputError(f"{target}: node {i} (0-based) has the coordinates {mesh.nodes[i].tolist()}; "
                         f"{'expected finite numbers' if bad[1] else BOUND_EXPECTED}")
    notes: list[str] = []
    try:
        pm, _ = polymesh(mesh, thickness, strict, notes, triangles)
    except InputError as exc:
        raise InputError(f"{os.fspath(case)}: {exc}") from None
    if patches:
        _set_patches(pm, patches)
    report = check_polymesh(pm)
    if not report.ok:
        raise InputError(f"{target}: the mesh breaks OpenFOAM's rules once extruded: {'; '.join(report.problems)} "
                         f"({_verdict(mesh)})")
    _write_folder(target, polymesh_files(pm))
    if notes:
        warnings.warn(f"{target}: " + "; ".join(notes), stacklevel=2)
    return target


def _set_patches(pm: PolyMesh, patches: Mapping[str, Mapping[str, object]]) -> None:
    """Apply ``write_openfoam``'s ``patches`` entries to the patches of ``pm`` (in place)."""
    by_name = {p.name: p for p in pm.patches}
    for name, entries in patches.items():
        patch = by_name.get(name)
        if patch is None:
            raise InputError(f"patch {quote(name)}: no such patch; expected one of {', '.join(by_name)}")
        entries = dict(entries)
        kind = str(entries.pop("type", patch.type))
        if kind != patch.type and {kind, patch.type} & {"cyclic", "empty"}:
            raise InputError(f"patch {quote(name)} is {patch.type}: its type cannot become {kind}")
        if "inGroups" in entries:
            entries["inGroups"] = tuple(str(g) for g in entries["inGroups"])
        patch.type = kind
        patch.extra.update({str(k): v for k, v in entries.items()})


# ================================================================================================ reading
def _polymesh_folder(path: Path) -> Path:
    for candidate in (path, path / "constant" / "polyMesh", path / "polyMesh"):
        if (candidate / "boundary").exists() or (candidate / "boundary.gz").exists():
            return candidate
    raise FormatError(path, None, "no polyMesh here; expected an OpenFOAM case folder with constant/polyMesh (or "
                                  "the polyMesh folder itself)")


def read_openfoam(path: str | os.PathLike) -> Mesh:
    """Read a one-cell-thick OpenFOAM polyMesh as a 2D mesh (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The case folder or the polyMesh folder.

    Raises
    ------
    FormatError
        A binary or malformed file, a mesh that breaks OpenFOAM's rules, or one that is not a single layer of
        prisms and hexahedra between two empty patches (each hexahedron a quad, read as two triangles paired in
        :attr:`~airfoilmesh.Mesh.quads`).
    """
    folder = _polymesh_folder(Path(path))
    pm = load_polymesh(folder)
    report = check_polymesh(pm, closure_tolerance=1e-9)
    if not report.ok:
        raise FormatError(folder, None, f"the polyMesh breaks OpenFOAM's rules: {'; '.join(report.problems)}")
    return _to_mesh(folder, pm)


def _to_mesh(folder: Path, pm: PolyMesh) -> Mesh:
    z = pm.points[:, 2]  # bounded by check_polymesh
    z0, z1 = float(z.min(initial=0.0)), float(z.max(initial=0.0))
    # relative to the cells' own thickness (all alike), and never below the rounding of the z values
    tol = max(1e-9 * (z1 - z0), 8 * np.finfo(np.float64).eps * max(abs(z0), abs(z1)))
    low = np.abs(z - z0) <= tol
    if not (low | (np.abs(z - z1) <= tol)).all() or z1 - z0 <= tol:
        raise FormatError(folder, None, "the points are not on two planes z = const; expected a 2D mesh extruded "
                                        "one cell thick")
    node_of = np.full(len(pm.points), -1, dtype=np.int64)
    node_of[low] = np.arange(int(low.sum()))
    nodes = np.ascontiguousarray(pm.points[low, :2])
    n_cells = pm.n_cells
    front = np.full(n_cells, -1, dtype=np.int64)
    empty_faces = []
    for p in pm.patches:
        if p.type == "empty":
            f = np.arange(p.start, p.start + p.n_faces)
            on_low = low[pm.faces[f]].all(axis=1)
            front[pm.owner[f[on_low]]] = f[on_low]
            empty_faces.append(f)
    if (front < 0).any():
        raise FormatError(folder, None, f"{int((front < 0).sum())} cell(s) have no empty face at z = {z0:g}; "
                                        "expected front and back empty patches on every cell")
    is_quad = pm.sizes[front] == 4  # a hexahedron: a quad, read as its two triangles (docs/design/formats.md)
    face = node_of[pm.faces[front]]  # the front face looks to -z: reversed, counter-clockwise
    notes: list[str] = []
    tri = np.ascontiguousarray(face[~is_quad][:, [0, 2, 1]])
    tri = counter_clockwise(str(folder), nodes, tri, tri, np.array([0, 2, 1]), notes)
    first, second = paired_triangles(str(folder), nodes, face[is_quad][:, [0, 3, 2, 1]], notes)
    tri, quads = interleaved(is_quad, tri, first, second)
    boundaries: dict[str, np.ndarray] = {}
    periodic = []
    done = set()
    by_name = {p.name: p for p in pm.patches}

    def low_pair(f: np.ndarray) -> np.ndarray:
        """(K, 2) the two points of each quad at the lower z, in the face's cyclic order."""
        q = pm.faces[f]
        lo = low[q]
        if (lo.sum(axis=1) != 2).any() or (pm.sizes[f] != 4).any():
            raise FormatError(folder, None, "a side face does not have two points on each plane; expected the "
                                            "quadrilateral side faces of a one-cell-thick mesh")
        # rotate each quad so that its two low points come first, in order
        start = np.where(lo[:, 0] & lo[:, 1], 0, np.where(lo[:, 1] & lo[:, 2], 1,
                                                            np.where(lo[:, 2] & lo[:, 3], 2, 3)))
        idx = (start[:, None] + np.arange(2)) % 4
        return node_of[np.take_along_axis(q, idx, axis=1)]

    for p in pm.patches:
        f = np.arange(p.start, p.start + p.n_faces)
        if p.type == "empty":
            continue
        if p.type == "cyclic":
            if p.name in done:
                continue
            other = by_name[p.extra["neighbourPatch"]]
            done |= {p.name, other.name}
            g = np.arange(other.start, other.start + other.n_faces)
            qa, qb = pm.faces[f], pm.faces[g]
            # point k of a face matches point -k of its partner (OpenFOAM's order of coupled faces)
            partner = qb[:, [0, 3, 2, 1]]
            both = low[qa]
            pairs = np.stack([node_of[qa[both]], node_of[partner[both]]], axis=1)
            if (pairs < 0).any():
                raise FormatError(folder, None, f"cyclic patches {p.name!r} and {other.name!r} do not match point "
                                                "by point; expected coupled faces with point 0 against point 0")
            _, first = np.unique(pairs, axis=0, return_index=True)
            pairs = pairs[np.sort(first)]
            d = nodes[pairs[:, 0]] - nodes[pairs[:, 1]]
            size = float(max(np.ptp(nodes[:, 0]), np.ptp(nodes[:, 1]))) if len(nodes) else 1.0
            straight = len(d) == 0 or np.abs(d - np.median(d, axis=0)).max() <= 1e-6 * size
            periodic.append(("Translational" if straight else "Rotational", pairs))
            for patch, faces in ((p, f), (other, g)):
                if not _GENERATED.match(patch.name):
                    boundaries[patch.name] = low_pair(faces)
            continue
        boundaries[p.name] = low_pair(f)
    # groups in the patch order of the file
    boundaries = {p.name: boundaries[p.name] for p in pm.patches if p.name in boundaries}
    for note in notes:
        warnings.warn(note, stacklevel=3)
    return Mesh(nodes, tri, boundaries, periodic, quads)
