"""Curving a straight mesh to order q (airfoilmesh.curving): layout, nodes on the curves, validity, fixes, errors."""

from __future__ import annotations

from math import pi

import numpy as np
import pytest

from airfoilmesh import BoundaryCurve, CircleCurve, Mesh
from airfoilmesh import highorder as ho
from airfoilmesh.bench import bench_mesh
from airfoilmesh.curving import MIN_SCALED_JACOBIAN, curve, curved_groups, fit_curves
from airfoilmesh.errors import InputError
from airfoilmesh.topology import match_faces, mesh_edges
from conftest import circle_annulus

ORDERS = (1, 2, 3, 4)


@pytest.fixture(scope="module")
def preset():
    """The three-element airfoil (Gmsh), about 3,000 elements, with its curves."""
    from airfoilmesh.generate import generate_preset

    result = generate_preset(elements=3000)
    return result.mesh, dict(result.curves)


@pytest.fixture(scope="module")
def annulus_mesh():
    return bench_mesh(4000)


def wall_face_nodes(out: Mesh, name: str) -> np.ndarray:
    """(K, q+1) nodes of each face of group ``name``, in face order, from the order-q element on it."""
    q = out.orders[0]
    conn = out.element_groups[0]
    topo = mesh_edges(out)
    ids = match_faces(topo, out.boundaries[name], out.n_nodes)
    h = topo.first[ids]
    elem, face = h // 3, (h % 3 + 2) % 3  # FACE_OF_HALF_EDGE
    assert (elem < len(conn)).all(), "every element on a curved group is in the order-q group"
    return conn[elem[:, None], ho.face_nodes(q)[face]]


# -------------------------------------------------------------------------------------------------- layout
def test_order_1_gives_the_straight_mesh_back(annulus_mesh):
    mesh, curves = annulus_mesh
    r = curve(mesh, 1, curves=curves)
    assert r.mesh is mesh and np.array_equal(r.element_map, np.arange(mesh.n_elements))
    for scope in ("wall", "all"):
        out = curve(mesh, 1, curves=curves, scope=scope).mesh
        assert np.array_equal(out.nodes, mesh.nodes) and np.array_equal(out.elements, mesh.elements)


