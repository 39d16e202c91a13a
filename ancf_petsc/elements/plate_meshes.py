"""Structured ANCF plate meshes with consistent reference coordinates e0 (DESIGN §4, §8.3).

Every generator describes the reference shell as X(x, y, z) = X_m(x, y) + z n(x, y) over global
parametric coordinates (x, y) that are linear in the element coordinates (element (i, j) covers
[x_i, x_i + a] × [y_j, y_j + b]), and sets at node k

    r = X_m,   r_x = ∂X_m/∂x,   r_y = ∂X_m/∂y,   r_z = n = (r_x × r_y)/|r_x × r_y|,

so that neighbouring elements see the same gradients at a shared node and r_x × r_y · r_z > 0
(det J0 > 0 on the mid-surface). The reference state is stress-free by construction (J = J0 J0⁻¹
= I), and any rigid motion of e0 gives zero strain.

Each returns (nodes_e0 (n_nodes, 4, 3), conn (ne, 4) int64, sizes (ne, 2), thickness), with the
element nodes in the order (0, 0), (a, 0), (a, b), (0, b) of `plate`, element index i + n_x j
(x fastest) and node index i + n_x^nodes j. All work is vectorized over the node grid.
"""

import numpy as np

from .quadrature import gauss_legendre

__all__ = ["PlateGrid", "flat_rectangle", "flat_rectangle_grid", "cylinder", "cylinder_grid",
           "tire", "tire_grid", "tire_profile"]


def _check_counts(*counts):
    for n in counts:
        if int(n) != n or n < 1:
            raise ValueError(f"element counts must be positive integers, got {n}")


