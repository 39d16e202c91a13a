"""Kinematic constraints C(q, t) = 0, one module per joint family (paper §6.2, DESIGN §5).

Each class works on the sub-vector of its nodes' coordinates and gives C, C_q, C_t, Q_c
(eq. 17: C_q q̈ = Q_c) and its Hessians; the TLISMNI core assembles them over all
constraints. Each joint module also declares its scene joint type (keys, checks, builder),
listed in the registry :data:`JOINTS` (`registry`). Clamps are not constraint equations: they
are eliminated from the unknowns (`assembly.dofmap`, DESIGN §7).
"""

from .attachment import RigidAttachment
from .base import AffineConstraint, BilinearConstraint, Constraint, ConstraintStack
from .crank import CrankDriver
from .pin import Pin
from .prescribed import PrescribedMotion
from .reference_node import Orthonormality, ReferenceNode
from .registry import JOINTS, Joint
from .revolute import Revolute3D
from .slider import Prismatic, Slider
from .spherical import Spherical

__all__ = ["JOINTS", "Joint", "Constraint", "AffineConstraint", "BilinearConstraint",
           "ConstraintStack", "Pin", "Spherical", "Revolute3D", "PrescribedMotion",
           "CrankDriver", "Slider", "Prismatic", "RigidAttachment", "Orthonormality",
           "ReferenceNode"]
