"""NURBS curves and surfaces: evaluation, derivatives and knot algorithms, vectorized.

Follows Piegl & Tiller, "The NURBS Book" (2nd ed., 1997): A2.1 FindSpan, A2.2 BasisFuns,
A2.3 DersBasisFuns, A3.1-A3.6 / A4.1-A4.4 points and (rational) derivatives, A5.1 knot
insertion, A5.4 knot refinement, A5.8 knot removal, A5.6/A5.7 Bézier decomposition (through
refinement), A5.9 degree elevation, chapter 9 fitting (in ``fitting``). Every algorithm that
takes parameters takes an array of them: the index logic of the book's loops depends only on
the degree, so each loop runs over the degree while the arithmetic runs over all parameters at
once (arrays of shape (n,)). No Python loop runs per point.

Representation: a curve of degree p has n control points P_i (n, dim), optional weights w_i > 0
(n,), and a full clamped knot vector U of length n + p + 1 (first and last p + 1 knots equal).
Internally the rational algorithms work on homogeneous points Pw_i = (w_i P_i, w_i) (n, dim+1),
weights last. A surface has control points (nu, nv, dim) whose first index runs with u.
Objects are immutable: every operation returns a new curve or surface.

This module is the public face; the code lives in ``nurbs_basis`` (chapter 2 and parameter
checks), ``nurbs_knots`` (chapter 5 on control rows), ``nurbs_curve``, ``nurbs_surface`` and
``fitting`` (chapter 9).
"""

from .nurbs_basis import basis_funs, basis_matrix, ders_basis_funs, find_span, validate_knots
from .nurbs_curve import NurbsCurve
from .nurbs_knots import (
    elevate_degree_rows,
    insert_knot_rows,
    refine_knots_rows,
    remove_knot_rows,
)
from .nurbs_surface import NurbsSurface

__all__ = [
    "NurbsCurve",
    "NurbsSurface",
    "find_span",
    "basis_funs",
    "ders_basis_funs",
    "basis_matrix",
    "validate_knots",
    "insert_knot_rows",
    "refine_knots_rows",
    "elevate_degree_rows",
    "remove_knot_rows",
]
