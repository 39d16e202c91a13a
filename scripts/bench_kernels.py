#!/usr/bin/env python
"""Benchmark of the kernels (elastic3d, elastic2d, viscous3d, viscous2d, pressure) on one core.

Best-of-N wall time per element and per quadrature point of the internal force and its tangent
on a 10⁴-element mesh with a small random deformation (and random rates for the viscous laws):

    beam3d  straight 1 m beam, 0.1 × 0.1 section: Hooke for several rules (headline (5, 3, 1)),
            the four hyperelastic laws and the Navier–Stokes / Kelvin–Voigt damping at (5, 3, 1)
    beam2d  straight 1 m beam, 0.1 × 0.1 section: plane-stress Hooke for several rules
            (headline (5, 3)), plane-strain Hooke and the planar damping laws at (5, 3)
    plate   curved 11R22.5 tire carcass (`plate_meshes.tire`): Hooke for several rules
            (headline (4, 4, 2) = 32 points), the hyperelastic and damping laws at (4, 4, 2),
            and the follower pressure load on the inner face (5 × 5 face rule)

"tangent" is `internal_tangents` (K = ∂Q/∂e), for the damping laws `viscous_tangents`
(both ∂Q_v/∂e and ∂Q_v/∂ė in one call). Prints one table per family, then as the LAST line a
JSON record

    {"beam3d": {"hooke": {"force_us": …, "tangent_us": …, "force_ns_per_point": …,
                          "tangent_ns_per_point": …, "points": …, "rules": {"5x3x1": {…}, …}},
                "neo_hookean_isochoric": {…}, …, "navier_stokes": {…}, "kelvin_voigt": {…}},
     "beam2d": {"hooke": {…}, …}, "plate": {"hooke": {…}, …, "pressure": {…}},
     "assembly_10k_ms": …, "assembly_10k": {…}}

(times per element in µs at the family's headline rule, per point in ns), and
``assembly_10k_ms``: one full assembly (residual vector + tangent matrix through the PETSc
layer: gather, kernels, ghost summation, MatSetValuesCOO) of a 10⁴-element clamped beam3d at
the scene default rule (5, 3, 3), serial.

Reference (the issue's aim): a C++ peer's 48-dof ANCF shell takes 3.6 µs per element for the
internal force and 98 µs for its tangent at 32 points (≈ 110 ns and 3 µs per point).

Usage: python scripts/bench_kernels.py [--elements N] [--repeat R] [--quick]
(--quick: 10³ elements, 2 repeats, also for the assembly; a smoke test, not a measurement).
"""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

try:                                   # run from a source checkout without installing
    import ancf_petsc  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ancf_petsc.elements import beam2d, beam3d, plate, plate_meshes  # noqa: E402
from ancf_petsc.kernels import elastic2d, elastic3d, viscous2d, viscous3d  # noqa: E402
from ancf_petsc.loads import pressure  # noqa: E402
from ancf_petsc.materials import laws, mooney_rivlin, neo_hookean  # noqa: E402
from ancf_petsc.materials.hooke import lame  # noqa: E402
from ancf_petsc.materials.plane import plane_params  # noqa: E402
from ancf_petsc.materials.kelvin_voigt import kelvin_voigt_params  # noqa: E402
from ancf_petsc.materials.navier_stokes import navier_stokes_params  # noqa: E402

BEAM3D_RULES = [(3, 2, 2), (5, 2, 2), (5, 3, 1), (5, 3, 3)]
BEAM3D_HEADLINE = (5, 3, 1)
BEAM2D_RULES = [(3, 2), (5, 2), (5, 3), (7, 3)]
BEAM2D_HEADLINE = (5, 3)
PLATE_RULES = [(3, 3, 2), (4, 4, 2), (5, 5, 2), (5, 5, 3)]
PLATE_HEADLINE = (4, 4, 2)
PRESSURE_RULE = (5, 5)
PEER_SHELL = {"force_us": 3.6, "tangent_us": 98.0, "points": 32}    # the C++ peer (issue)

