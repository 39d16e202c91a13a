"""Joints and rigid bodies from scene files: the rigid slider crank of §8.5 run through
``ancf-petsc run`` (method kinematic), the reference-node mass and gravity in the model, and
validation of joint references. Collective-safe: every rank issues the same calls."""

import json

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.scene import SceneError, parse_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, world

A, L, OMEGA = 0.15, 1.0, np.pi
MASSES = {"crank": 1.0, "rod": 18.0, "slider": 1.0}


def x_exact(t):
    th = OMEGA * np.asarray(t)
    return A * np.cos(th) + np.sqrt(L**2 - A**2 * np.sin(th)**2)


def scene_text():
    return example("slider_crank_rigid.toml").read_text()


def write_shared(path, text):
    if world().rank == 0:
        path.write_text(text)
    world().Barrier()
    return path


def test_slider_crank_rigid_matches_closed_form(shared_tmp, capsys):
    out = shared_tmp / "sc.h5"
    status = main(["run", str(example("slider_crank_rigid.toml")), "--out", str(out), "--quiet"])
    lines = capsys.readouterr().out.strip().splitlines()
    world().Barrier()
    assert status == 0
    with h5py.File(out, "r") as f:
        t, x, pin = f["time"][:], f["probes/slider"][:], f["probes/crank_pin"][:]
    assert len(t) == 201 and t[0] == 0.0 and t[-1] == pytest.approx(2.0, abs=1e-14)
    assert np.abs(x[:, 0] - x_exact(t)).max() < 1e-8          # at every recorded time
    assert np.abs(x[:, 1]).max() < 1e-12                      # on the slider line
    th = OMEGA * t
    assert np.abs(pin - A * np.c_[np.cos(th), np.sin(th)]).max() < 1e-8
    if world().rank == 0:
        summary = json.loads(lines[-1])
        assert summary["method"] == "kinematic" and summary["steps_accepted"] == 200
        assert summary["t_final"] == pytest.approx(2.0)


