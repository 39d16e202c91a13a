"""Element partition, node ownership and equation numbering, the dual graph and the
quality of a partition (pure numpy)."""

import numpy as np
import pytest

from ancf_petsc.assembly.partition import (build_partition, contiguous_ranks, dual_graph,
                                           element_ranges, node_owners, partition_quality)


def chain(n_el):
    return np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1)


def test_element_ranges_balanced():
    off = element_ranges(10, 3)
    assert list(off) == [0, 4, 7, 10]
    assert list(element_ranges(1, 2)) == [0, 1, 1]


def test_owner_is_lowest_touching_rank():
    conn = chain(4)                                # ranks: elements 0,1 -> 0; 2,3 -> 1
    owner = node_owners([conn], 6, 2)              # node 5 touched by nothing -> rank 0
    assert list(owner) == [0, 0, 0, 1, 1, 0]


def test_numbering_is_contiguous_per_rank_and_skips_fixed():
    conn = chain(4)
    dpn = 3
    fixed = np.zeros(5 * dpn, bool)
    fixed[:dpn] = True                             # clamp node 0
    parts = [build_partition([conn], 5, dpn, fixed, r, 2) for r in range(2)]
    p = parts[0]
    eq = p.eq.reshape(5, dpn)
    assert (eq[0] == -1).all()
    assert sorted(eq[eq >= 0].ravel()) == list(range(4 * dpn))
    for r, pr in enumerate(parts):
        own_nodes = np.flatnonzero(pr.owner == r)
        own_eq = eq[own_nodes][eq[own_nodes] >= 0]
        assert own_eq.size == pr.n_owned
        if own_eq.size:
            assert own_eq.min() == pr.ranges[r] and own_eq.max() == pr.ranges[r + 1] - 1
    assert list(parts[1].local_nodes) == [2, 3, 4]  # elements 2, 3
    assert list(parts[0].local_nodes) == [0, 1, 2]


def test_every_node_owned_once_many_ranks():
    conn = chain(7)
    for size in (1, 2, 3, 5):
        owned = [np.flatnonzero(build_partition([conn], 8, 2, np.zeros(16, bool), r, size).owner == r)
                 for r in range(size)]
        assert sorted(np.concatenate(owned)) == list(range(8))


# ------------------------------------------------------------------ dual graph, quality

# a 2 x 2 plate patch (nodes 0..8) and a 3-element beam (nodes 9..12) of another body:
#   6 7 8
#   3 4 5      plates e0 = (0 1 4 3), e1 = (1 2 5 4), e2 = (3 4 7 6), e3 = (4 5 8 7)
#   0 1 2      beam   b0 = (9 10), b1 = (10 11), b2 = (11 12)   (graph vertices 4, 5, 6)
PLATES = np.array([[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]])
BEAM = np.array([[9, 10], [10, 11], [11, 12]])


def neighbours(graph):
    xadj, adjncy = graph
    return [list(adjncy[xadj[v]: xadj[v + 1]]) for v in range(xadj.size - 1)]


def test_dual_graph_by_hand():
    """Plates are neighbours across an edge (e0-e3 share only node 4: not neighbours), beam
    elements across a node; the two bodies share nothing."""
    assert neighbours(dual_graph([PLATES, BEAM])) == [[1, 2], [0, 3], [0, 3], [1, 2],
                                                      [5], [4, 6], [5]]
    assert neighbours(dual_graph([BEAM])) == [[1], [0, 2], [1]]
    assert neighbours(dual_graph([PLATES[:1]])) == [[]]


def test_dual_graph_of_a_generated_tire_is_the_structured_grid():
    from ancf_petsc.elements import plate_meshes
    n1, n2 = 12, 4
    _, conn, _, _ = plate_meshes.tire(0.279, 1.054, 0.5715, n1, n2, 0.01, 0.02)
    xadj, _ = dual_graph([conn])
    # around: closed (every element 2 neighbours); across: open (the bead rows 1, others 2)
    assert xadj[-1] == 2 * (n1 * n2 + n1 * (n2 - 1))
    assert set(np.diff(xadj)) == {3, 4}


def test_partition_quality_by_hand():
    """Ranks: plates [0 0 1 1], beam [0 1 1]. Cut edges: e0-e2, e1-e3, b0-b1 -> 3 of 6.
    Owners: nodes 0..5, 9, 10 -> 0; 6, 7, 8, 11, 12 -> 1. Rank 1's elements touch nodes
    3, 4, 5, 10 of rank 0: its ghosts. With 2 coordinates a node, node 0 clamped and one
    coordinate of node 3 fixed: owned 13 and 10, ghosts 0 and 1 + 2 + 2 + 2 = 7."""
    blocks = [PLATES, BEAM]
    ranks = [np.array([0, 0, 1, 1]), np.array([0, 1, 1])]
    fixed = np.zeros((13, 2), bool)
    fixed[0] = True
    fixed[3, 1] = True
    parts = [build_partition(blocks, 13, 2, fixed.ravel(), r, 2, ranks) for r in range(2)]
    owner = parts[0].owner
    assert list(owner) == [0] * 6 + [1] * 3 + [0, 0, 1, 1]
    q = partition_quality(blocks, ranks, owner, (~fixed).sum(axis=1), 2, dual_graph(blocks))
    assert (q.edge_cut, q.edges) == (3, 6)
    assert list(q.owned) == [13, 10] and list(q.ghost) == [0, 7]
    assert list(q.ghost_fraction) == [0.0, 0.7]
    assert q.ghost_fraction_max == 0.7 and q.ghost_fraction_total == 7 / 23
    assert [p.n_owned for p in parts] == [13, 10]
    # element sets in body numbering; rank 1 sees its elements' nodes and its owned ones
    assert [list(e) for e in parts[1].elements] == [[2, 3], [1, 2]]
    assert list(parts[1].local_nodes) == [3, 4, 5, 6, 7, 8, 10, 11, 12]
    # without a graph (one rank): no edges counted
    q1 = partition_quality(blocks, [np.zeros(4, int), np.zeros(3, int)], np.zeros(13, int),
                           (~fixed).sum(axis=1), 1, None)
    assert (q1.edge_cut, q1.ghost_fraction_max, q1.ghost_fraction_total) == (0, 0.0, 0.0)


def test_every_element_assigned_exactly_once():
    rng = np.random.default_rng(3)
    blocks = [PLATES, BEAM]
    for size in (1, 2, 3):
        for ranks in ([rng.integers(0, size, len(c)) for c in blocks], contiguous_ranks(blocks, size)):
            parts = [build_partition(blocks, 13, 1, np.zeros(13, bool), r, size, ranks)
                     for r in range(size)]
            for k, conn in enumerate(blocks):
                got = np.sort(np.concatenate([p.elements[k] for p in parts]))
                assert list(got) == list(range(len(conn)))
                for r, p in enumerate(parts):
                    assert np.all(np.diff(p.elements[k]) > 0)      # sorted body element ids
                    assert np.all(ranks[k][p.elements[k]] == r)
            eqs = np.concatenate([np.arange(p.ranges[r], p.ranges[r + 1]) for r, p in enumerate(parts)])
            assert sorted(parts[0].eq) == list(eqs)


def test_bad_element_ranks_are_refused():
    with pytest.raises(ValueError, match="one rank in"):
        build_partition([BEAM], 13, 1, np.zeros(13, bool), 0, 2, [np.array([0, 2, 1])])
    with pytest.raises(ValueError, match="one rank in"):
        build_partition([BEAM], 13, 1, np.zeros(13, bool), 0, 2, [np.array([0, 1])])