# Material data: steel for the beams, rubber (Table 1 of the paper) for the hyperelastic laws.
STEEL = (2.0e11, 0.3)
MU10, MU01, K_PENALTY = 0.8e6, 0.2e6, 1.0e9
HYPERELASTIC_LAWS = {
    "neo_hookean_isochoric": (laws.code("neo_hookean", "isochoric"),
                              neo_hookean.params(2.0 * (MU10 + MU01), K_PENALTY)),
    "neo_hookean_paper": (laws.code("neo_hookean", "paper"),
                          neo_hookean.params(2.0 * (MU10 + MU01), K_PENALTY)),
    "mooney_rivlin_isochoric": (laws.code("mooney_rivlin", "isochoric"),
                                mooney_rivlin.params(MU10, MU01, K_PENALTY)),
    "mooney_rivlin_paper": (laws.code("mooney_rivlin", "paper"),
                            mooney_rivlin.params(MU10, MU01, K_PENALTY)),
}
VISCOUS_LAWS = {
    "navier_stokes": (laws.DAMPING["navier_stokes"].code, navier_stokes_params(1.0e3, 0.0)),
    "kelvin_voigt": (laws.DAMPING["kelvin_voigt"].code, kelvin_voigt_params(*STEEL, 3e-5, 1e-5)),
}


# --------------------------------------------------------------------------- timing helpers

def best_time(fn, repeat, budget=2.0):
    """Best wall time (s) of fn() after one warm-up (JIT) call: `repeat` timed calls, but only
    3 (2 if repeat < 3) when `repeat` of them would take longer than about `budget` seconds."""
    fn()
    t0 = time.perf_counter()
    fn()
    best = time.perf_counter() - t0
    n_more = int(min(repeat - 1, max(2, budget / max(best, 1e-9))))
    for _ in range(n_more):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def rule_name(rule):
    return "x".join(map(str, rule))


def entry(t_f, t_k, ne, nq, rule):
    """One law record: per element (µs) and per point (ns) force and tangent times."""
    return {"force_us": 1e6 * t_f / ne, "tangent_us": 1e6 * t_k / ne,
            "force_ns_per_point": 1e9 * t_f / (ne * nq),
            "tangent_ns_per_point": 1e9 * t_k / (ne * nq),
            "points": int(nq), "rule": rule_name(rule), "elements": int(ne)}


def perturbed(nodes, dim, amplitude, seed=0):
    """Node vectors (n_vectors, dim) of nodes plus a uniform-normal perturbation."""
    rng = np.random.default_rng(seed)
    e_nv = nodes.reshape(-1, dim).copy()
    return e_nv + amplitude * rng.standard_normal(e_nv.shape)


def rates(e_nv, seed=1):
    """Random node-vector rates of the shape of e_nv (for the damping laws)."""
    return np.random.default_rng(seed).standard_normal(e_nv.shape)


# --------------------------------------------------------------------------- problems
# A problem is (e_nv, conn_nv, G, wdet) for the given rule; the perturbation is 10⁻³ of the
# smallest element dimension so that det J stays positive (needed by the hyperelastic laws).

def beam3d_problem(n_elements, rule, seed=0):
    """Straight 1 m beam, 0.1 × 0.1 section, perturbed by 10⁻³ · element length."""
    nodes, conn = beam3d.straight_mesh(1.0, n_elements)
    e0_el = beam3d.element_vectors(nodes, conn)
    G, wdet = beam3d.reference_data(e0_el, beam3d.element_lengths(nodes, conn),
                                    width=0.1, height=0.1, rule=rule)
    amp = 1e-3 * min(1.0 / n_elements, 0.1)
    return perturbed(nodes, 3, amp, seed), beam3d.node_vector_connectivity(conn), G, wdet


def beam2d_problem(n_elements, rule, seed=0):
    """Straight 1 m beam, height 0.1, width 0.1, perturbed by 10⁻³ · element length."""
    nodes, conn = beam2d.straight_mesh(1.0, n_elements)
    e0_el = beam2d.element_vectors(nodes, conn)
    G, wdet = beam2d.reference_data(e0_el, beam2d.element_lengths(nodes, conn),
                                    width=0.1, height=0.1, rule=rule)
    amp = 1e-3 * min(1.0 / n_elements, 0.1)
    return perturbed(nodes, 2, amp, seed), beam2d.node_vector_connectivity(conn), G, wdet


