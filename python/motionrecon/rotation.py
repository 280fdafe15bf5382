"""Quaternion and rotation-vector operations on numpy arrays (the C++ core's ``rotation.h``).

Quaternions are (w, x, y, z), unit length; a rotation vector is axis * full angle in
radians (docs/conventions.md). Every function takes one value or a stack of them (leading
axes broadcast as the core documents for each).
"""

from ._core import quat_angle, quat_exp, quat_from_matrix, quat_log, quat_multiply, quat_rotate, slerp

__all__ = ["quat_angle", "quat_exp", "quat_from_matrix", "quat_log", "quat_multiply", "quat_rotate", "slerp"]
