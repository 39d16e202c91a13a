"""The size guard (ancf_petsc.scene.estimate): the element table agrees with the element
modules, body sizes with the meshes the builder makes, the estimate scales as it must, and
check_memory refuses (or warns) against the machine's memory and PETSc's index range.
Collective-safe: check_memory is called on every rank."""

import io

import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.elements import beam2d, beam3d, plate
from ancf_petsc.scene import estimate as est
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.meshing import make_mesh
from conftest import example, world

GiB = 1024.0 ** 3


def scene(name="cantilever_static.toml", *overrides):
    return load_scene(example(name), list(overrides))


@pytest.mark.parametrize("name,module", [("beam3d", beam3d), ("beam2d", beam2d),
                                         ("plate", plate)])
def test_families_agree_with_the_element_modules(name, module):
    fam = est.FAMILIES[name]
    assert (fam.dim, fam.nodes_per_element, fam.vectors_per_node) == \
        (module.DIM, module.NODES_PER_ELEMENT, module.VECTORS_PER_NODE)


@pytest.mark.parametrize("name,overrides", [
    ("cantilever_static.toml", ["bodies.beam.elements=7"]),
    ("planar_pendulum.toml", []),
    ("clamped_plate.toml", ["bodies.plate.divisions=[20, 16]"]),
    ("pressurized_cylinder.toml", []),
    ("slider_crank_rigid.toml", []),
])
def test_body_sizes_are_those_of_the_meshes(name, overrides):
    for b in scene(name, *overrides).data["bodies"].values():
        mesh = make_mesh(b)
        n_el = 0 if b["element"] == "rigid" else mesh.conn.shape[0]
        assert est.body_size(b) == (n_el, mesh.nodes_e0.shape[0])


def test_tire_size():
    b = dict(element="plate", mesh="tire", divisions=[12, 4])
    assert est.body_size(b) == (48, 12 * 5)


def test_estimate_grows_with_the_mesh_and_divides_over_ranks():
    small = est.estimate(scene("cantilever_static.toml", "bodies.beam.elements=1000").data, 1)
    big = est.estimate(scene("cantilever_static.toml", "bodies.beam.elements=100000").data, 1)
    assert small.elements == 1000 and small.coordinates == 1001 * 12
    grown = {k: big.parts[k] / small.parts[k] for k in ("mesh", "elements", "factorization")}
    assert all(80 < g < 120 for g in grown.values())           # linear in the elements
    assert big.parts["base"] == small.parts["base"] == est.M_BASE
    two = est.estimate(scene("cantilever_static.toml", "bodies.beam.elements=100000").data, 2)
    assert 0.5 < two.parts["mesh"] / big.parts["mesh"] < 0.7     # distributed, with ghosts
    assert 0.5 < two.parts["elements"] / big.parts["elements"] < 0.7
    assert 0.5 < two.parts["factorization"] / big.parts["factorization"] < 0.7
    assert two.total > big.total


def test_declared_effects_cost_memory():
    """Finer quadrature (more reference data), a dynamic method (the mass matrix) and
    constraint equations (element-matrix values for the augmented system) cost memory;
    damping does so only with constraint equations (its tangents are made a chunk at a time
    and it shares the quadrature data)."""
    def per_rank(name, *over):
        return est.estimate(scene(name, *over).data, 1).per_rank

    plain = per_rank("cantilever_static.toml")
    finer = per_rank("cantilever_static.toml", "bodies.beam.quadrature=[5, 5, 5]")
    dynamic = per_rank("cantilever_static.toml", 'integrator.method="ts_alpha"')
    assert finer > plain and dynamic > plain
    damped = est.estimate(scene("cantilever_damped.toml").data, 1)
    assert not est.has_constraint_equations(damped_data := scene("cantilever_damped.toml").data)
    undamped = dict(damped_data, materials={k: dict(v, damping="none") for k, v in
                                            damped_data["materials"].items()})
    assert damped.per_rank == est.estimate(undamped, 1).per_rank
    joint = dict(damped_data, constraints=list(damped_data.get("constraints", [])) +
                 [{"type": "spherical"}])
    joint_undamped = dict(undamped, constraints=joint["constraints"])
    assert est.estimate(joint, 1).per_rank > est.estimate(joint_undamped, 1).per_rank > \
        damped.per_rank


