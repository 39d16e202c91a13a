"""Element ↔ node-vector bookkeeping shared by every ANCF element family.

A node carries ``vectors_per_node`` node vectors (r, r_x, ...), each of the space dimension;
an element's node vectors are its nodes' vectors in connectivity order, so element node vector
a = (slot k, vector j) with a = k · vectors_per_node + j.
"""

import numpy as np


def gather_node_vectors(nodes_e0, conn):
    """Element node vectors (ne, nodes_per_element · vectors_per_node, dim) from
    nodes_e0 (n_nodes, vectors_per_node, dim) and conn (ne, nodes_per_element)."""
    nodes_e0 = np.asarray(nodes_e0, dtype=np.float64)
    conn = np.asarray(conn, dtype=np.int64)
    _, vpn, dim = nodes_e0.shape
    return np.ascontiguousarray(nodes_e0[conn].reshape(conn.shape[0], conn.shape[1] * vpn, dim))


def node_vector_connectivity(conn, vectors_per_node):
    """conn_nv (ne, nodes_per_element · vectors_per_node) int64: indices of the element node
    vectors in nodes.reshape(-1, dim)."""
    conn = np.asarray(conn, dtype=np.int64)
    k = np.arange(vectors_per_node, dtype=np.int64)
    return np.ascontiguousarray(
        (vectors_per_node * conn[:, :, None] + k).reshape(conn.shape[0],
                                                          conn.shape[1] * vectors_per_node))


def straight_lengths(nodes_e0, conn):
    """Lengths (ne,) of straight two-node elements: distance between the end-node positions."""
    nodes_e0 = np.asarray(nodes_e0, dtype=np.float64)
    conn = np.asarray(conn, dtype=np.int64)
    return np.linalg.norm(nodes_e0[conn[:, 1], 0] - nodes_e0[conn[:, 0], 0], axis=1)


class StraightLine:
    """A straight two-node beam mesh along +x, generated for any node or element ids (each
    MPI rank generates only what its elements need): ``n_elements`` equal elements from
    ``origin``, node k at origin + x_k e_x (x_k = linspace(0, length)), gradients the unit
    axes, element e = nodes (e, e + 1)."""

    def __init__(self, length, n_elements, origin):
        n_elements = int(n_elements)
        if n_elements < 1:
            raise ValueError("a mesh needs at least one element")
        self.n_elements, self.n_nodes = n_elements, n_elements + 1
        self.origin = np.asarray(origin, dtype=np.float64)
        self.length = float(length)

    def element_nodes(self, els) -> np.ndarray:
        els = np.asarray(els, dtype=np.int64).reshape(-1)
        return np.ascontiguousarray(np.stack([els, els + 1], axis=1))

    def node_vectors(self, nodes) -> np.ndarray:
        """e0 (k, dim + 1, dim): [r, r_x, r_y(, r_z)]."""
        nodes = np.asarray(nodes, dtype=np.int64).reshape(-1)
        dim = self.origin.size
        out = np.zeros((nodes.size, dim + 1, dim))
        out[:, 0, :] = self.origin
        out[:, 0, 0] += np.linspace(0.0, self.length, self.n_nodes)[nodes]
        out[:, 1:, :] = np.eye(dim)
        return out

    def element_lengths(self, els) -> np.ndarray:
        """Lengths of elements ``els``: distance between their end-node positions."""
        conn = self.element_nodes(els)
        r0, r1 = (self.node_vectors(conn[:, k])[:, 0] for k in (0, 1))
        return np.linalg.norm(r1 - r0, axis=1)
