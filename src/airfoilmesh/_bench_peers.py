"""What the benchmark's sides share, and the peers' side: its meshes, the record of a timed operation, the
formats both sides time, and the operations of scikit-fem, Gmsh and meshio on the same meshes."""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import CircleCurve
from .mesh import Mesh

__all__ = ["WALL_RADIUS", "GRID_NUMBERINGS", "bench_mesh", "grid_mesh", "Op", "scaled_note", "format_ops",
           "gmsh_order3", "peer_ops"]

WALL_RADIUS = 0.5


def bench_mesh(n_elements: int, seed: int = 0) -> tuple[Mesh, dict]:
    """An annulus mesh of about ``n_elements`` triangles with shuffled numbering.

    Rings of ``ns`` nodes at radii growing geometrically from 0.5 (the ``Wall`` group, on a circle) so the
    cells are nearly equilateral; quads split on a random diagonal; interior nodes jittered a little.

    Returns
    -------
    mesh : Mesh
        Groups ``Wall`` (inner circle) and ``Farfield`` (outer polygon).
    curves : dict
        ``{"Wall": CircleCurve((0, 0), 0.5)}``.
    """
    rng = np.random.default_rng(seed)
    ns = max(16, int(round(math.sqrt(n_elements * math.pi))))
    nr = max(2, int(round(n_elements / (2 * ns))))
    q = 1 + 2 * math.pi / ns
    radii = WALL_RADIUS * q ** np.arange(nr + 1)
    theta = 2 * math.pi * np.arange(ns) / ns
    r, th = np.meshgrid(radii, theta, indexing="ij")
    th = th + (np.arange(nr + 1)[:, None] % 2) * (math.pi / ns)  # stagger the rings: near-equilateral cells
    jitter = np.zeros_like(r)
    jitter[1:-1] = rng.uniform(-0.1, 0.1, (nr - 1, ns)) * (radii[1:-1, None] * (q - 1))
    nodes = np.stack([(r + jitter) * np.cos(th), (r + jitter) * np.sin(th)], axis=-1).reshape(-1, 2)
    i = np.arange(nr)[:, None]
    j = np.arange(ns)[None, :]
    a = i * ns + j
    b = i * ns + (j + 1) % ns
    c = (i + 1) * ns + j
    d = (i + 1) * ns + (j + 1) % ns
    even = (i % 2 == 0) & np.ones_like(j, dtype=bool)
    # staggered rings: the diagonal that makes two near-equilateral triangles alternates ring by ring
    t1 = np.where(even[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    t2 = np.where(even[..., None], np.stack([b, d, c], -1), np.stack([a, d, c], -1))
    tri = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])[:, [0, 2, 1]]  # counter-clockwise
    wall = np.stack([np.arange(ns), (np.arange(ns) + 1) % ns], 1)[:, ::-1]      # domain on the left
    outer = nr * ns + np.stack([np.arange(ns), (np.arange(ns) + 1) % ns], 1)
    # shuffle node and element numbering
    perm = rng.permutation(nodes.shape[0])
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    nodes = nodes[perm]
    tri = inv[tri][rng.permutation(tri.shape[0])]
    tri = np.roll(tri, 1, axis=1)
    return Mesh(nodes, tri, {"Wall": inv[wall], "Farfield": inv[outer]}), {"Wall": CircleCurve((0, 0), WALL_RADIUS)}



GRID_NUMBERINGS = ("local", "shuffled")