def test_huge_scene_is_refused_naming_the_body_the_estimate_and_the_memory(monkeypatch):
    monkeypatch.setattr(est, "machine_memory", lambda: (24 * GiB, 20 * GiB))
    msg = est.check_memory(scene("cantilever_static.toml", "bodies.beam.elements=100000000"),
                           world())
    assert msg.startswith("the scene is too large for this machine ('bodies.beam' has 1e+08 "
                          "elements; 1.2e+09 coordinates in all): it needs an estimated ")
    assert "TiB of memory" in msg and "the node has 24.0 GiB" in msg
    if world().size > 1:
        assert f"per rank on {world().size} ranks" in msg


def test_index_range_is_checked():
    s = scene("cantilever_static.toml", "bodies.beam.elements=1000000000000")
    msg = est.check_memory(s, world())
    assert "exceed the 32-bit indices of this PETSc build (at most 2147483647)" in msg
    assert "1e+12 elements" in msg and "of memory" in msg
    ok = scene("cantilever_static.toml", "bodies.beam.elements=150000000")   # 1.8e9 < 2^31
    assert "indices" not in (est.check_memory(ok, world(), index_bits=32) or "")


def test_a_scene_that_fits_passes_and_one_above_the_available_memory_warns(monkeypatch):
    s = scene("cantilever_static.toml", "bodies.beam.elements=100000")    # ~ 7 GiB
    need = est.estimate(s.data, world().size).per_rank
    monkeypatch.setattr(est, "machine_memory", lambda: (1e6 * GiB, 1e6 * GiB))
    out = io.StringIO()
    assert est.check_memory(s, world(), stream=out) is None and out.getvalue() == ""
    monkeypatch.setattr(est, "machine_memory", lambda: (1e6 * GiB, 0.5 * need))
    assert est.check_memory(s, world(), stream=out) is None
    if world().rank == 0:
        assert out.getvalue().startswith("ancf-petsc: warning: 'bodies.beam' has 1e+05 "
                                         "elements")
        assert "is available now" in out.getvalue()


def test_no_memory_information_means_no_memory_check(monkeypatch):
    monkeypatch.setattr(est, "machine_memory", lambda: (None, None))
    assert est.check_memory(scene("cantilever_static.toml",
                                  "bodies.beam.elements=100000000"), world()) is None


def test_machine_memory_reads_this_machine():
    total, avail = est.machine_memory()
    assert total is not None and 0 < avail <= total


def test_format_bytes():
    assert est.format_bytes(512) == "512 B"
    assert est.format_bytes(1.5 * GiB) == "1.5 GiB"
    assert est.format_bytes(87.3 * 1024 ** 4) == "87.3 TiB"


def test_modes_counts_its_dense_matrices_on_rank_0(monkeypatch):
    s = scene("clamped_plate.toml", "bodies.plate.divisions=[100, 100]")
    run, modes = est.estimate(s.data, 1), est.estimate(s.data, 1, modal=True)
    n = run.coordinates
    assert modes.parts["modal"] == est.MODAL_DENSE_MATRICES * 8.0 * n * n
    assert modes.per_rank == run.per_rank + modes.parts["modal"]
    monkeypatch.setattr(est, "machine_memory", lambda: (24 * GiB, 20 * GiB))
    assert est.check_memory(s, world()) is None
    msg = est.check_memory(s, world(), modal=True)
    assert f"for the dense modal analysis on rank 0 (6 matrices of {n}² doubles)" in msg
