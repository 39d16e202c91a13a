"""The midpoint_deformation probe (paper Fig. 19, §8.4, §8.5): zero under rigid motion of a
straight beam, hand-computed values for a circular arc and a displaced midpoint node, in 2D
(signed) and 3D (unsigned); validation of its keys; per-probe column counts in the recorder
and the HDF5 file; a cantilever's midpoint deflection from the chord against beam theory.
Collective-safe (every rank issues the same calls): under ``mpirun -n 2`` the beam's first,
middle and last nodes are owned by different ranks, and the values must not change."""

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.io.recorder import ProbeRecorder
from ancf_petsc.model import midpoint_deformation
from ancf_petsc.scene import SceneError, parse_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, world

L = 0.4

PLANAR = f"""
[scene]
name = "bar2d"
[materials.steel]
law = "hooke"
density = 7800.0
young = 2.0e11
poisson = 0.3
[bodies.bar]
element = "beam2d"
material = "steel"
length = {L}
height = 0.04
width = 0.04
elements = 8
[integrator]
method = "static"
t_end = 1.0
dt = 1.0
[[probes]]
name = "tip"
body = "bar"
node = "last"
[[probes]]
name = "midpoint"
body = "bar"
quantity = "midpoint_deformation"
"""

SPATIAL = (PLANAR.replace('"beam2d"', '"beam3d"').replace("origin = [0.0, 0.0]", "")
           + "[[probes]]\nname = \"root\"\nbody = \"bar\"\nnode = 0\nquantity = \"displacement\"\n")


