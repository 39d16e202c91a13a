"""Bad input fails before any work: exit status 2, no traceback, the offending key (or
argument) named, no result or partial file written and an existing result never touched.
Every case goes through ``ancf-petsc run`` in-process, so it runs on 1 and on 2 ranks."""

import os
import stat

import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.cli import main
from ancf_petsc.io.results import write_hdf5
from ancf_petsc.scene import load_scene
from conftest import example, world

BASE = example("cantilever_static.toml").read_text()
PLATE = example("clamped_plate.toml").read_text()


def sub(text, old, new):
    assert old in text, old
    return text.replace(old, new)


CASES = [  # (name, scene text, the key the message must name)
    ("typo", sub(BASE, "length = 1.0", "lenght = 1.0"), "bodies.beam.lenght"),
    ("density", sub(BASE, "density = 7800.0", "density = -1.0"), "materials.steel.density"),
    ("young", sub(BASE, "young = 2.0e11", "young = 0.0"), "materials.steel.young"),
    ("poisson", sub(BASE, "poisson = 0.0", "poisson = 0.5"), "materials.steel.poisson"),
    ("zero elements", sub(BASE, "elements = 10", "elements = 0"), "bodies.beam.elements"),
    ("elements as text", sub(BASE, "elements = 10", 'elements = "ten"'),
     "bodies.beam.elements"),
    ("fractional elements", sub(BASE, "elements = 10", "elements = 10.5"),
     "bodies.beam.elements"),
    ("quadrature", sub(BASE, "quadrature = [5, 3, 3]", "quadrature = [0, 3, 3]"),
     "bodies.beam.quadrature.0"),
    ("element type", sub(BASE, 'element = "beam3d"', 'element = "beam4d"'),
     "bodies.beam.element"),
    ("law", sub(BASE, 'law = "hooke"', 'law = "hook"'), "materials.steel.law"),
    ("material name", sub(BASE, 'material = "steel"', 'material = "stel"'),
     "bodies.beam.material"),
    ("missing", sub(BASE, "young = 2.0e11\n", ""), "materials.steel.young"),
    ("damping without viscosity",
     sub(BASE, "poisson = 0.0", 'poisson = 0.0\ndamping = "navier_stokes"'),
     "materials.steel.viscosity"),
    ("body name", sub(BASE, 'body = "beam"\nnode = "first"', 'body = "bar"\nnode = "first"'),
     "constraints.0.body"),
    ("node set of a beam", sub(BASE, 'body = "beam"\nnode = "first"',
                               'body = "beam"\nnode = "boundary"'), "constraints.0.node"),
    ("node out of range", sub(BASE, 'body = "beam"\nnode = "last"\nforce',
                              'body = "beam"\nnode = 11\nforce'), "loads.0.node"),
    ("force length", sub(BASE, "force = [0.0, 0.0, -5.0e4]", "force = [0.0, -5.0e4]"),
     "loads.0.force"),
    ("ramp without t0", sub(BASE, "t0 = 4.0\n", ""), "loads.0.t0"),
    ("load type", sub(BASE, 'type = "point_force"', 'type = "point_torque"'), "loads.0.type"),
    ("end time", sub(BASE, "t_end = 5.0", "t_end = 0.0"), "integrator.t_end"),
    ("step above end", sub(BASE, "dt = 0.25", "dt = 6.0"), "integrator.dt"),
    ("negative step", sub(BASE, "dt = 0.25", "dt = -0.25"), "integrator.dt"),
    ("method", sub(BASE, 'method = "static"', 'method = "euler"'), "integrator.method"),
    ("key of another method", sub(BASE, "dt = 0.25", "dt = 0.25\nrho_infinity = 0.5"),
     "integrator.rho_infinity"),
    ("probe quantity", sub(BASE, 'quantity = "position"', 'quantity = "speed"'),
     "probes.0.quantity"),
    ("duplicate probe", BASE.replace('[output]', '[[probes]]\nname = "tip"\nbody = "beam"\n'
                                                 'node = 0\n\n[output]'), "probes.1.name"),
    ("output every", BASE + "every = 0\n", "output.every"),
    ("unknown section", BASE + "\n[solver]\ntype = \"lu\"\n", "solver"),
    ("scene name", sub(BASE, 'name = "cantilever_static"', 'name = "my scene!"'),
     "scene.name"),
    ("plate divisions", sub(PLATE, "divisions = [24, 24]", "divisions = [24, 0]"),
     "bodies.plate.divisions.1"),
    ("plate node set", sub(PLATE, 'node = "boundary"', 'node = "rim"'), "constraints.0.node"),
    ("too large (1e12 beam)", sub(BASE, "elements = 10", "elements = 1_000_000_000_000"),
     "bodies.beam"),
    ("too large (1e8 beam)", sub(BASE, "elements = 10", "elements = 100_000_000"),
     "bodies.beam"),
    ("too large (plate)", sub(PLATE, "divisions = [24, 24]",
                              "divisions = [1_000_000, 1_000_000]"), "bodies.plate"),
]


def earlier_result(path):
    """A complete earlier result at ``path`` (written by rank 0); returns its bytes."""
    if world().rank == 0:
        write_hdf5(str(path), {"time": (np.array([1.0]), {})}, {"method": "earlier"},
                   load_scene(example("cantilever_static.toml")))
    world().Barrier()
    return path.read_bytes()


def rejected(capsys, argv, name):
    """Run; assert exit 2, no traceback and ``name`` quoted in the message (rank 0)."""
    status = main(argv)
    err = capsys.readouterr().err
    world().Barrier()
    assert status == 2
    if world().rank == 0:
        assert "Traceback" not in err and err.startswith("ancf-petsc: error: ")
        assert name in err, err
    return err