def tire_mesh(n_elements):
    """11R22.5 carcass, 15 mm thick, n_circ ≈ 4 n_cross -> (nodes, conn, sizes, thickness)."""
    n_cross = max(2, int(round(np.sqrt(n_elements / 4.0))))
    n_circ = max(3, int(round(n_elements / n_cross)))
    return plate_meshes.tire(0.279, 1.054, 0.5715, n_circ, n_cross, 0.015)


def plate_problem(mesh, rule, seed=0):
    """Tire-carcass plate problem, perturbed by 10⁻³ · min(a, b, t)."""
    nodes, conn, sizes, t = mesh
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t, rule)
    amp = 1e-3 * min(sizes.min(), t)
    return perturbed(nodes, 3, amp, seed), plate.node_vector_connectivity(conn), G, wdet


# --------------------------------------------------------------------------- kernel benches

def bench_law(problem, kernels, law, params, rule, repeat):
    """Force and tangent (`kernels` = elastic3d or elastic2d) of one elastic law."""
    e_nv, cnv, G, wdet = problem
    ne, nq, na, dim = G.shape
    Q = np.empty((ne, na, dim))
    K = np.empty((ne, dim * na, dim * na))
    t_f = best_time(lambda: kernels.internal_forces(e_nv, cnv, G, wdet, law, params, Q), repeat)
    t_k = best_time(lambda: kernels.internal_tangents(e_nv, cnv, G, wdet, law, params, K), repeat)
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(K))):
        raise RuntimeError(f"non-finite kernel output (law {law}): bad benchmark state")
    return entry(t_f, t_k, ne, nq, rule)


def bench_viscous(problem, kernels, damping_law, params, rule, repeat):
    """viscous_forces and viscous_tangents (∂Q_v/∂e and ∂Q_v/∂ė) of one damping law."""
    e_nv, cnv, G, wdet = problem
    ne, nq, na, dim = G.shape
    ed_nv = rates(e_nv)
    Q = np.empty((ne, na, dim))
    K_de = np.empty((ne, dim * na, dim * na))
    K_ded = np.empty_like(K_de)
    t_f = best_time(lambda: kernels.viscous_forces(e_nv, ed_nv, cnv, G, wdet, damping_law, params, Q),
                    repeat)
    t_k = best_time(lambda: kernels.viscous_tangents(e_nv, ed_nv, cnv, G, wdet, damping_law, params,
                                                     K_de, K_ded), repeat)
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(K_de)) and np.all(np.isfinite(K_ded))):
        raise RuntimeError(f"non-finite viscous kernel output (damping law {damping_law})")
    return entry(t_f, t_k, ne, nq, rule)


def bench_rules(make_problem, kernels, law, params, rules, headline, repeat):
    """Hooke record over several rules: the headline rule's fields + the "rules" table
    (rule name -> points, force/tangent µs per element and ns per point)."""
    table = {}
    for rule in rules:
        table[rule_name(rule)] = bench_law(make_problem(rule), kernels, law, params, rule, repeat)
    record = dict(table[rule_name(headline)])
    for rec in table.values():
        del rec["rule"], rec["elements"]
    record["rules"] = table
    return record


def bench_pressure(mesh, repeat, rule=PRESSURE_RULE, p=2.0e5):
    """Follower pressure on the inner face: pressure_forces and pressure_tangents."""
    nodes, conn, sizes, t = mesh
    e_nv = perturbed(nodes, 3, 1e-3 * min(sizes.min(), t))
    cnv = plate.node_vector_connectivity(conn)
    S, dSu, dSv, w = pressure.face_data(sizes, t, "inner", rule)
    ne, na = cnv.shape
    Q = np.empty((ne, na, 3))
    K = np.empty((ne, 3 * na, 3 * na))
    t_f = best_time(lambda: pressure.pressure_forces(e_nv, cnv, S, dSu, dSv, w, p, 1.0, Q), repeat)
    t_k = best_time(lambda: pressure.pressure_tangents(e_nv, cnv, S, dSu, dSv, w, p, 1.0, K),
                    repeat)
    return entry(t_f, t_k, ne, w.size, rule)


