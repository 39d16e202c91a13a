"""The constant mass matrix M = M̄ ⊗ I_d (DESIGN §3) as COO values and a PETSc Mat."""

from __future__ import annotations

import numpy as np


def expand_mbar(mbar: np.ndarray, vdim: int) -> np.ndarray:
    """Element matrices M̄ ⊗ I_d: (n_el, na, na) -> (n_el, na·d, na·d), dof index d·a + i."""
    n, na, _ = mbar.shape
    eye = np.eye(vdim)
    return (mbar[:, :, None, :, None] * eye[None, None, :, None, :]).reshape(n, na * vdim, na * vdim)


class MassMatrix:
    """Constant mass matrix of all element and node blocks on the common COO pattern.

    ``mbar_blocks[name]`` is (n_local_blocks, na, na) for every element block and every node
    block (e.g. a rigid body's reference-node M̄, ``constraints.reference_node.mass_bar``,
    on the rank that holds the node; (0, na, na) elsewhere).

    ``values`` is the COO value array (same layout as the tangent), ``mat`` the assembled
    PETSc matrix over the free coordinates (eliminated coordinates removed).
    """

    def __init__(self, dofmap, mbar_blocks: dict):
        offs = dofmap.block_offsets()
        self.values = np.zeros(offs["_total"])
        for name, mbar in mbar_blocks.items():
            me = expand_mbar(mbar, dofmap.vdim)
            o = offs[name]
            self.values[o: o + me.size] = me.ravel()
        self.mat = dofmap.create_mat()
        self.mat.setValuesCOO(self.values)               # assembles
