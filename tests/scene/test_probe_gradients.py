"""The gradient probes of :mod:`ancf_petsc.probes` against closed forms: det J of uniformly
stretched (affine) configurations = det F, at nodes and element points of beams and plates;
|r_x|, |r_y|, |r_z| = 1 and det J = 1 under rigid rotations; the radial displacement of a
uniformly expanded tire = (s − 1) × the node's distance from the axis, unchanged by a slide
along the axis; planar versions; validation of the new keys. Collective-safe: under
``mpirun -n 2`` the observed nodes are owned by different ranks and nothing changes."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.probes import Probe
from ancf_petsc.scene import SceneError, parse_scene
from ancf_petsc.scene.builder import build_model

HEAD = """
[scene]
name = "probes"
[materials.m]
law = "hooke"
density = 1000.0
young = 1.0e7
poisson = 0.3
[integrator]
method = "static"
t_end = 1.0
dt = 1.0
"""

BEAM3D = HEAD + """
[bodies.bar]
element = "beam3d"
material = "m"
length = 1.0
width = 0.05
height = 0.03
elements = 4
origin = [0.2, -0.1, 0.3]
[[probes]]
name = "detJ_tip"
body = "bar"
node = "last"
quantity = "det_J"
[[probes]]
name = "detJ_point"
body = "bar"
element = 2
xi = [0.3, -0.8, 0.6]
quantity = "det_J"
[[probes]]
name = "ry_tip"
body = "bar"
node = "last"
quantity = "gradient_norm"
gradient = "r_y"
[[probes]]
name = "rx_point"
body = "bar"
element = 1
xi = [-0.5, 0.9, -1.0]
quantity = "gradient_norm"
gradient = "r_x"
[[probes]]
name = "rz_point"
body = "bar"
element = 3
xi = [1.0, 0.0, 0.0]
quantity = "gradient_norm"
gradient = "r_z"
"""

PLATE = HEAD + """
[bodies.plate]
element = "plate"
material = "m"
mesh = "rectangle"
size = [1.0, 0.6]
divisions = [3, 2]
thickness = 0.02
[[probes]]
name = "detJ_node"
body = "plate"
node = 5
quantity = "det_J"
[[probes]]
name = "detJ_point"
body = "plate"
element = 4
xi = [0.2, -0.7, 0.9]
quantity = "det_J"
"""

TIRE = HEAD.replace("poisson = 0.3", "poisson = 0.0") + """
[bodies.tire]
element = "plate"
material = "m"
mesh = "tire"
section_width = 0.279
outer_diameter = 1.054
rim_diameter = 0.5715
divisions = [12, 2]
thickness = 0.01
[[probes]]
name = "crown"
body = "tire"
node = 12
quantity = "radial_displacement"
axis = [0.0, 2.0, 0.0]
[[probes]]
name = "bead"
body = "tire"
node = 3
quantity = "radial_displacement"
axis = [0.0, -1.0, 0.0]
center = [0.0, 0.7, 0.0]
"""

PLANAR = HEAD + """
[bodies.bar]
element = "beam2d"
material = "m"
length = 0.8
height = 0.04
width = 0.02
elements = 2
[[probes]]
name = "detJ"
body = "bar"
element = 1
xi = [0.4, 0.5]
quantity = "det_J"
[[probes]]
name = "ry"
body = "bar"
node = 1
quantity = "gradient_norm"
gradient = "r_y"
[[probes]]
name = "radial"
body = "bar"
node = "last"
quantity = "radial_displacement"
center = [0.1, 0.0]
"""


def model_of(text):
    return build_model(parse_scene(text), PETSc.COMM_WORLD)


def node_vectors(model):
    dm = model.dofmap
    return model.e_ref.reshape(-1, dm.dofs_per_node // dm.vdim, dm.vdim).copy()


def configured(model, e):
    """Free-coordinate Vec holding the node vectors e (n_nodes, d + 1, d)."""
    dm = model.dofmap
    e = e.reshape(-1)
    x = model.create_vec()
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    x.setValues(dm.eq_loc[owned].astype(PETSc.IntType), e[dm.global_ldofs[owned]])
    x.assemble()
    return x


def affine(e0, F, c):
    """Node vectors of the affine map X -> F X + c: r = F X + c, r_i = F X_i."""
    e = np.einsum("ij,nkj->nki", F, e0)
    e[:, 0] += c
    return e


def rotation(axis, phi):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(phi) * K + (1 - np.cos(phi)) * K @ K


def values(model, e):
    return {p.name: v[: len(p.columns)] for p, v in zip(model.probes,
                                                        model.probe_values(configured(model, e)))}


def test_columns_units_and_observed_nodes():
    model = model_of(BEAM3D)
    cols = {p.name: (p.columns, p.unit) for p in model.probes}
    assert cols == {"detJ_tip": (("det_J",), "1"), "detJ_point": (("det_J",), "1"),
                    "ry_tip": (("r_y",), "1"), "rx_point": (("r_x",), "1"),
                    "rz_point": (("r_z",), "1")}
    assert model.probes[1].observed_nodes == (2, 3)      # element 2 joins nodes 2 and 3
    v = values(model, node_vectors(model))                # reference: J = I, unit gradients
    for name in v:
        assert v[name][0] == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("F", [np.diag([1.3, 0.9, 0.8]),
                               np.array([[1.1, 0.2, -0.1], [0.05, 0.95, 0.3], [0.0, -0.2, 1.2]])])
def test_det_J_of_an_affine_deformation_is_det_F(F):
    """ANCF elements reproduce r = F X + c exactly, so 𝐉 = F everywhere: at the nodes and
    at any element point, on beams and on plates (curved or not)."""
    for text in (BEAM3D, PLATE):
        model = model_of(text)
        v = values(model, affine(node_vectors(model), F, [0.4, -1.0, 2.0]))
        for name, val in v.items():
            if name.startswith("detJ"):
                assert val[0] == pytest.approx(np.linalg.det(F), rel=1e-12), name


def test_gradient_norms_of_a_stretch():
    """Stretch λ along x, μ along y: |r_x| = λ, |r_y| = μ at nodes and points; |r_z| = 1."""
    model = model_of(BEAM3D)
    v = values(model, affine(node_vectors(model), np.diag([1.25, 0.8, 1.0]), 0.0))
    assert v["ry_tip"][0] == pytest.approx(0.8, rel=1e-13)
    assert v["rx_point"][0] == pytest.approx(1.25, rel=1e-13)
    assert v["rz_point"][0] == pytest.approx(1.0, rel=1e-13)


@pytest.mark.parametrize("phi", [0.4, 2.0, -3.0])
def test_rigid_rotation_keeps_unit_gradients_and_volume(phi):
    model = model_of(BEAM3D)
    R = rotation([0.3, -1.0, 0.7], phi)
    v = values(model, affine(node_vectors(model), R, [1.0, 2.0, -0.5]))
    for name, val in v.items():
        assert val[0] == pytest.approx(1.0, rel=1e-13), name


def test_radial_displacement_of_a_uniformly_expanded_tire():
    """Scale every distance from the tire's axis (y) by s and slide along it: the radial
    displacement is (s − 1) ρ with ρ the node's reference distance from the axis, whatever
    the axis's length, sign or point."""
    model = model_of(TIRE)
    e0 = node_vectors(model)
    s = 1.037
    e = affine(e0, np.diag([s, 1.0, s]), [0.0, 0.25, 0.0])
    v = values(model, e)
    rho = np.hypot(e0[:, 0, 0], e0[:, 0, 2])
    assert rho[12] == pytest.approx(0.527, rel=1e-12)     # node 12 is on the crown
    assert v["crown"][0] == pytest.approx((s - 1) * rho[12], rel=1e-12)
    assert v["bead"][0] == pytest.approx((s - 1) * rho[3], rel=1e-12)
    assert rho[3] == pytest.approx(0.5715 / 2, rel=1e-12)  # node 3 is on a bead
    R = rotation([0.0, 1.0, 0.0], 0.8)                     # a turn about the axis: none
    v = values(model, affine(e0, R, [0.0, -0.3, 0.0]))
    assert abs(v["crown"][0]) < 1e-14 and abs(v["bead"][0]) < 1e-14