def grid_mesh(n_elements: int, numbering: str = "local", seed: int = 0) -> Mesh:
    """The unit square as a grid of about ``n_elements`` triangles, elements in shuffled order.

    ``numbering="local"``: nodes numbered row by row, as Gmsh numbers a structured or frontal mesh (neighbours
    have nearby numbers); ``"shuffled"``: nodes numbered at random too. Interior nodes jittered by 0.1 h; groups
    ``Bottom``, ``Right``, ``Top``, ``Left``, the domain on the left of their faces.

    Examples
    --------
    >>> m = grid_mesh(200)
    >>> m.n_elements, m.n_nodes, list(m.boundaries)
    (200, 121, ['Bottom', 'Right', 'Top', 'Left'])
    """
    if numbering not in GRID_NUMBERINGS:
        raise ValueError(f"numbering = {numbering!r}; expected one of {GRID_NUMBERINGS}")
    rng = np.random.default_rng(seed)
    n = max(1, int(round(math.sqrt(n_elements / 2))))
    w = n + 1  # nodes per row
    grid = np.arange(w, dtype=np.float64) / n
    x = np.tile(grid, w).reshape(w, w)
    y = x.T.copy()
    jitter = rng.uniform(-0.1 / n, 0.1 / n, (2, n - 1, n - 1))
    x[1:-1, 1:-1] += jitter[0]
    y[1:-1, 1:-1] += jitter[1]
    nodes = np.stack([x.ravel(), y.ravel()], axis=1)
    a = (np.arange(n)[:, None] * w + np.arange(n)[None, :]).ravel()  # lower left corner of each cell
    tri = np.empty((2 * a.size, 3), dtype=np.int64)
    tri[0::2] = np.stack([a, a + 1, a + w + 1], axis=1)
    tri[1::2] = np.stack([a, a + w + 1, a + w], axis=1)
    k = np.arange(n)
    groups = {"Bottom": np.stack([k, k + 1], 1), "Right": np.stack([k * w + n, (k + 1) * w + n], 1),
              "Top": np.stack([n * w + k + 1, n * w + k], 1), "Left": np.stack([(k + 1) * w, k * w], 1)}
    if numbering == "shuffled":
        new = rng.permutation(nodes.shape[0])  # old node i becomes new[i]
        moved = np.empty_like(nodes)
        moved[new] = nodes
        nodes, tri, groups = moved, new[tri], {g: new[f] for g, f in groups.items()}
    return Mesh(nodes, tri[rng.permutation(tri.shape[0])], groups)


@dataclass
class Op:
    """One timed operation: ``setup()`` makes fresh inputs (not timed), ``run(inputs)`` is timed."""

    name: str
    library: str
    setup: Callable[[], object]
    run: Callable[[object], object]
    teardown: Callable[[object], None] | None = None
    memory: bool = True
    note: Callable[[object], str] | None = None  # what one run gave (e.g. a quality), shown beside the library
    elements: int | None = None  # the size of its own input, when not the annulus's (the passage rows)


def scaled_note(bounds) -> str:
    return f"min scaled Jacobian {bounds.scaled.min():.4f}" if bounds.scaled.size else "no curved element"


def gmsh_order3(mesh: Mesh, curves: dict) -> list[Op]:
    """Gmsh's setOrder(3) on the same straight mesh: loaded as a discrete model (Gmsh knows no curve to put the
    new nodes on, so its edges stay straight), and with the wall on its circle (two OpenCASCADE arcs, the wall
    nodes given their angle as parametric coordinate, so Gmsh puts the new wall nodes on the circle). The note
    is the min scaled Jacobian of its elements by our certified bound (Gmsh's node order converted)."""
    p, t = mesh.nodes, mesh.elements

    def order3(g):
        g.model.mesh.setOrder(3)
        return g

    def note(g):
        from .formats.nodeorder import gri_from_recursive
        from .highorder import jacobian_bounds

        tags, coords, _ = g.model.mesh.getNodes()
        xy = np.empty((int(tags.max()) + 1, 2))
        xy[tags.astype(np.int64)] = coords.reshape(-1, 3)[:, :2]
        _, nodes = g.model.mesh.getElementsByType(21)  # 10-node triangles
        return scaled_note(jacobian_bounds(xy[nodes.astype(np.int64).reshape(-1, 10)[:, gri_from_recursive(3)]]))

    return [Op("curve every element to q=3", "gmsh setOrder(3), discrete", lambda: _gmsh_load(p, t), order3,
               teardown=lambda g: g.finalize(), memory=False, note=note),
            Op("curve every element to q=3", "gmsh setOrder(3), wall on its circle",
               lambda: _gmsh_load_circle(mesh, curves["Wall"]), order3, teardown=lambda g: g.finalize(), memory=False,
               note=note)]