def rotation(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def rotation3(axis, phi):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(phi) * K + (1 - np.cos(phi)) * K @ K


def model_of(text, overrides=()):
    return build_model(parse_scene(text, list(overrides)), PETSc.COMM_WORLD)


def configured(model, positions, frames=None):
    """Free-coordinate vector with node i at positions[i] and gradients frames[i] (columns;
    default: the reference gradients), assembled from every rank's owned rows."""
    dm = model.dofmap
    vdim, dpn = dm.vdim, dm.dofs_per_node
    e = model.e_ref.copy().reshape(-1, dpn)
    e[:, :vdim] = positions
    if frames is not None:
        e[:, vdim:] = np.stack([f.T.ravel() for f in frames])
    e = e.ravel()
    x = model.create_vec()
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    x.setValues(dm.eq_loc[owned].astype(PETSc.IntType), e[dm.global_ldofs[owned]])
    x.assemble()
    return x


def reference_positions(model):
    dm = model.dofmap
    return model.e_ref.reshape(-1, dm.dofs_per_node)[:, : dm.vdim].copy()


def arc(s, radius):
    """Beam axis bent into a circle of radius R, tangent +x at s = 0, turning to +y."""
    return np.stack([radius * np.sin(s / radius), radius * (1 - np.cos(s / radius))], axis=1)


def test_nodes_of_the_probe_are_spread_over_the_ranks():
    model = model_of(PLANAR)
    probe = model.probes[1]
    assert probe.nodes == (0, 4, 8) and probe.node == 4 and probe.length == pytest.approx(L)
    assert probe.columns == ("transverse", "axial") and model.probes[0].columns == ("x", "y")
    owners = set(model.dofmap.owner_of(list(probe.nodes)).tolist())
    assert len(owners) == min(world().size, 2)


@pytest.mark.parametrize("phi,shift", [(0.0, (0.0, 0.0)), (0.7, (1.5, -2.0)),
                                       (-2.9, (0.0, 0.3)), (np.pi, (-1.0, 0.0))])
def test_rigid_motion_of_the_straight_beam_is_no_deformation(phi, shift):
    model = model_of(PLANAR)
    R = rotation(phi)
    r = reference_positions(model) @ R.T + shift
    x = configured(model, r, [R] * len(r))
    v = model.probe_values(x)
    np.testing.assert_allclose(v[1], 0.0, atol=1e-15)
    np.testing.assert_allclose(v[0], r[-1], rtol=1e-14)


@pytest.mark.parametrize("radius,phi", [(0.5, 0.0), (0.3, 1.1), (2.0, -2.5)])
def test_circular_arc_gives_sagitta_and_chord_shortening(radius, phi):
    """Inextensible arc of angle θ = L/R, tangent +x at the pin, turning counterclockwise:
    the chord midpoint lies at R sin(θ/2) from A, the arc's middle R (1 − cos(θ/2)) off the
    chord on the side away from the centre (−n): transverse = −R (1 − cos θ/2),
    axial = R sin(θ/2) − L/2. A rigid rotation φ and a shift change neither."""
    model = model_of(PLANAR)
    s = reference_positions(model)[:, 0]
    r = arc(s, radius) @ rotation(phi).T + [0.2, -0.1]
    theta = L / radius
    v = model.probe_values(configured(model, r))[1]
    assert v[0] == pytest.approx(-radius * (1 - np.cos(theta / 2)), rel=1e-12)
    assert v[1] == pytest.approx(radius * np.sin(theta / 2) - L / 2, rel=1e-12)
    flipped = r * [1.0, -1.0]                                # mirror image: the other side
    w = model.probe_values(configured(model, flipped))[1]
    assert w[0] == pytest.approx(-v[0], rel=1e-12) and w[1] == pytest.approx(v[1], rel=1e-12)


def test_displaced_midpoint_node_of_a_rotated_beam():
    """Only the middle node moves, by a in the beam's axial and b in its normal direction."""
    model = model_of(PLANAR)
    phi, a, b = 0.9, 2e-3, -5e-3
    R = rotation(phi)
    r = reference_positions(model)
    r[4] += [a, b]
    x = configured(model, r @ R.T + [1.0, 1.0], [R] * len(r))
    np.testing.assert_allclose(model.probe_values(x)[1], [b, a], rtol=1e-11)


def test_spatial_beam_rigid_motion_arc_and_padding():
    model = model_of(SPATIAL)
    assert [len(p.columns) for p in model.probes] == [3, 2, 3]
    R = rotation3([1.0, -2.0, 0.5], 1.3)
    r0 = reference_positions(model)
    x = configured(model, r0 @ R.T + [0.1, 0.2, 0.3], [R] * len(r0))
    v = model.probe_values(x)
    assert v.shape == (3, 3) and np.isnan(v[1, 2])          # the 2-column row is padded
    np.testing.assert_allclose(v[1, :2], 0.0, atol=1e-15)
    np.testing.assert_allclose(v[2], [0.1, 0.2, 0.3], rtol=1e-14)
    radius = 0.6
    bent = np.zeros_like(r0)
    bent[:, [0, 2]] = arc(r0[:, 0], radius)                 # an arc in the x-z plane
    v = model.probe_values(configured(model, bent @ R.T))
    theta = L / radius
    assert v[1, 0] == pytest.approx(radius * (1 - np.cos(theta / 2)), rel=1e-12)  # unsigned
    assert v[1, 1] == pytest.approx(radius * np.sin(theta / 2) - L / 2, rel=1e-12)


def test_midpoint_deformation_function():
    np.testing.assert_allclose(midpoint_deformation([0, 0], [0.2, 0.01], [0.4, 0], 0.4),
                               [0.01, 0.0], atol=1e-17)
    np.testing.assert_allclose(midpoint_deformation([1, 0, 0], [1, 0.25, 0.03], [1, 0.5, 0],
                                                    0.4), [0.03, 0.05], atol=1e-16)
    with pytest.raises(ValueError, match="coincide"):
        midpoint_deformation([0, 0], [1, 0], [0, 0], 1.0)


def test_recorder_keeps_each_probe_width():
    model = model_of(SPATIAL)
    rec = ProbeRecorder(model)
    r0 = reference_positions(model)
    for dz in (0.0, 1e-3):
        r = r0.copy()
        r[4, 2] += dz
        rec(dz, configured(model, r))
    t, arrays = rec.arrays()
    assert [arrays[k].shape for k in ("tip", "midpoint", "root")] == [(2, 3), (2, 2), (2, 3)]
    np.testing.assert_allclose(arrays["midpoint"], [[0.0, 0.0], [1e-3, 0.0]], atol=1e-15)
    assert not np.isnan(arrays["midpoint"]).any()


@pytest.mark.parametrize("edit,key,words", [
    (("elements = 8", "elements = 7"), "bodies.bar.elements", "even number of elements"),
    (('quantity = "midpoint_deformation"', 'quantity = "midpoint_deformation"\nnode = 4'),
     "probes.1.node", "not allowed"),
    (('node = "last"\n', ""), "probes.0.node", "missing required key"),
    (('quantity = "midpoint_deformation"', 'quantity = "midpoint_strain"'), "probes.1.quantity",
     "one of"),
])
def test_bad_probe_keys_are_named(edit, key, words):
    assert edit[0] in PLANAR
    with pytest.raises(SceneError) as info:
        parse_scene(PLANAR.replace(*edit))
    assert info.value.key == key and words in str(info.value)


def test_midpoint_deformation_needs_a_beam():
    text = example("clamped_plate.toml").read_text()
    text += '\n[[probes]]\nname = "mid"\nbody = "plate"\nquantity = "midpoint_deformation"\n'
    with pytest.raises(SceneError) as info:
        parse_scene(text)
    assert info.value.key.endswith(".body") and "beam body" in str(info.value)


def test_odd_elements_set_by_override_names_the_override():
    with pytest.raises(SceneError) as info:
        parse_scene(PLANAR, ["bodies.bar.elements=5"])
    assert info.value.key == "bodies.bar.elements" and "bodies.bar.elements=5" in str(info.value)


CANTILEVER_PROBE = '\n[[probes]]\nname = "mid"\nbody = "beam"\nquantity = "midpoint_deformation"\n'


def test_cantilever_midpoint_from_chord_in_the_result_file(shared_tmp, capsys):
    """§8.1 cantilever (tip deflection δ = F L³/3EI = 0.0100 m): by beam theory the midpoint
    lies F L³/16EI = 3δ/16 off the root-tip chord, on the unloaded side; 3D: unsigned."""
    out = shared_tmp / "mid.h5"
    scene = shared_tmp / "cantilever_mid.toml"
    if world().rank == 0:
        scene.write_text(example("cantilever_static.toml").read_text() + CANTILEVER_PROBE)
    world().Barrier()
    status = main(["run", str(scene), "--out", str(out), "--quiet"])
    capsys.readouterr()
    world().Barrier()                                       # rank 0 has written the file
    assert status == 0
    with h5py.File(out, "r") as f:
        mid, tip, t = f["probes/mid"], f["probes/tip"][:], f["time"][:]
        assert mid.shape == (len(t), 2)
        assert list(mid.attrs["columns"]) == ["transverse", "axial"]
        assert mid.attrs["quantity"] == "midpoint_deformation" and mid.attrs["node"] == 5
        v = mid[:]
    assert -tip[-1, 2] == pytest.approx(0.0100, rel=0.01)
    assert v[-1, 0] == pytest.approx(3 / 16 * -tip[-1, 2], rel=0.01)
    assert abs(v[-1, 1]) < 1e-2 * v[-1, 0]                  # axial: second order


def test_planar_cantilever_midpoint_is_on_the_positive_normal_side():
    """Planar clamped beam (L/h = 100) under a downward tip load: the chord turns clockwise
    and the midpoint lies F L³/16EI above it, i.e. +n (u turned by +90°)."""
    text = PLANAR.replace(f"length = {L}", "length = 1.0").replace("0.04", "0.01")
    text = text.replace("poisson = 0.3", "poisson = 0.0") + (
        '[[constraints]]\ntype = "clamp"\nbody = "bar"\nnode = 0\n'
        '[[loads]]\ntype = "point_force"\nbody = "bar"\nnode = "last"\nforce = [0.0, -0.05]\n')
    scene = parse_scene(text)
    model = build_model(scene, PETSc.COMM_WORLD)
    from ancf_petsc.integrators import make_integrator
    last = {}
    make_integrator(model, scene.data["integrator"]).run(
        lambda t, x, v=None: last.update(v=model.probe_values(x)))
    ei = 2e11 * 0.01 * 0.01**3 / 12
    assert last["v"][1, 0] == pytest.approx(0.05 / (16 * ei), rel=0.01)
    assert abs(last["v"][1, 1]) < 1e-2 * last["v"][1, 0]
