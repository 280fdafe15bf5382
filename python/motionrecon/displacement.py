"""Displacement maps between motions (paper eqs. 6-7) and their smoothing (paper 5.4).

``displacement(x, reference)`` is the per-joint rotation vector log(q_ref^-1 q) and root
offset that takes the reference to x; ``add_displacement`` applies one. The ``dof_`` pair
does the same in a skeleton's DOF vector. ``smooth_dof_displacement`` fits a multilevel
B-spline (:class:`MultilevelBSpline`, Lee, Wolberg and Shin 1997) to the per-frame DOF
displacements of a solve and applies it to the whole reference.
"""

from ._core import (
    MultilevelBSpline,
    add_displacement,
    add_dof_displacement,
    displacement,
    dof_displacement,
    smooth_dof_displacement,
)

__all__ = ["MultilevelBSpline", "add_displacement", "add_dof_displacement", "displacement",
           "dof_displacement", "smooth_dof_displacement"]