@pytest.mark.parametrize("q", (2, 3, 4))
def test_layout_curved_group_first_then_order_1(annulus_mesh, q):
    mesh, curves = annulus_mesh
    r = curve(mesh, q, curves=curves)
    out = r.mesh
    assert out.orders == (q, 1) and r.fixed == 0
    wall_elems = np.unique(mesh_edges(mesh).first[match_faces(mesh_edges(mesh), mesh.boundaries["Wall"],
                                                               mesh.n_nodes)] // 3)
    n_q = len(out.element_groups[0])
    assert np.array_equal(np.sort(r.element_map[:n_q]), wall_elems)
    assert np.array_equal(np.sort(r.element_map), np.arange(mesh.n_elements))  # a permutation
    assert (np.diff(r.element_map[:n_q]) > 0).all() and (np.diff(r.element_map[n_q:]) > 0).all()  # input order
    # the corners are the input's, element by element through the map
    assert np.array_equal(out.corners, mesh.corners[r.element_map])
    assert np.array_equal(out.nodes[: mesh.n_nodes], mesh.nodes)
    assert {k: v.tolist() for k, v in out.boundaries.items()} == {k: v.tolist() for k, v in mesh.boundaries.items()}


@pytest.mark.parametrize("q", (2, 3, 4))
def test_edge_nodes_are_shared_never_duplicated(annulus_mesh, q):
    mesh, curves = annulus_mesh
    for scope in ("wall", "all"):
        out = curve(mesh, q, curves=curves, scope=scope).mesh
        conn = out.element_groups[0]
        topo = mesh_edges(mesh)
        edges = np.unique(topo.elem_edges[curve(mesh, q, curves=curves, scope=scope).element_map[:len(conn)]])
        n_inner = (q - 1) * (q - 2) // 2
        assert out.n_nodes == mesh.n_nodes + edges.size * (q - 1) + len(conn) * n_inner
        used = np.zeros(out.n_nodes, dtype=bool)
        for g in out.element_groups:
            used[g.ravel()] = True
        assert used.all()
        # each edge's inner nodes: the same nodes seen from both elements, in opposite face directions
        faces = conn[:, ho.face_nodes(q)]                       # (M, 3, q+1)
        ends = np.sort(faces[:, :, [0, -1]], axis=2).reshape(-1, 2)
        inner = faces[:, :, 1:-1].reshape(-1, q - 1)
        forward = (faces[:, :, 0] < faces[:, :, -1]).ravel()
        inner = np.where(forward[:, None], inner, inner[:, ::-1])  # smaller end to larger
        key = ends[:, 0] * out.n_nodes + ends[:, 1]
        order = np.argsort(key, kind="stable")
        k, inn = key[order], inner[order]
        same = k[1:] == k[:-1]
        assert np.array_equal(inn[1:][same], inn[:-1][same])
        assert same.any() or scope == "wall"  # (the annulus's wall elements share no edge)
        assert np.unique(inn.ravel()).size == np.unique(k).size * (q - 1)  # distinct edges, distinct nodes


def test_scope_all_is_one_group_in_input_order(annulus_mesh):
    mesh, curves = annulus_mesh
    r = curve(mesh, 3, curves=curves, scope="all")
    assert r.mesh.orders == (3,) and np.array_equal(r.element_map, np.arange(mesh.n_elements))
    assert ho.jacobian_bounds(r.mesh).valid


# ---------------------------------------------------------------------------------------- nodes on the curve
@pytest.mark.parametrize("q", (2, 3, 4))
def test_wall_nodes_on_the_circle_evenly_spaced_across_the_seam(annulus_mesh, q):
    mesh, curves = annulus_mesh
    out = curve(mesh, q, curves=curves).mesh
    nodes = wall_face_nodes(out, "Wall")
    xy = out.nodes[nodes]
    assert np.abs(np.hypot(xy[..., 0], xy[..., 1]) - 0.5).max() <= 1e-12
    angle = np.unwrap(np.arctan2(xy[..., 1], xy[..., 0]), axis=1)  # continuous along each face
    step = np.diff(angle, axis=1)
    assert np.allclose(step, step[:, :1], atol=1e-12)              # evenly spaced in the parameter
    assert np.abs(step).max() < 2 * pi / len(nodes)                # the short way, also across angle 0
    crosses = (np.arctan2(xy[:, 0, 1], xy[:, 0, 0]) > 0) != (np.arctan2(xy[:, -1, 1], xy[:, -1, 0]) > 0)
    assert crosses.any()  # some faces do cross the seam at angle 0 (and the negative x axis)


@pytest.mark.parametrize("q", (2, 3, 4))
def test_preset_wall_nodes_on_their_splines_near_the_trailing_edges(preset, q):
    mesh, curves = preset
    out = curve(mesh, q, curves=curves).mesh
    assert ho.jacobian_bounds(out).valid
    for name, c in curves.items():
        nodes = wall_face_nodes(out, name)
        xy = out.nodes[nodes].reshape(-1, 2)
        _, t, dist = c.project(xy)
        assert dist.max() <= 1e-12, name
        # the inner nodes sit between the face's end nodes: within the face's chord of each end
        ends = out.nodes[nodes[:, [0, -1]]]
        chord = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
        inner = out.nodes[nodes[:, 1:-1]]
        for e in (0, 1):
            assert (np.hypot(*(inner - ends[:, None, e]).transpose(2, 0, 1)) <= chord[:, None]).all(), name
        # evenly spaced in the parameter, the short way round (the trailing edge is t = 0 = length)
        tt = t.reshape(nodes.shape)
        d = np.diff(tt, axis=1)
        d -= c.length * np.rint(d / c.length)
        assert np.allclose(d, d[:, :1], atol=1e-9 * c.length), name
        te = (tt[:, 0] == 0) | (tt[:, -1] == 0)
        assert te.sum() == 2  # the two faces at the trailing-edge corner were placed across the seam


@pytest.mark.parametrize("q", (2, 3))
def test_other_high_order_nodes_stay_straight(annulus_mesh, q):
    mesh, curves = annulus_mesh
    out = curve(mesh, q, curves=curves, scope="all").mesh
    conn = out.element_groups[0]
    x = out.nodes
    faces = conn[:, ho.face_nodes(q)]
    a, b = x[faces[..., 0]], x[faces[..., -1]]
    s = np.arange(1, q) / q
    straight = a[:, :, None] + (b - a)[:, :, None] * s[:, None]
    off = np.hypot(*(x[faces[..., 1:-1]] - straight).transpose(3, 0, 1, 2)).max(axis=2)  # (M, 3)
    on_wall = np.zeros(off.shape, dtype=bool)
    corner = out.corners
    wall = {tuple(sorted(f)) for f in mesh.boundaries["Wall"].tolist()}
    for f in range(3):
        pairs = np.sort(corner[:, [(f + 1) % 3, (f + 2) % 3]], axis=1)
        on_wall[:, f] = [tuple(p) in wall for p in pairs.tolist()]
    assert (off[~on_wall] <= 1e-14).all()   # far field and interior edges: straight
    assert (off[on_wall] > 1e-6).all()      # wall edges: curved
    far = wall_face_nodes(out, "Farfield")
    assert np.abs(np.hypot(*out.nodes[far].reshape(-1, 2).T) - 0.5).min() > 0.1  # nothing pulled to the wall


# ---------------------------------------------------------------------------------------- validity and fixes
def test_curved_meshes_are_certified_valid_and_closer_to_the_true_area(preset, annulus_mesh):
    mesh, curves = annulus_mesh
    outer = mesh.nodes[mesh.boundaries["Farfield"][:, 0]]
    x, y = outer.T
    true_area = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) - pi * 0.25
    errors = []
    for q in ORDERS:
        for m, c in (preset, annulus_mesh):
            r = curve(m, q, curves=c)
            assert ho.jacobian_bounds(r.mesh).valid
            assert r.curved_elements.size == (0 if q == 1 else len(r.mesh.element_groups[0]))
        errors.append(abs(ho.curved_areas(curve(mesh, q, curves=curves).mesh).sum() - true_area))
    assert errors[1] < errors[0] / 100 and errors[2] < errors[1] and errors[3] < errors[2]


