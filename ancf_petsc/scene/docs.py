"""Render the scene schema as Markdown (the source of ``docs/scene.md``).

Regenerate the documentation after changing the ``schema`` package::

    python -m ancf_petsc.scene.docs > docs/scene.md
"""

from __future__ import annotations

import json

from .schema import SECTIONS
from .spec import OPTIONAL, REQUIRED, Computed, Field, Section, Table

EXAMPLE = '''\
[scene]
name = "cantilever_static"
description = "Clamped 3D ANCF beam under a tip force ramped with eq. 23"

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

[integrator]
method = "static"
t_end = 5.0
dt = 0.25

[[probes]]
name = "tip"
body = "beam"
node = "last"
quantity = "displacement"
'''

INTRO = f"""\
# Scene files

A scene is a [TOML](https://toml.io) file that declares everything a run needs:
materials, bodies, constraints, loads, gravity, the integrator, probes and the
output file. Nothing that a scene does not declare is computed.

This page is generated from the schema (`ancf_petsc/scene/schema/`) by
`python -m ancf_petsc.scene.docs > docs/scene.md`; a test keeps the two in step.

## Example

```toml
{EXAMPLE}```

## General rules

- Units are SI (m, kg, s, N, Pa); the unit of each key is listed below.
- Every key is checked before any computation: unknown keys (with a suggestion
  for the closest valid key), missing required keys, wrong types, non-physical
  values, references to undefined materials or bodies, node indices out of
  range and duplicate probe names are rejected with a message naming the key,
  e.g. `scene error at 'materials.steel.density': must be > 0 (got -1.0)`.
- Keys are named by dotted paths; entries of arrays of tables (`[[loads]]`) by
  their 0-based position: `loads.0.force`.
- Where a float is expected an integer is accepted; booleans are never numbers.
  Floats must be finite.
- Names of materials, bodies and probes are identifiers: letters, digits, `_`
  and `-`.
- Node references are 0-based indices (a `beam3d` body with n elements has
  n + 1 nodes), negative indices count from the end as in Python, or the
  strings `"first"` and `"last"`.
- A key that the selected `law` / `element` / `type` / `method` does not define
  is rejected, not ignored (e.g. `rho_infinity` with `method = "static"`, `t0`
  with `ramp = "constant"`).

## Overrides

`ancf-petsc run SCENE.toml --set key.path=value` changes any value before
validation, e.g. `--set integrator.method=ts_alpha`, `--set bodies.beam.elements=20`,
`--set loads.0.force=[0,0,-1e4]`, `--set integrator.petsc_options.ksp_type=preonly`.
The value is read as a TOML value, and as a plain string if it is not one (so
quotes around strings are optional). Integer path segments index arrays of
tables; missing tables are created. The overrides are appended to the scene
text stored in the result file as a trailing comment block.
"""


def _path(sec: Section) -> str:
    return {"table": sec.key, "map": f"{sec.key}.<name>", "array": f"{sec.key}.<i>"}[sec.shape]


def _header(sec: Section) -> str:
    return {"table": f"[{sec.key}]", "map": f"[{sec.key}.<name>]",
            "array": f"[[{sec.key}]]"}[sec.shape]


def _default(f: Field) -> str:
    if f.default is REQUIRED:
        return "required"
    if f.default is OPTIONAL:
        return "optional (`None` if omitted)"
    if isinstance(f.default, Computed):
        return f"`\"{f.default.doc}\"`"
    return f"`{json.dumps(f.default).replace('Infinity', 'inf')}`"  # TOML spells it inf


def _meaning(f: Field, table: Table) -> str:
    text = f.doc
    if f.key == table.discriminator:
        text += " One of " + ", ".join(f'`"{v}"`' for v in table.variants) + "."
    if f.check is not None:
        text += f" Must be {f.check.doc}."
    if f.ref is not None:
        text += f" Must name an entry of `[{f.ref}]`."
    if f.unique:
        text += " Unique."
    return text


def _rows(fields, table: Table, prefix: str) -> list[str]:
    rows = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for f in fields:
        rows.append(f"| `{prefix}.{f.key}` | {f.kind.name.replace('|', '&#124;')} | "
                    f"{f.unit or '-'} | {_default(f)} | {_meaning(f, table)} |")
    return rows


def _rules(rules) -> list[str]:
    return [f"- Rule: {r.doc}." for r in rules]


def render() -> str:
    """The Markdown reference of every section, key and variant."""
    out = [INTRO]
    for sec in SECTIONS:
        absent = {"error": "required", "defaults": "optional (defaults if omitted)",
                  "omit": "optional (left out of the data if omitted)", "empty": "optional (empty if omitted)"}
        out += [f"## `{_header(sec)}`", "", f"{sec.doc} Section: {absent[sec.if_absent]}.", ""]
        prefix = _path(sec)
        out += _rows(sec.table.fields, sec.table, prefix) + [""]
        out += _rules(sec.table.rules) + ([""] if sec.table.rules else [])
        for value, var in sec.table.variants.items():
            out += [f"### `{sec.table.discriminator} = \"{value}\"`", "", var.doc, ""]
            if var.fields:
                out += _rows(var.fields, sec.table, prefix) + [""]
            else:
                out += ["No further keys.", ""]
            out += _rules(var.rules) + ([""] if var.rules else [])
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(render(), end="")