@pytest.mark.parametrize("name,text,key", CASES, ids=[c[0] for c in CASES])
def test_malformed_scene_is_rejected(shared_tmp, capsys, name, text, key):
    scene = shared_tmp / f"{name.replace(' ', '_')}.toml"
    out = shared_tmp / "result.h5"
    if world().rank == 0:
        scene.write_text(text)
    before = earlier_result(out)
    err = rejected(capsys, ["run", str(scene), "--out", str(out), "--quiet"], f"'{key}'")
    if name.startswith("too large") and world().rank == 0:
        assert "estimated" in err and "of memory" in err and "the node has" in err
    assert out.read_bytes() == before
    assert sorted(p.name for p in shared_tmp.iterdir() if p.suffix == ".h5") == ["result.h5"]


def test_invalid_toml_names_the_line(shared_tmp, capsys):
    scene = shared_tmp / "bad.toml"
    text = sub(BASE, "length = 1.0", "length = = 1.0")
    line = text[: text.index("length = = 1.0")].count("\n") + 1
    if world().rank == 0:
        scene.write_text(text)
    world().Barrier()
    rejected(capsys, ["run", str(scene), "--out", str(shared_tmp / "r.h5")], f"line {line},")
    assert not (shared_tmp / "r.h5").exists()


OVERRIDES = [  # (--set argument, what the message must name)
    ("bodies.beam.density=7800", "'bodies.beam.density'"),             # unknown key
    ("integrator.dt", "'integrator.dt'"),                               # no '='
    ("=5", "'=5'"),                                                     # no key
    ("integrator..dt=1", "'integrator..dt=1'"),                         # empty path segment
    ("integrator.dt=fast", "'integrator.dt'"),                          # wrong value type
    ("integrator.dt=-1", "'integrator.dt'"),                            # bad value
    ("loads.5.force=[0,0,1]", "'loads.5.force=[0,0,1]'"),               # index out of range
    ("loads.first.force=[0,0,1]", "'loads.first.force=[0,0,1]'"),       # array needs an index
    ("bodies.beam.length.x=1", "'bodies.beam.length.x=1'"),             # through a value
    ("bodies.beam.elements=[10]", "'bodies.beam.elements'"),            # list for an integer
]


@pytest.mark.parametrize("item,name", OVERRIDES, ids=[o[0] for o in OVERRIDES])
def test_bad_override_is_rejected(shared_tmp, capsys, item, name):
    out = shared_tmp / "r.h5"
    before = earlier_result(out)
    rejected(capsys, ["run", str(example("cantilever_static.toml")), "--out", str(out),
                      "--set", item], name)
    assert out.read_bytes() == before


def bad_out(shared_tmp, kind):
    """A --out that cannot be used, prepared by rank 0: (path, bytes to stay unchanged)."""
    scene_copy = shared_tmp / "scene.toml"
    path = {"directory": shared_tmp, "scene file": scene_copy,
            "read-only": shared_tmp / "ro.h5", "parent is a file": scene_copy / "r.h5",
            "unwritable directory": "/proc/ancf-petsc-test/r.h5",
            "partial is a directory": shared_tmp / "p.h5"}[kind]
    if world().rank == 0:
        scene_copy.write_text(BASE)
        if kind == "read-only":
            earlier_result(path)
            os.chmod(path, stat.S_IRUSR | stat.S_IRGRP)
        if kind == "partial is a directory":
            (shared_tmp / "p.partial.h5").mkdir()
    if kind == "read-only" and world().rank != 0:
        earlier_result(path)
    world().Barrier()
    return path


@pytest.mark.parametrize("kind", ["directory", "scene file", "read-only", "parent is a file",
                                  "unwritable directory", "partial is a directory"])
def test_bad_out_is_rejected(shared_tmp, capsys, kind):
    out = bad_out(shared_tmp, kind)
    before = out.read_bytes() if os.path.isfile(out) else None
    rejected(capsys, ["run", str(example("cantilever_static.toml")), "--out", str(out)],
             f"cannot write results to '{out}'")
    if before is not None:
        assert out.read_bytes() == before
    partials = [p.name for p in shared_tmp.iterdir() if p.name.endswith(".partial.h5")]
    assert partials == (["p.partial.h5"] if kind == "partial is a directory" else [])


def test_missing_scene_file(shared_tmp, capsys):
    rejected(capsys, ["run", str(shared_tmp / "nope.toml")], "nope.toml")


def test_scene_path_is_a_directory(shared_tmp, capsys):
    rejected(capsys, ["run", str(shared_tmp)], str(shared_tmp))


def test_modes_of_a_mesh_too_large_for_dense_matrices(shared_tmp, capsys):
    scene = shared_tmp / "plate.toml"
    if world().rank == 0:
        scene.write_text(sub(PLATE, "divisions = [24, 24]", "divisions = [200, 200]"))
    world().Barrier()
    err = rejected(capsys, ["modes", str(scene), "--out", str(shared_tmp / "m.h5")],
                   "'bodies.plate'")
    if world().rank == 0:
        assert "dense modal analysis" in err
    assert not (shared_tmp / "m.h5").exists()


def test_modes_count_must_be_positive(shared_tmp, capsys):
    rejected(capsys, ["modes", str(example("cantilever_static.toml")), "--modes", "0"],
             "--modes")


@pytest.mark.parametrize("argv", [["run"], ["run", "a.toml", "--bogus"], ["walk", "a.toml"],
                                  ["run", "a.toml", "b.toml"]])
def test_bad_command_line_exits_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: ancf-petsc" in err and "Traceback" not in err