def test_a_skinny_wall_element_is_fixed_by_relaxing_its_neighbours():
    # ring-1 node 0 pulled next to wall node 0: element 0 has a tiny angle where the 30-degree arc leaves node 0
    mesh, circle = circle_annulus(move=(12, (1.05, 0.0)))
    for q in (2, 3, 4):
        with pytest.raises(InputError, match=r"element 1 \(1-based"):
            curve(mesh, q, curves={"Wall": circle}, fix=False)
        r = curve(mesh, q, curves={"Wall": circle})
        assert r.fixed == 1 and r.relaxed > 1
        assert ho.jacobian_bounds(r.mesh).valid and r.min_scaled_jacobian > 0.1
        # the relaxed neighbours joined the order-q group; the wall stays on the circle
        assert 12 < len(r.mesh.element_groups[0]) <= 12 + r.relaxed
        xy = r.mesh.nodes[wall_face_nodes(r.mesh, "Wall")].reshape(-1, 2)
        assert np.abs(np.hypot(*xy.T) - 1.0).max() <= 1e-12


def test_a_valid_but_badly_distorted_element_is_fixed_too():
    # ring-1 node 0 pulled near the arc of wall face (0, 1): the curved element stays valid (det J > 0) but its
    # scaled Jacobian falls below MIN_SCALED_JACOBIAN, which the fix-up must treat as it treats an invalid one
    a = 2 * pi / 24
    mesh, circle = circle_annulus(move=(12, 1.12 * np.array([np.cos(a / 4), np.sin(a / 4)])))
    for q in (2, 3, 4):
        kept = curve(mesh, q, curves={"Wall": circle}, fix=False)
        assert ho.jacobian_bounds(kept.mesh).valid and 0 < kept.min_scaled_jacobian < MIN_SCALED_JACOBIAN
        r = curve(mesh, q, curves={"Wall": circle})
        assert r.fixed == 1 and r.relaxed >= 1
        assert ho.jacobian_bounds(r.mesh).valid and r.min_scaled_jacobian > 5 * MIN_SCALED_JACOBIAN


