"""The joint registry drives the scene: schema variants, validation (a ts_alpha scene with a
joint without a closed-form Hessian is rejected before any work) and the builder."""

import dataclasses

import pytest

from ancf_petsc.cli import main
from ancf_petsc.constraints import JOINTS
from ancf_petsc.scene import SceneError, parse_scene
from ancf_petsc.scene.schema.constraints import CONSTRAINT, JOINT_TYPES
from conftest import world
from rigid_pendulum import PENDULUM_BODY

TS_ALPHA = PENDULUM_BODY + """
[integrator]
method = "ts_alpha"
t_end = 0.01
dt = 0.005
"""


def test_schema_variants_are_the_registry():
    assert JOINT_TYPES == tuple(JOINTS)
    assert list(CONSTRAINT.variants) == ["clamp", *JOINTS]
    for name, joint in JOINTS.items():
        assert CONSTRAINT.variants[name] is joint.type.schema
        assert set(joint.type.sites) <= {"", "2"}


def test_ts_alpha_rejects_a_joint_without_hessian(monkeypatch):
    parse_scene(TS_ALPHA)                                  # the real pin has one
    monkeypatch.setitem(JOINTS, "pin", dataclasses.replace(JOINTS["pin"], has_hessian=False))
    with pytest.raises(SceneError) as err:
        parse_scene(TS_ALPHA)
    assert err.value.key == "constraints.0.type" and "Hessian" in str(err.value)
    parse_scene(TS_ALPHA.replace('"ts_alpha"', '"tlismni_hht"'))   # other methods need none


def test_ts_alpha_without_hessian_exits_2_before_work(monkeypatch, shared_tmp, capsys):
    monkeypatch.setitem(JOINTS, "pin", dataclasses.replace(JOINTS["pin"], has_hessian=False))
    scene, out = shared_tmp / "pendulum.toml", shared_tmp / "pendulum.h5"
    if world().rank == 0:
        scene.write_text(TS_ALPHA)
    world().Barrier()
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 2
    if world().rank == 0:
        assert "'constraints.0.type'" in capsys.readouterr().err
    assert not out.exists()