def format_ops():
    """(label, suffix, our writer, our reader, meshio's write options or None) of the formats timed against
    meshio; meshio reads the .su2 we write (its SU2 writer fails on a mesh of triangles: TypeError in 5.3)."""
    from .formats.msh import read_msh, write_msh
    from .formats.su2 import read_su2, write_su2
    from .formats.vtu import read_vtu, write_vtu

    return [(".msh (4.1 binary)", ".msh", lambda m, p: write_msh(m, p, "4.1", True), read_msh,
             {"file_format": "gmsh", "binary": True}),
            (".su2", ".su2", write_su2, read_su2, None),
            (".vtu", ".vtu", write_vtu, read_vtu, {})]


def peer_ops(mesh: Mesh, curves: dict, marked: np.ndarray, tmp: Path) -> list[Op]:
    ops: list[Op] = []
    p, t = mesh.nodes, mesh.elements
    try:
        from skfem import MeshTri
    except ImportError:
        MeshTri = None
    if MeshTri is not None:
        def sk():
            return MeshTri(np.ascontiguousarray(p.T), np.ascontiguousarray(t.T))

        def sk_conn(m):
            return m.facets, m.t2f, m.f2t, m.boundary_facets()

        ops += [Op("uniform refinement", "scikit-fem", sk, lambda m: m.refined()),
                Op("local refinement 10%", "scikit-fem", sk, lambda m: m.refined(marked)),
                Op("connectivity", "scikit-fem", sk, sk_conn)]

    ops.append(Op("uniform refinement", "gmsh", lambda: _gmsh_load(p, t), lambda g: g.model.mesh.refine(),
                  teardown=lambda g: g.finalize(), memory=False))
    ops += gmsh_order3(mesh, curves)
    try:
        import meshio
    except ImportError:
        meshio = None
    if meshio is not None:
        pts3 = np.column_stack([p, np.zeros(len(p))])

        def mio():
            return meshio.Mesh(pts3, [("triangle", t.copy())])

        for label, suffix, kw in (("meshio .msh (ASCII 2.2)", ".msh", {"file_format": "gmsh22", "binary": False}),
                                  ("meshio .vtu", ".vtu", {})):
            path = tmp / f"bench{suffix}"

            def written(path=path, kw=kw):
                _quiet(meshio.write, path, mio(), **kw)
                return path

            ops += [Op("file write", label, mio, lambda m, path=path, kw=kw: _quiet(meshio.write, path, m, **kw)),
                    Op("file read", label, written, meshio.read)]
        ops += _meshio_formats(meshio, mio, mesh, tmp)
    return ops


def _meshio_formats(meshio, mio: Callable, mesh: Mesh, tmp: Path) -> list[Op]:
    """meshio on the formats of :func:`_format_ops`: its write and read of each (its read of our .su2)."""
    ops = []
    for label, suffix, our_write, _, kw in format_ops():
        path = tmp / f"meshio{suffix}"
        if kw is None:
            def ours_written(path=path, our_write=our_write):
                our_write(Mesh(mesh.nodes, mesh.elements, dict(mesh.boundaries)), path)
                return path

            ops.append(Op(f"read {label}", "meshio", ours_written, lambda p: _quiet(meshio.read, p)))
            continue

        def written(path=path, kw=kw):
            _quiet(meshio.write, path, mio(), **kw)
            return path

        ops += [Op(f"write {label}", "meshio", mio, lambda m, path=path, kw=kw: _quiet(meshio.write, path, m, **kw)),
                Op(f"read {label}", "meshio", written, lambda p: _quiet(meshio.read, p))]
    return ops


def _quiet(fn, *args, **kw):
    """Call ``fn`` with stderr captured (meshio prints a warning per .msh write: no cell tags)."""
    with contextlib.redirect_stderr(io.StringIO()):
        return fn(*args, **kw)