def test_an_element_that_cannot_be_made_valid_is_named():
    # ring-1 node 0 between the chord of wall face (0, 1) and its arc: no curved element can be valid there
    a = 2 * pi / 24
    mesh, circle = circle_annulus(move=(12, 0.99 * np.array([np.cos(a), np.sin(a)])))
    with pytest.raises(InputError) as info:
        curve(mesh, 2, curves={"Wall": circle})
    msg = str(info.value)
    cx, cy = mesh.nodes[mesh.corners[0]].mean(axis=0)
    assert "element 1 (1-based" in msg and "'Wall'" in msg and f"({cx:.6g}, {cy:.6g})" in msg
    assert "\n" not in msg


def test_preset_needs_no_fix(preset):
    mesh, curves = preset
    for q in (2, 3, 4):
        r = curve(mesh, q, curves=curves)
        assert r.fixed == 0 and r.min_scaled_jacobian > 0.5


# ------------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("order", [0, 5, -1, 2.0, "3", True])
def test_order_outside_1_to_4_is_an_input_error(annulus_mesh, order):
    mesh, curves = annulus_mesh
    with pytest.raises(InputError, match="order"):
        curve(mesh, order, curves=curves)


def test_unknown_scope_or_group(annulus_mesh):
    mesh, curves = annulus_mesh
    with pytest.raises(InputError, match="scope"):
        curve(mesh, 2, curves=curves, scope="walls")
    with pytest.raises(InputError, match="'Airfoil'"):
        curve(mesh, 2, curves={"Airfoil": curves["Wall"]})


def test_a_curved_input_is_recurved_from_its_corners(annulus_mesh):
    mesh, curves = annulus_mesh
    q2 = curve(mesh, 2, curves=curves).mesh
    with pytest.warns(UserWarning, match="order 2/1: curved again from its corners") as record:
        q3 = curve(q2, 3, curves=curves)
    assert len(record) == 1
    direct = curve(mesh, 3, curves=curves)
    assert np.array_equal(q3.mesh.nodes, direct.mesh.nodes)
    assert all(np.array_equal(a, b) for a, b in zip(q3.mesh.element_groups, direct.mesh.element_groups))
    with pytest.warns(UserWarning):
        back = curve(q2, 1, curves=curves).mesh
    assert back.orders == (1,) and np.array_equal(back.nodes, mesh.nodes)
    assert np.array_equal(back.corners, mesh.corners[curve(mesh, 2, curves=curves).element_map])


def test_a_face_off_the_curve_is_an_input_error(annulus_mesh):
    mesh, _ = annulus_mesh
    with pytest.raises(InputError, match="curve does not follow"):
        curve(mesh, 3, curves={"Wall": CircleCurve((0.0, 0.0), 0.01)})


# ------------------------------------------------------------------------------------------ groups, fitting
def test_curved_groups_are_the_airfoils_not_the_far_field(preset, annulus_mesh):
    mesh, curves = preset
    assert curved_groups(mesh) == list(curves)
    assert curved_groups(circle_annulus(n_wall=24)[0]) == ["Wall", "Farfield"]  # a polygonal far field bends too


def test_fit_follows_the_wall_nodes_and_keeps_the_trailing_edge(preset):
    mesh, curves = preset
    fitted = fit_curves(mesh)
    assert list(fitted) == list(curves)
    for name, c in fitted.items():
        assert isinstance(c, BoundaryCurve) and c.closed_te
        true_te = curves[name].evaluate(0.0)[0]
        assert np.allclose(c.evaluate(0.0)[0], true_te, atol=1e-12)  # starts at the trailing-edge corner
        ids = np.unique(mesh.boundaries[name])
        assert c.project(mesh.nodes[ids])[2].max() < 1e-12          # through the group's own nodes
    out = curve(mesh, 3, curves=fitted).mesh
    assert ho.jacobian_bounds(out).valid
    nodes = wall_face_nodes(out, "Main")
    inner = out.nodes[nodes[:, 1:-1]].reshape(-1, 2)
    # not the true geometry, but close to it on a mesh this fine
    assert curves["Main"].project(inner)[2].max() < 2e-3