def test_planar_probes():
    model = model_of(PLANAR)
    e0 = node_vectors(model)
    F = np.array([[1.2, 0.1], [-0.05, 0.9]])
    v = values(model, affine(e0, F, [0.0, 0.0]))
    assert v["detJ"][0] == pytest.approx(np.linalg.det(F), rel=1e-13)
    assert v["ry"][0] == pytest.approx(np.hypot(0.1, 0.9), rel=1e-13)
    c = np.array([0.1, 0.0])
    expected = np.linalg.norm(F @ e0[-1, 0] - c) - np.linalg.norm(e0[-1, 0] - c)
    assert v["radial"][0] == pytest.approx(expected, rel=1e-12)


def test_probe_constructor_checks():
    with pytest.raises(ValueError, match="axis"):
        Probe("p", 0, "radial_displacement", 3)
    with pytest.raises(ValueError, match="gradient"):
        Probe("p", 0, "gradient_norm", 2, gradient=3)


@pytest.mark.parametrize("text,edit,key,words", [
    (BEAM3D, ('gradient = "r_y"\n', ""), "probes.2.gradient", "missing required key"),
    (BEAM3D, ('quantity = "det_J"', 'quantity = "det_J"\ngradient = "r_x"'), "probes.0.gradient",
     "not allowed"),
    (BEAM3D, ("element = 2\n", ""), "probes.1.node", "(or `element` and `xi`)"),
    (BEAM3D, ("xi = [0.3, -0.8, 0.6]\n", ""), "probes.1.xi", "missing required key"),
    (BEAM3D, ("element = 2\n", "element = 4\n"), "probes.1.element", "out of range"),
    (BEAM3D, ("xi = [0.3, -0.8, 0.6]", "xi = [0.3, -1.8, 0.6]"), "probes.1.xi.1", "[-1, 1]"),
    (BEAM3D, ("xi = [0.3, -0.8, 0.6]", "xi = [0.3, -0.8]"), "probes.1.xi", "3 components"),
    (BEAM3D, ('node = "last"\nquantity = "det_J"', 'node = "last"\nelement = 0\n'
              'xi = [0.0, 0.0, 0.0]\nquantity = "det_J"'), "probes.0.element", "not both"),
    (TIRE, ("axis = [0.0, 2.0, 0.0]\n", ""), "probes.0.axis", "missing required key"),
    (TIRE, ("axis = [0.0, 2.0, 0.0]", "axis = [0.0, 0.0, 0.0]"), "probes.0.axis", "non-zero"),
    (PLANAR, ('center = [0.1, 0.0]', 'center = [0.1, 0.0]\naxis = [0.0, 0.0, 1.0]'),
     "probes.2.axis", "no axis"),
    (PLANAR, ('quantity = "det_J"', 'quantity = "displacement"'), "probes.0.element",
     "not allowed"),
    (PLANAR, ('node = 1\nquantity = "gradient_norm"', 'node = 1\nquantity = "gradient_norm"\n'
              'center = [0.0, 0.0]'), "probes.1.center", "not allowed"),
    (PLANAR, ('node = 1\n', ''), "probes.1.node", "missing required key"),
])
def test_bad_probe_keys_are_named(text, edit, key, words):
    assert edit[0] in text
    with pytest.raises(SceneError) as info:
        parse_scene(text.replace(*edit, 1))
    assert info.value.key == key and words in str(info.value)


def test_element_point_on_a_rigid_body_is_rejected():
    text = HEAD + """
[bodies.block]
element = "rigid"
mass = 1.0
inertia = [1.0, 1.0, 1.0]
position = [0.0, 0.0, 0.0]
[[probes]]
name = "d"
body = "block"
element = 0
xi = [0.0, 0.0, 0.0]
quantity = "det_J"
"""
    text = text.replace('method = "static"', 'method = "kinematic"')
    with pytest.raises(SceneError) as info:
        parse_scene(text)
    assert info.value.key == "probes.0.element" and "rigid body" in str(info.value)