class PlateGrid:
    """A structured nx × ny plate mesh, generated for any node or element ids: nothing of
    the whole mesh is stored, so each MPI rank generates only what its elements need
    (:mod:`ancf_petsc.scene.meshing`).

    Element (i, j) has index i + nx j, node (i, j) index i + n_x^nodes j (x fastest);
    ``periodic_x`` closes the x direction (nx node columns, the last element shares the first
    column). ``fields(i, j)`` gives the mid-surface position X_m and tangents ∂X_m/∂x, ∂X_m/∂y
    (each (k, 3)) at node grid indices i, j; ``a``, ``b`` are the (uniform) element sizes.
    """

    def __init__(self, nx, ny, periodic_x, fields, a, b):
        self.nx, self.ny, self.periodic_x = int(nx), int(ny), bool(periodic_x)
        self.nx_nodes = self.nx if periodic_x else self.nx + 1
        self.fields, self.a, self.b = fields, float(a), float(b)

    @property
    def n_nodes(self) -> int:
        return self.nx_nodes * (self.ny + 1)

    @property
    def n_elements(self) -> int:
        return self.nx * self.ny

    def element_nodes(self, els) -> np.ndarray:
        """conn rows (k, 4) int64 of elements ``els``: nodes (0,0), (a,0), (a,b), (0,b)."""
        els = np.asarray(els, dtype=np.int64).reshape(-1)
        i, j = els % self.nx, els // self.nx
        n = self.nx_nodes
        ip = (i + 1) % n
        return np.ascontiguousarray(np.stack([i + n * j, ip + n * j, ip + n * (j + 1),
                                              i + n * (j + 1)], axis=1), dtype=np.int64)

    def node_vectors(self, nodes) -> np.ndarray:
        """e0 (k, 4, 3) of nodes ``nodes``: [r, r_x, r_y, r_z] (module docstring)."""
        nodes = np.asarray(nodes, dtype=np.int64).reshape(-1)
        return _assemble_nodes(*self.fields(nodes % self.nx_nodes, nodes // self.nx_nodes))

    def whole(self, thickness):
        """(nodes_e0, conn, sizes, thickness) of the whole mesh (the generators' return)."""
        conn = self.element_nodes(np.arange(self.n_elements))
        return (self.node_vectors(np.arange(self.n_nodes)), conn,
                _sizes(conn.shape[0], self.a, self.b), float(thickness))


def _assemble_nodes(X, Xx, Xy):
    """nodes (n, 4, 3) from mid-surface position and tangents on the node grid (…, 3)."""
    X, Xx, Xy = (np.asarray(v, dtype=np.float64).reshape(-1, 3) for v in (X, Xx, Xy))
    n = np.cross(Xx, Xy)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.ascontiguousarray(np.stack([X, Xx, Xy, n], axis=1))


def _sizes(ne, a, b):
    sizes = np.empty((ne, 2))
    sizes[:, 0] = a
    sizes[:, 1] = b
    return sizes


def _constant(i, v):
    return np.broadcast_to(np.asarray(v, dtype=np.float64), (len(i), 3))


def flat_rectangle_grid(Lx, Ly, nx, ny, origin=(0.0, 0.0, 0.0)) -> PlateGrid:
    """The :class:`PlateGrid` of :func:`flat_rectangle`."""
    _check_counts(nx, ny)
    xs = np.linspace(0.0, float(Lx), nx + 1)
    ys = np.linspace(0.0, float(Ly), ny + 1)
    origin = np.asarray(origin, dtype=np.float64)

    def fields(i, j):
        X = np.zeros((len(i), 3))
        X[:, 0], X[:, 1] = xs[i], ys[j]
        return X + origin, _constant(i, [1.0, 0.0, 0.0]), _constant(i, [0.0, 1.0, 0.0])
    return PlateGrid(nx, ny, False, fields, Lx / nx, Ly / ny)


def flat_rectangle(Lx, Ly, nx, ny, thickness, origin=(0.0, 0.0, 0.0)):
    """Flat Lx × Ly plate in the global xy-plane (normal +z) with nx × ny elements.

    Parametric coordinates are the global x, y: r_x = (1,0,0), r_y = (0,1,0), r_z = (0,0,1).
    """
    return flat_rectangle_grid(Lx, Ly, nx, ny, origin).whole(thickness)


def cylinder_grid(radius, length, n_circ, n_axial) -> PlateGrid:
    """The :class:`PlateGrid` of :func:`cylinder`."""
    _check_counts(n_circ, n_axial)
    if n_circ < 3:
        raise ValueError("a closed cylinder needs n_circ >= 3")
    R, L = float(radius), float(length)
    th = 2.0 * np.pi * np.arange(n_circ) / n_circ
    ys = np.linspace(0.0, L, n_axial + 1)
    cos, sin = np.cos(th), np.sin(th)

    def fields(i, j):
        c, s = cos[i], sin[i]
        zero = np.zeros(len(i))
        return (np.stack([R * c, R * s, ys[j]], axis=-1), np.stack([-s, c, zero], axis=-1),
                _constant(i, [0.0, 0.0, 1.0]))
    return PlateGrid(n_circ, n_axial, True, fields, 2.0 * np.pi * R / n_circ, L / n_axial)


def cylinder(radius, length, n_circ, n_axial, thickness):
    """Open-ended circular cylinder, axis = global z, mid-surface radius R, z ∈ [0, L].

    x = R θ is the circumferential arc length (closed: n_circ node columns, the last element
    shares the first column), y = axial coordinate. r_x = (−sin θ, cos θ, 0), r_y = (0, 0, 1),
    r_z = outward unit normal (cos θ, sin θ, 0); sizes a = 2πR/n_circ, b = L/n_axial.
    """
    return cylinder_grid(radius, length, n_circ, n_axial).whole(thickness)


def tire_profile(section_width, outer_diameter, rim_diameter, bead_width=None):
    """Meridian cross-section of `tire`: an elliptic arc in the (ρ, w) plane (ρ = distance from
    the axle, w = axial coordinate), ρ(ψ) = ρ_c + A_ρ cos ψ, w(ψ) = A_w sin ψ, ψ ∈ [−ψ_b, ψ_b].

    The arc passes through the crown (R_o = outer_diameter/2, w = 0) at ψ = 0, reaches the
    maximum section width 2A_w = section_width at ψ = ±π/2 (ρ = ρ_c), and ends at the beads
    (ρ_b = rim_diameter/2, w = ±bead_width/2) with ψ_b ∈ (π/2, π). bead_width (the rim width)
    defaults to 0.75·section_width (11R22.5: rim 8.25 in ≈ 0.75 × 279 mm).
    Returns a dict with rho_c, a_rho, a_w, psi_b.
    """
    W, Ro, rb = float(section_width), 0.5 * float(outer_diameter), 0.5 * float(rim_diameter)
    wb = 0.75 * W if bead_width is None else float(bead_width)
    if not (0.0 < rb < Ro) or W <= 0.0:
        raise ValueError("need 0 < rim_diameter < outer_diameter and section_width > 0")
    if not (0.0 < wb < W):
        raise ValueError("need 0 < bead_width < section_width")
    a_w = 0.5 * W
    beta = 0.5 * wb / a_w                      # sin ψ_b
    cos_b = -np.sqrt(1.0 - beta * beta)        # ψ_b beyond the maximum width
    a_rho = (Ro - rb) / (1.0 - cos_b)
    return {"rho_c": Ro - a_rho, "a_rho": a_rho, "a_w": a_w, "psi_b": np.pi - np.arcsin(beta)}


def tire(section_width, outer_diameter, rim_diameter, n_circ, n_cross, thickness,
         bead_width=None):
    """Tire carcass: the `tire_profile` arc revolved about the axle (global y axis).

    Closed circumferentially (n_circ node columns), open from bead (w < 0, node row 0) to bead
    (w > 0, last row). With e_ρ(φ) = (cos φ, 0, −sin φ) (right-handed rotation about +y):
    X_m = ρ(ψ) e_ρ + w(ψ) e_y. Parametric coordinates are linear in (φ, ψ):
    x = R̄ φ with R̄ the arc-length mean radius of the profile, y = c (ψ + ψ_b) with
    c = L_s/(2ψ_b) (L_s = profile length), so a = 2πR̄/n_circ, b = L_s/n_cross (uniform sizes),
    r_x = (ρ/R̄) e_φ, r_y = (ρ'(ψ) e_ρ + w'(ψ) e_y)/c, r_z = outward unit normal (away from the
    air cavity): the inner face is z = −t/2. Nodes lie on the exact profile, so the
    mid-surface has bead radius rim_diameter/2 exactly, max radius outer_diameter/2 (exactly
    when n_cross is even: a node row on the crown) and width ≈ section_width (exact when a
    node row falls on ψ = ±π/2).
    """
    return tire_grid(section_width, outer_diameter, rim_diameter, n_circ, n_cross,
                     bead_width).whole(thickness)


def tire_grid(section_width, outer_diameter, rim_diameter, n_circ, n_cross,
              bead_width=None) -> PlateGrid:
    """The :class:`PlateGrid` of :func:`tire`."""
    _check_counts(n_circ, n_cross)
    if n_circ < 3:
        raise ValueError("a closed tire needs n_circ >= 3")
    pr = tire_profile(section_width, outer_diameter, rim_diameter, bead_width)
    rc, ar, aw, pb = pr["rho_c"], pr["a_rho"], pr["a_w"], pr["psi_b"]
    # profile length and arc-length mean radius by a 64-point Gauss rule on [−ψ_b, ψ_b]
    gp, gw = gauss_legendre(64)
    psi_q, w_q = pb * gp, pb * gw
    speed = np.hypot(ar * np.sin(psi_q), aw * np.cos(psi_q))
    Ls = w_q @ speed
    Rbar = (w_q @ (speed * (rc + ar * np.cos(psi_q)))) / Ls
    c = Ls / (2.0 * pb)

    phi = 2.0 * np.pi * np.arange(n_circ) / n_circ
    psi = np.linspace(-pb, pb, n_cross + 1)
    rho, w = rc + ar * np.cos(psi), aw * np.sin(psi)
    drho, dw = -ar * np.sin(psi), aw * np.cos(psi)
    cos, sin = np.cos(phi), np.sin(phi)
    e_y = np.array([0.0, 1.0, 0.0])

    def fields(i, j):
        cp, sp = cos[i][:, None], sin[i][:, None]
        e_rho = np.concatenate([cp, 0.0 * cp, -sp], axis=-1)
        e_phi = np.concatenate([-sp, 0.0 * cp, -cp], axis=-1)
        X = rho[j][:, None] * e_rho + w[j][:, None] * e_y
        Xx = (rho / Rbar)[j][:, None] * e_phi
        Xy = (drho[j][:, None] * e_rho + dw[j][:, None] * e_y) / c
        return X, Xx, Xy
    return PlateGrid(n_circ, n_cross, True, fields, 2.0 * np.pi * Rbar / n_circ, Ls / n_cross)