def test_fit_keeps_a_blunt_trailing_edge_straight():
    from airfoilmesh.geometry import naca4

    pts = naca4("0012", 61, closed_te=False)  # a blunt trailing edge: corners pts[0] (upper), pts[-1] (lower)
    n = len(pts)
    faces = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)  # the base face is (n-1, 0)
    # fitting reads only the group's faces and nodes (a stand-in element keeps the Mesh well formed)
    mesh = Mesh(np.vstack([pts, [[2.0, 2.0]]]), np.array([[0, 1, n]]), {"Foil": faces})
    (c,) = fit_curves(mesh, ["Foil"]).values()
    assert not c.closed_te and len(c.corners) == 2
    ends = c.evaluate(c.corners)
    assert {tuple(p) for p in ends.round(12).tolist()} == {tuple(pts[0].round(12)), tuple(pts[-1].round(12))}
    base = c.evaluate(np.linspace(c.corners[1], c.length, 7))
    d = base - ends[1]
    assert np.abs(d[:, 0] * (ends[0] - ends[1])[1] - d[:, 1] * (ends[0] - ends[1])[0]).max() < 1e-14


def test_fit_needs_one_chain_per_group(annulus_mesh):
    mesh, _ = annulus_mesh
    two_loops = Mesh(mesh.nodes, mesh.elements,
                     {"Both": np.concatenate([mesh.boundaries["Wall"], mesh.boundaries["Farfield"]])})
    with pytest.raises(InputError, match="'Both'.*one chain"):
        fit_curves(two_loops)


# ---------------------------------------------------------------------------------------------- periodic
def test_periodic_pairs_extend_to_the_edge_nodes():
    # a strip periodic in x: the pairs of the left and right sides, and of their new edge nodes
    nx, ny = 6, 4
    x, y = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1))
    nodes = np.column_stack([x.ravel(), y.ravel()])
    idx = np.arange(nodes.shape[0]).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tri = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    bottom = np.stack([idx[0, :-1], idx[0, 1:]], 1)
    top = np.stack([idx[-1, 1:], idx[-1, :-1]], 1)
    pairs = np.stack([idx[:, 0], idx[:, -1]], 1)  # left node = image of right node
    mesh = Mesh(nodes, tri, {"Bottom": bottom, "Top": top}, [("Translational", pairs)])
    out = curve(mesh, 3, curves=None, scope="all").mesh
    (kind, p), = out.periodic
    assert kind == "Translational" and len(p) == len(pairs) + 2 * ny
    assert np.allclose(out.nodes[p[:, 0]] + [1.0, 0.0], out.nodes[p[:, 1]], atol=1e-14)


# ---------------------------------------------------------------------------------------- the command line
@pytest.fixture
def preset_files(tmp_path, preset):
    from airfoilmesh.formats.gri import write_gri
    from airfoilmesh.formats.sidecar import write_sidecar

    mesh, curves = preset
    path = tmp_path / "coarse.gri"
    write_gri(mesh, path)
    write_sidecar(path, curves)
    return path


def cli(*args) -> int:
    from airfoilmesh.cli.main import main

    return main([str(a) for a in args])


def test_cli_curves_with_the_sidecar_beside_the_mesh(preset_files, capsys):
    from airfoilmesh.formats.gri import read_gri
    from airfoilmesh.formats.sidecar import read_sidecar, sidecar_path

    out = preset_files.with_name("q3.gri")
    assert cli("curve", preset_files, "-o", out, "-q", "3") == 0
    printed = capsys.readouterr()
    assert "of order 3" in printed.out and "certified" in printed.out and printed.err == ""
    mesh = read_gri(out)
    assert mesh.orders == (3, 1) and ho.jacobian_bounds(mesh).valid
    assert set(read_sidecar(sidecar_path(out))) == {"Slat", "Main", "Flap"}
    assert cli("curve", preset_files, "-o", out, "-q", "2", "--all") == 0
    assert read_gri(out).orders == (2,)


