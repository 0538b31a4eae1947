"""verify(): closure to machine precision on valid meshes, and each failure detected."""

import numpy as np
import pytest
from conftest import random_mesh
from hypothesis import given, settings
from hypothesis import strategies as st

from airfoilmesh import Mesh, closure_error, read_gri, verify
from airfoilmesh.verify import CLOSURE_TOLERANCE, closure_vectors

SQUARE_NODES = [[0, 0], [1, 0], [0, 1], [1, 1]]
SQUARE_GROUPS = {"Bottom": [[0, 1]], "Right": [[1, 3]], "Top": [[3, 2]], "Left": [[2, 0]]}


def test_seed_test_gri_closure_is_zero(test_gri):
    m = read_gri(test_gri)
    np.testing.assert_array_equal(closure_error(m), [0.0, 0.0])  # the seed: "The maximum error ... was 0"
    rep = verify(m)
    assert rep.ok and rep.n_elements == 2 and rep.min_area == 0.5


@settings(max_examples=30, deadline=None)
@given(n=st.integers(4, 500), seed=st.integers(0, 10**6),
       scale=st.sampled_from([1e-6, 1.0, 100.0]), shift=st.sampled_from([0.0, 1.0, -100.0]))
def test_closure_to_machine_precision_on_random_meshes(n, seed, scale, shift):
    m0 = random_mesh(n, seed=seed)
    m = m0.replace(nodes=m0.nodes * scale + shift)
    sums, perimeter = closure_vectors(m)
    rel = np.hypot(*sums.T) / perimeter
    assert rel.max() <= CLOSURE_TOLERANCE
    rep = verify(m)
    assert rep.ok, rep.format()
    assert rep.n_interior_faces * 2 + rep.n_boundary_faces == 3 * rep.n_elements


def test_clockwise_element_fails_orientation():
    m = Mesh(SQUARE_NODES, [[0, 2, 1], [1, 3, 2]], SQUARE_GROUPS)
    rep = verify(m)
    assert not rep.ok and not rep.oriented and rep.clockwise_elements == 1


def test_ungrouped_boundary_edge_fails_conformity():
    groups = dict(SQUARE_GROUPS)
    del groups["Left"]
    rep = verify(Mesh(SQUARE_NODES, [[0, 1, 2], [1, 3, 2]], groups))
    assert not rep.conforming and rep.ungrouped_boundary_edges == 1
    assert rep.closure_max == pytest.approx(1.0)  # the face missing from B2E shows in closure too


def test_hanging_node_detected():
    nodes = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 1]]
    elements = [[0, 1, 2], [0, 4, 3], [4, 2, 3]]
    groups = {"outer": [[0, 1], [1, 2], [2, 3], [3, 0]]}
    rep = verify(Mesh(nodes, elements, groups))
    assert rep.hanging_nodes == 1 and rep.ungrouped_boundary_edges == 3 and not rep.ok


def test_face_problems_detected():
    groups = dict(SQUARE_GROUPS)
    groups["Extra"] = [[1, 2], [0, 3]]  # an interior edge and a pair that is no edge
    groups["Again"] = [[0, 1]]          # Bottom's face listed again
    rep = verify(Mesh(SQUARE_NODES, [[0, 1, 2], [1, 3, 2]], groups))
    assert rep.faces_on_interior_edges == 1 and rep.faces_not_edges == 1 and rep.faces_in_several_groups == 1
    assert not rep.conforming


def test_report_dict_and_text(test_gri):
    rep = verify(read_gri(test_gri))
    d = rep.to_dict()
    assert d["ok"] is True and d["n_elements"] == 2 and d["closure_max"] == 0.0
    assert "PASS" in rep.format()