# --------------------------------------------------------------------------- families

def bench_beam3d(n_elements=10000, repeat=7):
    """-> {"beam3d": {...}}: Hooke over BEAM3D_RULES, other laws at BEAM3D_HEADLINE."""
    fam = {"hooke": bench_rules(lambda r: beam3d_problem(n_elements, r), elastic3d,
                                laws.HOOKE, np.array(lame(*STEEL)), BEAM3D_RULES,
                                BEAM3D_HEADLINE, repeat)}
    prob = beam3d_problem(n_elements, BEAM3D_HEADLINE)
    for name, (law, params) in HYPERELASTIC_LAWS.items():
        fam[name] = bench_law(prob, elastic3d, law, params, BEAM3D_HEADLINE, repeat)
    for name, (damping, params) in VISCOUS_LAWS.items():
        fam[name] = bench_viscous(prob, viscous3d, damping, params, BEAM3D_HEADLINE, repeat)
    return {"beam3d": fam}


def bench_beam2d(n_elements=10000, repeat=7):
    """-> {"beam2d": {...}}: plane-stress Hooke over BEAM2D_RULES; plane-strain Hooke, the
    hyperelastic laws (plane strain; the codes of the 3D laws) and the planar damping laws
    at BEAM2D_HEADLINE."""
    lame3 = lame(*STEEL)
    fam = {"hooke": bench_rules(lambda r: beam2d_problem(n_elements, r), elastic2d, laws.HOOKE,
                                plane_params(lame3, "stress"), BEAM2D_RULES, BEAM2D_HEADLINE,
                                repeat)}
    prob = beam2d_problem(n_elements, BEAM2D_HEADLINE)
    fam["hooke_plane_strain"] = bench_law(prob, elastic2d, laws.HOOKE,
                                          plane_params(lame3, "strain"), BEAM2D_HEADLINE, repeat)
    for name, (law, hparams) in HYPERELASTIC_LAWS.items():
        fam[name] = bench_law(prob, elastic2d, law, hparams, BEAM2D_HEADLINE, repeat)
    for name, (damping, vparams) in VISCOUS_LAWS.items():
        fam[name] = bench_viscous(prob, viscous2d, damping, vparams, BEAM2D_HEADLINE, repeat)
    return {"beam2d": fam}


def bench_plate(n_elements=10000, repeat=7):
    """-> {"plate": {...}}: Hooke over PLATE_RULES, the hyperelastic and damping laws at
    PLATE_HEADLINE, and the pressure load, on a tire carcass of ≈ n_elements elements."""
    mesh = tire_mesh(n_elements)
    fam = {"hooke": bench_rules(lambda r: plate_problem(mesh, r), elastic3d, laws.HOOKE,
                                np.array(lame(*STEEL)), PLATE_RULES, PLATE_HEADLINE, repeat)}
    prob = plate_problem(mesh, PLATE_HEADLINE)
    for name, (law, params) in HYPERELASTIC_LAWS.items():
        fam[name] = bench_law(prob, elastic3d, law, params, PLATE_HEADLINE, repeat)
    for name, (damping, params) in VISCOUS_LAWS.items():
        fam[name] = bench_viscous(prob, viscous3d, damping, params, PLATE_HEADLINE, repeat)
    del prob
    fam["pressure"] = bench_pressure(mesh, repeat)
    return {"plate": fam}


ASSEMBLY_SCENE = """
[scene]
name = "bench"
[materials.steel]
law = "hooke"
density = 7800.0
young = 2.0e11
poisson = 0.3
[bodies.beam]
element = "beam3d"
material = "steel"
length = 100.0
width = 0.1
height = 0.1
elements = {n}
[[constraints]]
type = "clamp"
body = "beam"
node = 0
[integrator]
method = "static"
t_end = 1.0
dt = 1.0
"""


