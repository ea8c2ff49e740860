"""Geometry: meshes, Bézier curves and patches, tessellation, the Utah teapot."""

from .analysis import MeshReport, analyze
from .bezier import bernstein_matrix, bezier_curve, bezier_patch_grid, bezier_patch_points
from .mesh import Mesh, face_normals, triangulate_faces, vertex_normals
from .nurbs import NurbsCurve, NurbsSurface
from .patches import orient_patches_outward, patch_grid_normals, tessellate_patches
from .shapes import torus, uv_sphere
from .teapot import TEAPOT_GROUPS, teapot, teapot_patches
from .teapot_report import teapot_report

__all__ = [
    "Mesh",
    "MeshReport",
    "NurbsCurve",
    "NurbsSurface",
    "TEAPOT_GROUPS",
    "analyze",
    "bernstein_matrix",
    "bezier_curve",
    "bezier_patch_grid",
    "bezier_patch_points",
    "face_normals",
    "orient_patches_outward",
    "patch_grid_normals",
    "teapot",
    "teapot_report",
    "torus",
    "teapot_patches",
    "tessellate_patches",
    "triangulate_faces",
    "uv_sphere",
    "vertex_normals",
]