def test_rigid_model_mass_constraints_and_gravity():
    scene = parse_scene(scene_text() + "\n[gravity]\ng = [0.0, -9.81]\n")
    model = build_model(scene, PETSc.COMM_WORLD)
    # 3 orthonormality + pin + crank + 2 revolute + prismatic, 18 equations on 18 coordinates
    assert [c.name for c in model.constraints] == ["orthonormality"] * 3 + [
        "pin", "crank", "spherical", "spherical", "prismatic"]
    assert sum(c.n_eq for c in model.constraints) == model.dofmap.n_global == 18
    eq = model.dofmap.global_eq()
    # translation at (1, 0): T = ½ Σm; rotation of the crank about its origin at ω = 1:
    # T = ½ (I_c + m |u_c|²)
    v0 = np.zeros(18)
    v0[[0, 6, 12]] = 1.0
    model.v0 = v0
    _, v = model.initial_state()
    assert model.kinetic_energy(v) == pytest.approx(0.5 * sum(MASSES.values()), rel=1e-14)
    v0 = np.zeros(18)
    v0[2:6] = [0.0, 1.0, -1.0, 0.0]             # ȧ1 = ω × a1 = (0, 1), ȧ2 = (−1, 0)
    model.v0 = v0
    x, v = model.initial_state()
    assert model.kinetic_energy(v) == pytest.approx(0.5 * (0.015 + 1.0 * 0.075**2), rel=1e-14)
    # gravity: R = −Q_ext, Q on r = m g and on a1 = m u_c,x g
    f = model.create_vec()
    model.residual(0.0, x, None, f)
    sc, full = PETSc.Scatter.toAll(f)
    sc.scatter(f, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
    r = full.getArray(readonly=True)[eq]
    for k, (name, uc) in enumerate([("crank", 0.075), ("rod", 0.5), ("slider", 0.0)]):
        assert r[6 * k + 1] == pytest.approx(9.81 * MASSES[name], rel=1e-14)
        assert r[6 * k + 3] == pytest.approx(9.81 * MASSES[name] * uc, rel=1e-14, abs=1e-14)
        assert r[6 * k] == 0.0 and r[6 * k + 5] == 0.0


def test_scene_without_joints_has_no_constraints():
    scene = parse_scene(example("cantilever_static.toml").read_text())
    model = build_model(scene, PETSc.COMM_WORLD)
    assert model.constraints == []
    assert model.dofmap.node_block_names == []


@pytest.mark.parametrize("old,new,key", [
    ('point = "tip"\nbody2 = "rod"', 'point = "tap"\nbody2 = "rod"', "constraints.2.point"),
    ('body = "slider"\ndirection', 'body = "slider"\npoint = "nose"\ndirection',
     "constraints.4.point"),
    ('body2 = "slider"', 'body2 = "slyder"', "constraints.3.body2"),
    ("inertia = 0.015 ", "inertia = [0.01, 0.01, 0.02] ", "bodies.crank.inertia"),
    ("points = { tip = [0.15, 0.0] }", "points = { tip = [0.15, 0.0, 0.0] }",
     "bodies.crank.points.tip"),
])
def test_bad_joint_references_name_the_key(shared_tmp, capsys, old, new, key):
    text = scene_text()
    assert old in text
    bad = text.replace(old, new, 1)
    with pytest.raises(SceneError) as err:
        parse_scene(bad)
    assert err.value.key == key
    path = write_shared(shared_tmp / "bad.toml", bad)
    status = main(["run", str(path), "--out", str(shared_tmp / "bad.h5"), "--quiet"])
    capsys.readouterr()
    world().Barrier()
    assert status == 2


def test_mechanism_with_degrees_of_freedom_is_rejected(shared_tmp, capsys):
    """Without the crank driver the mechanism has one degree of freedom."""
    text = scene_text().replace('type = "crank"', 'type = "pin"', 1).replace(
        "omega = 3.141592653589793\ntheta0 = 0.0\n", "", 1)
    path = write_shared(shared_tmp / "free.toml", text)
    status = main(["run", str(path), "--out", str(shared_tmp / "free.h5"), "--quiet"])
    err = capsys.readouterr().err
    world().Barrier()
    assert status == 1
    if world().rank == 0:                      # messages are printed by rank 0
        assert "not fully constrained" in err and "degrees of freedom" in err


HUB_SCENE = """
[scene]
name = "hub"
[materials.steel]
law = "hooke"
density = 7800.0
young = 2.0e11
[bodies.beam]
element = "beam2d"
material = "steel"
length = 1.0
height = 0.02
width = 0.02
elements = 2
[bodies.hub]
element = "rigid"
mass = 2.0
inertia = 0.01
position = [0.0, 0.0]
angle = 0.3
[[constraints]]
type = "attachment"
body = "hub"
target = "beam"
node = "first"
[[constraints]]
type = "prescribed"
body = "hub"
node = 0
coordinates = ["r.x"]
amplitude = 0.01
omega = 6.283185307179586
[[constraints]]
type = "slider"
body = "beam"
node = "last"
direction = [1.0, 0.0]
[integrator]
method = "kinematic"
t_end = 1.0
dt = 0.1
"""


def test_attachment_prescribed_slider_are_built_consistent():
    model = build_model(parse_scene(HUB_SCENE), PETSc.COMM_WORLD)
    names = [c.name for c in model.constraints]
    assert names == ["orthonormality", "attachment", "prescribed", "slider"]
    assert [c.n_eq for c in model.constraints] == [3, 6, 1, 1]
    dpn = model.dofmap.dofs_per_node
    for c in model.constraints:          # satisfied at the initial configuration
        qs = model.e_ref[c.coordinates(dpn)]
        assert np.abs(c.C(qs, 0.0)).max() < 1e-14
    hub = model.constraints[0].nodes[0]
    assert hub == 3                      # after the 3 beam nodes
    a1 = model.e_ref[hub * 6 + 2: hub * 6 + 4]
    assert np.allclose(a1, [np.cos(0.3), np.sin(0.3)])


def test_rigid_body_3d_mass():
    text = """
[scene]
name = "top"
[bodies.top]
element = "rigid"
mass = 3.0
inertia = [1.0, 2.0, 2.5]
position = [0.0, 0.0, 1.0]
[[constraints]]
type = "pin"
body = "top"
[integrator]
method = "kinematic"
t_end = 1.0
dt = 0.1
"""
    model = build_model(parse_scene(text), PETSc.COMM_WORLD)
    assert model.dofmap.n_global == 12 and [c.n_eq for c in model.constraints] == [6, 3]
    v0 = np.zeros(12)
    v0[6:9], v0[9:12] = [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]      # ω = e_x: ȧ2 = e3, ȧ3 = −e2
    model.v0 = v0
    _, v = model.initial_state()
    assert model.kinetic_energy(v) == pytest.approx(0.5 * 1.0, rel=1e-14)
    with pytest.raises(SceneError) as err:
        parse_scene(text.replace("inertia = [1.0, 2.0, 2.5]", "inertia = [1.0, 1.0, 2.5]"))
    assert err.value.key == "bodies.top.inertia"