@pytest.mark.parametrize("q", ["0", "5", "x", "2.5", "-1"])
def test_cli_order_outside_1_to_4_exits_2_writing_nothing(preset_files, capsys, q):
    out = preset_files.with_name("bad.gri")
    assert cli("curve", preset_files, "-o", out, "-q", q) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "-q" in err and "1, 2, 3 or 4" in err
    assert not out.exists()


def test_cli_a_curved_group_without_a_curve_is_named(preset_files, preset, capsys):
    from airfoilmesh.formats.sidecar import sidecar_path, write_sidecar

    sidecar_path(preset_files).unlink()
    out = preset_files.with_name("q2.gri")
    assert cli("curve", preset_files, "-o", out, "-q", "2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'Slat'" in err and "--geometry" in err and "--fit" in err
    assert not out.exists()
    # --fit: one warning that the curves are not the true geometry, and a valid curved mesh
    assert cli("curve", preset_files, "-o", out, "-q", "2", "--fit") == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "warning" in err and "not the true geometry" in err
    # --geometry FILE: the sidecar kept elsewhere
    elsewhere = write_sidecar(preset_files.with_name("elsewhere.gri"), preset[1])
    assert cli("curve", preset_files, "-o", out, "-q", "3", "--geometry", elsewhere) == 0
    assert capsys.readouterr().err == ""


def test_cli_a_config_missing_a_curved_group_is_an_error(preset_files, tmp_path, capsys):
    from airfoilmesh.config import config_toml

    toml = config_toml()
    assert "Flap" in toml
    # keep the config's first two elements only
    head, sep, rest = toml.partition("[[element]]")
    blocks = rest.split("[[element]]")
    cfg = tmp_path / "two.toml"
    cfg.write_text(head + sep + "[[element]]".join(blocks[:2]))
    out = tmp_path / "q2.gri"
    code = cli("curve", preset_files, "-o", out, "-q", "2", "--geometry", cfg)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "'Flap'" in err and not out.exists()


def test_cli_recurving_a_curved_mesh_says_so_once(preset_files, capsys):
    q3 = preset_files.with_name("q3.gri")
    assert cli("curve", preset_files, "-o", q3, "-q", "3") == 0
    capsys.readouterr()
    from airfoilmesh.formats.sidecar import sidecar_path

    assert sidecar_path(q3).exists()
    assert cli("curve", q3, "-o", preset_files.with_name("q2.gri"), "-q", "2") == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "q3.gri" in err and "order 3/1: curved again from its corners" in err


def test_cli_an_element_that_cannot_be_made_valid_exits_2_writing_nothing(tmp_path, capsys):
    from airfoilmesh.formats.gri import write_gri
    from airfoilmesh.formats.sidecar import write_sidecar

    a = 2 * pi / 24
    mesh, circle = circle_annulus(move=(12, 0.99 * np.array([np.cos(a), np.sin(a)])))
    path = tmp_path / "thin.gri"
    write_gri(mesh, path)
    write_sidecar(path, {"Wall": circle})
    out = tmp_path / "thin_q2.gri"
    assert cli("curve", path, "-o", out, "-q", "2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "thin.gri" in err and "element 1 (1-based" in err and "'Wall'" in err
    assert not out.exists() and not out.with_name("thin_q2.geom.json").exists()


@pytest.mark.parametrize("q", (2, 3, 4))
def test_curved_mesh_reads_back_exactly_from_gri(preset, tmp_path, q):
    from airfoilmesh.formats.gri import read_gri, write_gri

    mesh, curves = preset
    out = curve(mesh, q, curves=curves).mesh
    back = read_gri(write_gri(out, tmp_path / "c.gri"))
    assert back.orders == out.orders and np.array_equal(back.nodes, out.nodes)
    assert all(np.array_equal(a, b) for a, b in zip(back.element_groups, out.element_groups))
    assert np.array_equal(ho.jacobian_bounds(back).lower, ho.jacobian_bounds(out).lower)
