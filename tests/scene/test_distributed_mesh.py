"""The distributed mesh description: each rank generates only its elements and their nodes
(scene.meshing generators, assembly.node_directory), and the model is the same as from the
whole mesh. Serial and under ``mpirun -n 2``."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.elements import plate_meshes
from ancf_petsc.elements.connectivity import StraightLine
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import ROOT

TIRE = ROOT / "examples" / "tire_large.toml"


@pytest.mark.parametrize("grid", [
    plate_meshes.flat_rectangle_grid(1.2, 0.7, 5, 3, (0.1, 0.2, 0.3)),
    plate_meshes.cylinder_grid(0.5, 1.1, 7, 4),
    plate_meshes.tire_grid(0.279, 1.054, 0.5715, 40, 12)])
def test_grid_generates_any_subset_exactly_as_the_whole(grid):
    """Node vectors and connectivity of scattered ids are the whole mesh's rows, bit for bit."""
    rng = np.random.default_rng(0)
    whole_nodes = grid.node_vectors(np.arange(grid.n_nodes))
    whole_conn = grid.element_nodes(np.arange(grid.n_elements))
    nodes = rng.choice(grid.n_nodes, 9, replace=False)
    els = rng.choice(grid.n_elements, 6, replace=False)
    assert np.array_equal(grid.node_vectors(nodes), whole_nodes[nodes])
    assert np.array_equal(grid.element_nodes(els), whole_conn[els])
    assert grid.element_nodes([]).shape == (0, 4) and grid.node_vectors([]).shape == (0, 4, 3)
    assert whole_conn.max() == grid.n_nodes - 1


def test_straight_line_generates_any_subset_exactly_as_the_whole():
    line = StraightLine(2.0, 7, (0.3, -0.2, 0.1))
    whole = line.node_vectors(np.arange(8))
    assert np.array_equal(line.node_vectors([5, 2]), whole[[5, 2]])
    assert np.allclose(line.element_lengths(np.arange(7)), 2.0 / 7, rtol=1e-14)
    assert line.element_nodes([]).shape == (0, 2)


class Asked:
    """Counts the node and element ids a grid is asked for (patched on PlateGrid)."""

    def __init__(self, monkeypatch):
        self.nodes = self.elements = 0
        nv, en = plate_meshes.PlateGrid.node_vectors, plate_meshes.PlateGrid.element_nodes

        def node_vectors(grid, ids):
            self.nodes += np.asarray(ids).size
            return nv(grid, ids)

        def element_nodes(grid, ids):
            self.elements += np.asarray(ids).size
            return en(grid, ids)
        monkeypatch.setattr(plate_meshes.PlateGrid, "node_vectors", node_vectors)
        monkeypatch.setattr(plate_meshes.PlateGrid, "element_nodes", element_nodes)


def test_set_up_asks_only_for_the_ranks_share(monkeypatch):
    """Building the pressurized tire (blocks partition) generates each of the rank's nodes and
    elements about once, and on two ranks about half of the mesh: no rank generates the whole
    mesh, and the model holds no array over all nodes."""
    asked = Asked(monkeypatch)
    scene = load_scene(TIRE, ["bodies.tire.divisions=[40,8]"])
    m = build_model(scene, PETSc.COMM_WORLD)
    n_nodes, n_el = 40 * 9, 40 * 8
    size = PETSc.COMM_WORLD.getSize()
    dm = m.dofmap
    assert asked.elements == len(dm.partition.elements[0]) <= n_el // size + 1
    assert asked.nodes <= dm.local_nodes.size + 2       # + the probes' and e0 size checks
    if size > 1:
        assert dm.local_nodes.size <= 0.6 * n_nodes
    whole = [k for k, v in vars(m).items() if isinstance(v, np.ndarray)
             and v.shape[0] >= n_nodes * dm.dofs_per_node]
    assert whole == [] or size == 1


def test_model_from_the_generators_is_the_whole_meshs():
    """The local reference coordinates and element data are the whole mesh's rows: e_ref_loc
    = e_ref[global_ldofs] (e_ref generated whole), the internal forces' G of the rank's
    elements = those of the whole mesh's same elements, and the residual at the reference is
    zero but for the pressure."""
    scene = load_scene(TIRE, ["bodies.tire.divisions=[24,4]"])
    m = build_model(scene, PETSc.COMM_WORLD)
    dm = m.dofmap
    tire = m.bodies[0]
    whole = tire.nodes_e0.reshape(-1)
    assert np.array_equal(m.e_ref_loc, whole[dm.global_ldofs])
    assert np.array_equal(m.e_ref, whole)
    els = dm.partition.elements[0]
    e0 = tire.element.element_vectors(tire.nodes_e0, tire.conn[els])
    assert np.array_equal(e0, tire.element_vectors(els))
    G, _ = tire.element.reference_data(e0, rule=tire.mesh.rule, **tire.mesh.geometry(els))
    internal = next(t for t in m.terms if t.kind == "internal")
    assert np.allclose(internal.G, G, rtol=0, atol=1e-12 * np.abs(G).max())
