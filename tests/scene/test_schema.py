"""Scene schema and validation: a valid scene, defaults, and malformed scenes."""

import re
from pathlib import Path

import pytest

from ancf_petsc.scene import Scene, SceneError, load_scene, parse_scene, resolve_node
from ancf_petsc.scene import docs as scene_docs
from ancf_petsc.scene.schema import SECTIONS

DOCS = Path(__file__).resolve().parents[2] / "docs" / "scene.md"

FULL = '''
[scene]
name = "cantilever_static"
description = "tip-loaded cantilever"

[materials.steel]
law = "hooke"
density = 7800.0
young = 2.0e11
poisson = 0.0

[bodies.beam]
element = "beam3d"
material = "steel"
length = 1.0
width = 0.1
height = 0.1
elements = 10
origin = [0.0, 0.0, 0.0]
quadrature = [5, 3, 3]

[[constraints]]
type = "clamp"
body = "beam"
node = 0

[[loads]]
type = "point_force"
body = "beam"
node = "last"
force = [0.0, 0.0, -5.0e4]
ramp = "cosine"
t0 = 4.0

[gravity]
g = [0.0, 0.0, -9.81]

[integrator]
method = "static"
t_end = 5.0
dt = 0.25
newton_rtol = 1e-10
newton_atol = 1e-8
newton_max_it = 25
petsc_options = { snes_linesearch_type = "bt", ksp_monitor = true }

[[probes]]
name = "tip"
body = "beam"
node = "last"
quantity = "position"

[output]
file = "results/cantilever_static.h5"
every = 1
'''

MINIMAL = '''
[scene]
name = "mini"
[materials.steel]
law = "hooke"
density = 7800
young = 2e11
[bodies.beam]
element = "beam3d"
material = "steel"
length = 1
width = 0.1
height = 0.1
elements = 4
[integrator]
method = "ts_alpha"
t_end = 1
dt = 0.01
'''


def test_full_scene_parses():
    scene = parse_scene(FULL, source="full.toml")
    assert isinstance(scene, Scene)
    assert scene.name == "cantilever_static"
    assert scene.source == "full.toml" and scene.overrides == [] and scene.text == FULL
    d = scene.data
    assert d["loads"][0]["t0"] == 4.0 and d["loads"][0]["ramp"] == "cosine"
    assert d["gravity"] == {"g": [0.0, 0.0, -9.81]}
    assert d["integrator"]["petsc_options"] == {"snes_linesearch_type": "bt",
                                                "ksp_monitor": True}
    assert "rho_infinity" not in d["integrator"]


def test_defaults_filled_in():
    d = parse_scene(MINIMAL).data
    assert d["scene"]["description"] == ""
    assert d["materials"]["steel"]["poisson"] == 0.0
    assert isinstance(d["materials"]["steel"]["density"], float)   # int accepted as float
    beam = d["bodies"]["beam"]
    assert beam["origin"] == [0.0, 0.0, 0.0] and beam["quadrature"] == [5, 3, 3]
    assert isinstance(beam["length"], float)
    assert d["constraints"] == [] and d["loads"] == [] and d["probes"] == []
    assert "gravity" not in d                     # undeclared effect: no key at all
    integ = d["integrator"]
    assert integ["rho_infinity"] == 1.0
    assert (integ["newton_rtol"], integ["newton_atol"], integ["newton_max_it"]) == (1e-10, 1e-8, 25)
    assert integ["petsc_options"] == {}
    assert d["output"] == {"file": "results/mini.h5", "every": 1, "energy": False,
                           "momentum": False,
                           "checkpoint_every": None, "checkpoint_file": None, "fields": None}


def test_defaults_are_not_shared_between_scenes():
    a = parse_scene(MINIMAL).data
    a["bodies"]["beam"]["origin"][0] = 9.0
    a["integrator"]["petsc_options"]["x"] = 1
    b = parse_scene(MINIMAL).data
    assert b["bodies"]["beam"]["origin"] == [0.0, 0.0, 0.0]
    assert b["integrator"]["petsc_options"] == {}


def test_constant_ramp_has_no_t0():
    text = FULL.replace('ramp = "cosine"\nt0 = 4.0', "")
    load = parse_scene(text).data["loads"][0]
    assert load["ramp"] == "constant" and load["t0"] is None