def bench_assembly(n_elements=10000, repeat=5):
    """Wall time (ms) of one residual and one tangent assembly of an n-element beam."""
    import petsc4py
    petsc4py.init()
    from petsc4py import PETSc

    from ancf_petsc.scene import parse_scene
    from ancf_petsc.scene.builder import build_model

    m = build_model(parse_scene(ASSEMBLY_SCENE.format(n=n_elements)), PETSc.COMM_SELF)
    x, _ = m.initial_state()
    rng = np.random.default_rng(0)
    x.setArray(x.getArray() + 1e-3 * rng.standard_normal(x.getLocalSize()))
    f, J = m.create_vec(), m.create_mat()
    t_res = best_time(lambda: m.residual(0.0, x, None, f), repeat)
    t_jac = best_time(lambda: m.jacobian(0.0, x, None, 0.0, 0.0, J), repeat)
    return {"residual_ms": 1e3 * t_res, "jacobian_ms": 1e3 * t_jac,
            "total_ms": 1e3 * (t_res + t_jac), "elements": n_elements, "rule": "5x3x3"}


# --------------------------------------------------------------------------- output

def print_family(name, fam):
    """Readable table of one family: the Hooke rules, then every law at the headline rule."""
    head = f"{'':>24} {'rule':>7} {'nq':>4} {'force µs/el':>12} {'ns/pt':>8} " \
           f"{'tangent µs/el':>14} {'ns/pt':>9}"

    def row(label, rule, r):
        print(f"{label:>24} {rule:>7} {r['points']:>4} {r['force_us']:>12.3f} "
              f"{r['force_ns_per_point']:>8.1f} {r['tangent_us']:>14.3f} "
              f"{r['tangent_ns_per_point']:>9.1f}")

    print(f"\n{name}, {fam['hooke']['elements']} elements, one core, best of N")
    print(head)
    for rule, r in fam["hooke"]["rules"].items():
        row("hooke", rule, r)
    for law, r in fam.items():
        if law != "hooke":
            row(law, r["rule"], r)


def print_peer(fam):
    """The plate Hooke headline against the C++ peer's 48-dof shell (issue)."""
    h = fam["hooke"]
    print(f"plate/hooke at {h['points']} points vs C++ peer shell ({PEER_SHELL['points']} points): "
          f"force {h['force_us']:.2f} / {PEER_SHELL['force_us']} µs "
          f"(x{h['force_us'] / PEER_SHELL['force_us']:.2f}), "
          f"tangent {h['tangent_us']:.1f} / {PEER_SHELL['tangent_us']} µs "
          f"(x{h['tangent_us'] / PEER_SHELL['tangent_us']:.2f})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=None, help="mesh size (default 10^4)")
    parser.add_argument("--repeat", type=int, default=None, help="max timed calls (default 7)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 10^3 elements, 2 repeats (assembly too)")
    args = parser.parse_args(argv)
    n = args.elements or (1000 if args.quick else 10000)
    repeat = max(2, args.repeat or (2 if args.quick else 7))
    t_start = time.perf_counter()

    record = {}
    for bench, name in ((bench_beam3d, "beam3d"), (bench_beam2d, "beam2d"),
                        (bench_plate, "plate")):
        record.update(bench(n, repeat))
        print_family(name, record[name])
    print_peer(record["plate"])

    n_asm = 1000 if args.quick else 10000
    asm = bench_assembly(n_asm, repeat if args.quick else 5)
    print(f"\nassembly of {n_asm} beam3d elements (rule 5x3x3, serial): residual "
          f"{asm['residual_ms']:.2f} ms, tangent {asm['jacobian_ms']:.2f} ms, "
          f"total {asm['total_ms']:.2f} ms")
    record["assembly_10k_ms"] = asm["total_ms"]
    record["assembly_10k"] = asm
    print(f"total benchmark time {time.perf_counter() - t_start:.1f} s")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