def _gmsh_load(p: np.ndarray, t: np.ndarray):
    import gmsh

    if gmsh.isInitialized():
        gmsh.finalize()
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("bench")
    tag = gmsh.model.addDiscreteEntity(2)
    gmsh.model.mesh.addNodes(2, tag, np.arange(1, len(p) + 1), np.column_stack([p, np.zeros(len(p))]).ravel())
    gmsh.model.mesh.addElementsByType(tag, 2, [], (t + 1).ravel())
    return gmsh


def _gmsh_load_circle(mesh: Mesh, wall: CircleCurve):
    """The mesh in Gmsh with its ``Wall`` group on the circle: two OpenCASCADE arcs meeting at wall nodes (a
    closed curve's seam would make Gmsh interpolate the parameter the long way round across it), each wall node
    on its arc with its angle as parametric coordinate; the far field a discrete curve, the triangles a discrete
    surface bounded by them."""
    import gmsh

    p, t, faces = mesh.nodes, mesh.elements, mesh.boundaries["Wall"]
    c, r = wall.center, wall.radius
    if gmsh.isInitialized():
        gmsh.finalize()
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("bench")
    wn = np.unique(faces)
    angle = np.mod(np.arctan2(p[wn, 1] - c[1], p[wn, 0] - c[0]), 2 * np.pi)
    start, half = int(np.argmin(angle)), int(np.argmin(np.abs(angle - angle.min() - np.pi)))
    a0, a1 = float(angle[start]), float(angle[half])
    arcs = [gmsh.model.occ.addCircle(c[0], c[1], 0, r, -1, a0, a1),
            gmsh.model.occ.addCircle(c[0], c[1], 0, r, -1, a1, a0 + 2 * np.pi)]
    gmsh.model.occ.synchronize()
    gmsh.model.occ.removeAllDuplicates()  # the arcs share their two end points
    gmsh.model.occ.synchronize()
    far_nodes = np.unique(np.concatenate([f for k, f in mesh.boundaries.items() if k != "Wall"]))
    far = gmsh.model.addDiscreteEntity(1)
    surf = gmsh.model.addDiscreteEntity(2, -1, arcs + [far])

    def xyz(ids):
        return np.column_stack([p[ids], np.zeros(len(ids))]).ravel()

    for _, point in gmsh.model.getEntities(0):
        x = gmsh.model.getValue(0, point, [])
        node = wn[[start, half][int(np.argmin([np.hypot(*(x[:2] - p[wn[k]])) for k in (start, half)]))]]
        gmsh.model.mesh.addNodes(0, point, [node + 1], xyz([node]))
    u = np.where(angle < a0, angle + 2 * np.pi, angle)
    ends = np.isin(np.arange(wn.size), [start, half])
    mid = p[faces].mean(axis=1)
    mid_angle = np.mod(np.arctan2(mid[:, 1] - c[1], mid[:, 0] - c[0]) - a0, 2 * np.pi) + a0
    for arc, lo, hi in ((arcs[0], a0, a1), (arcs[1], a1, a0 + 2 * np.pi)):
        on = (u > lo) & (u < hi) & ~ends
        gmsh.model.mesh.addNodes(1, arc, wn[on] + 1, xyz(wn[on]), u[on])
        gmsh.model.mesh.addElementsByType(arc, 1, [], (faces[(mid_angle > lo) & (mid_angle < hi)] + 1).ravel())
    inner = np.setdiff1d(np.arange(len(p)), np.concatenate([wn, far_nodes]))
    gmsh.model.mesh.addNodes(1, far, far_nodes + 1, xyz(far_nodes))
    gmsh.model.mesh.addNodes(2, surf, inner + 1, xyz(inner))
    gmsh.model.mesh.addElementsByType(far, 1, [], (np.concatenate([f for k, f in mesh.boundaries.items()
                                                                    if k != "Wall"]) + 1).ravel())
    gmsh.model.mesh.addElementsByType(surf, 2, [], (t + 1).ravel())
    return gmsh