def test_load_scene_from_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(FULL)
    scene = load_scene(path)
    assert scene.source == str(path) and scene.name == "cantilever_static"
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "missing.toml")


def test_toml_syntax_error():
    with pytest.raises(SceneError, match="invalid TOML"):
        parse_scene("[scene\nname = 1")


def test_resolve_node():
    body = parse_scene(MINIMAL).data["bodies"]["beam"]          # 4 elements, 5 nodes
    assert [resolve_node(body, n) for n in ("first", "last", 0, 4, -1, -5)] == [0, 4, 0, 4, 4, 0]
    for bad in (5, -6):
        with pytest.raises(SceneError, match="out of range"):
            resolve_node(body, bad)


def edit(old, new, text=FULL):
    assert old in text, old
    return text.replace(old, new, 1)


# (scene text, expected SceneError.key, regex the message must match)
MALFORMED = {
    "typo": (edit("length = 1.0", "lenght = 1.0"), "bodies.beam.lenght", "did you mean 'length'"),
    "unknown_section": (FULL + "\n[gravitty]\ng = [0, 0, -9.81]\n", "gravitty",
                        "did you mean 'gravity'"),
    "density_negative": (edit("density = 7800.0", "density = -1.0"),
                         "materials.steel.density", r"must be > 0 \(got -1.0\)"),
    "density_zero": (edit("density = 7800.0", "density = 0"), "materials.steel.density", "> 0"),
    "poisson_half": (edit("poisson = 0.0", "poisson = 0.5"), "materials.steel.poisson",
                     r"\(-1, 0.5\)"),
    "poisson_minus_one": (edit("poisson = 0.0", "poisson = -1"), "materials.steel.poisson",
                          r"\(-1, 0.5\)"),
    "zero_elements": (edit("elements = 10", "elements = 0"), "bodies.beam.elements", ">= 1"),
    "float_elements": (edit("elements = 10", "elements = 10.0"), "bodies.beam.elements",
                       "expected int"),
    "quadrature_entry": (edit("quadrature = [5, 3, 3]", "quadrature = [5, 0, 3]"),
                         "bodies.beam.quadrature.1", r"1\.\.10"),
    "origin_length": (edit("origin = [0.0, 0.0, 0.0]", "origin = [0.0, 0.0]"),
                      "bodies.beam.origin", "needs 3 components in this 3D scene"),
    "undefined_material": (edit('material = "steel"', 'material = "alu"'),
                           "bodies.beam.material", "'alu' is not defined in \\[materials\\]"),
    "undefined_body_constraint": (edit('body = "beam"\nnode = 0', 'body = "bar"\nnode = 0'),
                                  "constraints.0.body", "not defined in \\[bodies\\]"),
    "undefined_body_probe": (edit('name = "tip"\nbody = "beam"', 'name = "tip"\nbody = "bam"'),
                             "probes.0.body", "not defined"),
    "t_end_zero": (edit("t_end = 5.0", "t_end = 0.0"), "integrator.t_end", "> 0"),
    "dt_gt_t_end": (edit("dt = 0.25", "dt = 6.0"), "integrator.dt", "<= t_end"),
    "string_for_number": (edit("young = 2.0e11", 'young = "2e11"'), "materials.steel.young",
                          "expected float, got string"),
    "bool_for_number": (edit("density = 7800.0", "density = true"),
                        "materials.steel.density", "expected float, got bool"),
    "infinite": (edit("density = 7800.0", "density = inf"), "materials.steel.density", "finite"),
    "missing_required": (edit("height = 0.1\n", ""), "bodies.beam.height",
                         "missing required key"),
    "missing_section": (MINIMAL.split("[integrator]")[0], "integrator",
                        r"missing required section \[integrator\]"),
    "missing_law": (edit('law = "hooke"\n', ""), "materials.steel.law", "missing required"),
    "unknown_law": (edit('law = "hooke"', 'law = "rubber"'), "materials.steel.law",
                    "one of 'hooke'"),
    "duplicate_probe": (FULL + '\n[[probes]]\nname = "tip"\nbody = "beam"\nnode = 0\n',
                        "probes.1.name", "duplicate name 'tip'"),
    "node_out_of_range": (edit('body = "beam"\nnode = 0', 'body = "beam"\nnode = 11'),
                          "constraints.0.node", "out of range"),
    "negative_node_out_of_range": (edit('node = "last"\nforce', 'node = -12\nforce'),
                                   "loads.0.node", "out of range"),
    "bad_node_string": (edit('node = "last"\nforce', 'node = "middle"\nforce'),
                        "loads.0.node", "unknown node set .middle."),
    "rho_infinity_static": (edit("dt = 0.25", "dt = 0.25\nrho_infinity = 0.5"),
                            "integrator.rho_infinity",
                            "not allowed for method = 'static' \\(only for method = 'ts_alpha'\\)"),
    "t0_with_constant": (edit('ramp = "cosine"', 'ramp = "constant"'), "loads.0.t0",
                         "not allowed when ramp = 'constant'"),
    "t0_missing": (edit("t0 = 4.0\n", ""), "loads.0.t0", "required when ramp = 'cosine'"),
    "bad_ramp": (edit('ramp = "cosine"', 'ramp = "cubic"'), "loads.0.ramp", "one of"),
    "bad_name": (edit('name = "cantilever_static"', 'name = "my scene"'), "scene.name",
                 "identifier"),
    "every_zero": (edit("every = 1", "every = 0"), "output.every", ">= 1"),
    "petsc_option_dash": (edit("ksp_monitor = true", '"-ksp_monitor" = true'),
                          "integrator.petsc_options.-ksp_monitor", "leading '-'"),
    "no_bodies": (MINIMAL.split("[bodies.beam]")[0] + "[bodies]\n[integrator]\nmethod='static'\n"
                  "t_end=1\ndt=1\n", "bodies", "at least one"),
    "no_materials": ("\n".join(line for line in MINIMAL.splitlines()
                               if line not in ('[materials.steel]', 'law = "hooke"',
                                               'density = 7800', 'young = 2e11')),
                     "materials", "missing required section"),
    "constraints_not_array": (edit("[[constraints]]", "[constraints]"), "constraints",
                              "expected an array"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_scene_names_the_key(case):
    text, key, pattern = MALFORMED[case]
    with pytest.raises(SceneError) as info:
        parse_scene(text)
    err = info.value
    assert err.key == key
    message = str(err)
    assert message.startswith(f"scene error at '{key}': ")
    assert re.search(pattern, message), message


def test_error_message_format():
    with pytest.raises(SceneError) as info:
        parse_scene(edit("density = 7800.0", "density = -1.0"))
    assert str(info.value) == "scene error at 'materials.steel.density': must be > 0 (got -1.0)"
    assert isinstance(info.value, ValueError)


def test_empty_materials_table_rejected():
    text = MINIMAL.replace('[materials.steel]\nlaw = "hooke"\ndensity = 7800\nyoung = 2e11\n',
                           "[materials]\n")
    with pytest.raises(SceneError) as info:
        parse_scene(text)
    assert info.value.key == "materials" and "at least one" in str(info.value)


# ---------------------------------------------------------------- docs
def schema_paths():
    """Every documented key path, e.g. ``bodies.<name>.length``."""
    prefix = {"table": "{}", "map": "{}.<name>", "array": "{}.<i>"}
    for sec in SECTIONS:
        base = prefix[sec.shape].format(sec.key)
        fields = list(sec.table.fields)
        for var in sec.table.variants.values():
            fields += var.fields
        for f in fields:
            yield f"{base}.{f.key}"


def test_docs_cover_every_schema_key():
    text = DOCS.read_text()
    missing = [p for p in schema_paths() if f"`{p}`" not in text]
    assert not missing, f"docs/scene.md lacks {missing}; regenerate it"
    for sec in SECTIONS:
        for value in sec.table.variants:
            assert f'{sec.table.discriminator} = "{value}"' in text


def test_docs_are_up_to_date():
    assert DOCS.read_text() == scene_docs.render(), \
        "docs/scene.md is stale: python -m ancf_petsc.scene.docs > docs/scene.md"


def test_docs_example_parses():
    scene = parse_scene(scene_docs.EXAMPLE)
    assert scene.data["probes"][0]["quantity"] == "displacement"
