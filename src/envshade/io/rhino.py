"""Rhino .3dm files (optional extra): import NURBS surfaces, curves, trimmed Breps; export
untrimmed surfaces and curves (``write_3dm``).

Needs ``rhino3dm`` (``pip install 'envshade[rhino]'``). Surfaces of any kind are converted with
``ToNurbsSurface``; control points are read as homogeneous Point4d (w x, w y, w z, w) and
Rhino's knot vectors (n + p - 1 knots) get their two superfluous end knots back.

Trimmed Breps: rhino3dm's Python API exposes the 3-D edges of a face's loops but not the 2-D
trim curves, so every loop is rebuilt by pulling its edges back onto the face's NURBS surface
(closest points by Gauss-Newton from a grid start), in trim order, each edge reversed where the
trim is; gaps left by singular trims (at poles) are closed by straight parameter segments. A
face whose loops all run along its domain boundary (any untrimmed face) is kept untrimmed.
Limitation: a trim that runs along the seam of a closed surface is ambiguous after pull-back
(u = u0 or u1); only the domain-boundary case above is handled.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..errors import EnvshadeError
from ..geom.nurbs import NurbsCurve, NurbsSurface
from ..geom.trim import TrimLoop, TrimmedSurface
from .surface_json import SurfaceModel
from .textfiles import require_file

__all__ = [
    "read_3dm",
    "write_3dm",
    "check_3dm_export",
    "surface_from_rhino",
    "curve_from_rhino",
    "closest_parameters",
]

F64 = NDArray[np.float64]


def _rhino(path: Path) -> Any:
    try:
        import rhino3dm
    except ImportError:  # pragma: no cover - depends on the environment
        raise EnvshadeError(
            f"{path}: reading .3dm files needs rhino3dm: pip install 'envshade[rhino]'"
        ) from None
    return rhino3dm


def _xyzw(pt: Any) -> tuple[float, float, float, float]:
    """A Point4d (homogeneous) as a tuple; a Point3d gets weight 1."""
    return (pt.X, pt.Y, pt.Z, getattr(pt, "W", 1.0))


def _xyz(pt: Any) -> tuple[float, float, float]:
    return (pt.X, pt.Y, pt.Z)


def _full_knots(k: Any, count: int) -> F64:
    inner = np.array([k[i] for i in range(count)], dtype=np.float64)
    return np.concatenate([inner[:1], inner, inner[-1:]])


def surface_from_rhino(srf: Any) -> NurbsSurface:
    """A rhino3dm Surface (any kind) as a NurbsSurface."""
    ns = srf.ToNurbsSurface()
    if ns is None:
        raise EnvshadeError("a surface has no NURBS form")
    pu, pv = ns.OrderU - 1, ns.OrderV - 1
    nu, nv = ns.Points.CountU, ns.Points.CountV
    h = np.array([[_xyzw(ns.Points[i, j]) for j in range(nv)] for i in range(nu)], dtype=np.float64)
    ku = _full_knots(ns.KnotsU, len(ns.KnotsU))
    kv = _full_knots(ns.KnotsV, len(ns.KnotsV))
    return NurbsSurface.from_homogeneous(pu, pv, ku, kv, h, rational=bool(ns.IsRational))


def curve_from_rhino(crv: Any) -> NurbsCurve:
    """A rhino3dm Curve as a 3-D NurbsCurve."""
    nc = crv.ToNurbsCurve()
    p = nc.Order - 1
    n = len(nc.Points)
    h = np.array([_xyzw(nc.Points[i]) for i in range(n)], dtype=np.float64)
    kn = _full_knots(nc.Knots, len(nc.Knots))
    return NurbsCurve.from_homogeneous(p, kn, h, rational=bool(nc.IsRational))


def closest_parameters(srf: NurbsSurface, points: F64, iters: int = 30) -> F64:
    """(u, v) of the closest surface points to points (n, 3): grid start + Gauss-Newton, (n, 2)."""
    (a0, a1), (b0, b1) = srf.domain
    g = np.linspace(0.0, 1.0, 65)
    us, vs = a0 + g * (a1 - a0), b0 + g * (b1 - b0)
    grid = srf.evaluate_grid(us, vs).reshape(-1, 3)
    _, idx = cKDTree(grid).query(points)
    u = us[idx // len(vs)].astype(np.float64)
    v = vs[idx % len(vs)].astype(np.float64)
    for _ in range(iters):  # all points at once
        d = srf.derivatives(u, v, 1)
        r = d[0, 0] - points
        su, sv = d[1, 0], d[0, 1]
        a = np.einsum("nx,nx->n", su, su)
        b = np.einsum("nx,nx->n", su, sv)
        c = np.einsum("nx,nx->n", sv, sv)
        fu = -np.einsum("nx,nx->n", su, r)
        fv = -np.einsum("nx,nx->n", sv, r)
        det = a * c - b * b
        ok = np.abs(det) > 1e-300
        du = np.where(ok, (c * fu - b * fv) / np.where(ok, det, 1.0), 0.0)
        dv = np.where(ok, (a * fv - b * fu) / np.where(ok, det, 1.0), 0.0)
        u = np.clip(u + du, a0, a1)
        v = np.clip(v + dv, b0, b1)
        if max(np.abs(du).max(initial=0.0), np.abs(dv).max(initial=0.0)) < 1e-15:
            break
    return np.stack([u, v], -1)


def _affine_inverse(srf: NurbsSurface) -> F64 | None:
    """For a parallelogram degree-1 x 1 patch, the (3, 4) map from (x, y, z, 1) to (u, v, .)."""
    if srf.degree_u != 1 or srf.degree_v != 1 or srf.control_points.shape[:2] != (2, 2):
        return None
    if srf.is_rational and np.ptp(srf.weights) > 0:
        return None
    c = srf.control_points
    if np.abs(c[0, 0] + c[1, 1] - c[1, 0] - c[0, 1]).max() > 1e-12 * np.abs(c).max(initial=1):
        return None
    (a0, a1), (b0, b1) = srf.domain
    eu = (c[1, 0] - c[0, 0]) / (a1 - a0)
    ev = (c[0, 1] - c[0, 0]) / (b1 - b0)
    n = np.cross(eu, ev)
    m = np.stack([eu, ev, n], 1)  # x - c00 = m @ (u - a0, v - b0, w)
    inv = np.linalg.inv(m)
    out = np.zeros((3, 4))
    out[:, :3] = inv
    out[:, 3] = -inv @ c[0, 0] + np.array([a0, b0, 0.0])
    return out


def _pull_back(srf: NurbsSurface, edge: NurbsCurve, affine: F64 | None, tol: float) -> Any:
    """An edge in the face's parameter plane: exact (affine faces) or an adaptive polyline."""
    if affine is not None:
        uv = edge.control_points @ affine[:2, :3].T + affine[:2, 3]
        return NurbsCurve(edge.degree, edge.knots, uv, edge.weights if edge.is_rational else None)
    e0, e1 = edge.domain
    brk = np.unique(edge.knots)
    t = (brk[:-1, None] + np.diff(brk)[:, None] * (np.arange(8) / 8)).ravel()
    t = np.concatenate([t, [e1]])
    for _ in range(30):  # bisect where the 3-D chord deviates from the edge by more than tol
        mid = 0.5 * (t[1:] + t[:-1])
        pa, pm, pb = edge.evaluate(t[:-1]), edge.evaluate(mid), edge.evaluate(t[1:])
        bad = np.linalg.norm(pm - 0.5 * (pa + pb), axis=1) > tol
        if not np.any(bad):
            break
        t = np.sort(np.concatenate([t, mid[bad]]))
    return closest_parameters(srf, edge.evaluate(t))


def _piece_ends(pc: Any) -> tuple[F64, F64]:
    if isinstance(pc, NurbsCurve):
        e = pc.evaluate(np.array(pc.domain))
        return e[0], e[1]
    return pc[0], pc[-1]


def _face_loops(brep: Any, face: Any, srf: NurbsSurface, trim_tol: float) -> list[TrimLoop]:
    (a0, a1), (b0, b1) = srf.domain
    span = max(a1 - a0, b1 - b0)
    affine = _affine_inverse(srf)
    loops: list[list[Any]] = []
    on_boundary = True
    for li in range(len(face.Loops)):
        loop = face.Loops[li]
        pieces: list[Any] = []
        for ti in range(len(loop.Trims)):
            trim = loop.Trims[ti]
            if trim.EdgeIndex < 0:
                continue  # singular trim (pole): closed by the gap filler below
            edge = curve_from_rhino(brep.Edges[trim.EdgeIndex])
            if trim.IsReversed:
                edge = edge.reverse()
            pieces.append(_pull_back(srf, edge, affine, trim_tol))
        if not pieces:
            continue
        chain: list[Any] = []
        for k, pc in enumerate(pieces):
            chain.append(pc)
            end = _piece_ends(pc)[1]
            nxt = _piece_ends(pieces[(k + 1) % len(pieces)])[0]
            if np.linalg.norm(end - nxt) > 1e-9 * span:
                chain.append(np.stack([end, nxt]))
        allp = np.concatenate(
            [pc.evaluate(np.linspace(*pc.domain, 33)) if isinstance(pc, NurbsCurve) else pc
             for pc in chain]
        )  # fmt: skip
        dist = np.minimum.reduce(
            [np.abs(allp[:, 0] - a0), np.abs(allp[:, 0] - a1), np.abs(allp[:, 1] - b0),
             np.abs(allp[:, 1] - b1)]
        )  # fmt: skip
        on_boundary &= bool(np.all(dist < 1e-7 * span))
        loops.append(chain)
    if on_boundary:
        return []
    return [TrimLoop(chain) for chain in loops]


def read_3dm(path: str | os.PathLike[str], trim_tol: float | None = None) -> SurfaceModel:
    """Read the NURBS surfaces (trimmed Brep faces included) and curves of a .3dm file.

    trim_tol : 3-D chord tolerance of pulled-back trim polylines on non-planar faces (default
    1e-6 of the Brep's size); on planar faces the trims are mapped exactly.
    """
    p = Path(path)
    rh = _rhino(p)
    require_file(p)
    f = rh.File3dm.Read(str(p))
    if f is None:
        raise EnvshadeError(f"{p}: not a readable Rhino .3dm file")
    model = SurfaceModel()
    for oi in range(len(f.Objects)):
        g = f.Objects[oi].Geometry
        try:
            if isinstance(g, rh.Extrusion):
                g = g.ToBrep(True)
            if isinstance(g, rh.Brep):
                bb = g.GetBoundingBox()
                size = float(np.linalg.norm(np.subtract(_xyz(bb.Max), _xyz(bb.Min))))
                ttol = trim_tol if trim_tol is not None else 1e-6 * max(size, 1e-300)
                for fi in range(len(g.Faces)):
                    face = g.Faces[fi]
                    srf = surface_from_rhino(face.UnderlyingSurface())
                    loops = _face_loops(g, face, srf, ttol)
                    if face.OrientationIsReversed:
                        srf, loops = _flip_u(srf, loops)
                    model.surfaces.append(TrimmedSurface(srf, tuple(loops)))
            elif isinstance(g, rh.Surface):
                model.surfaces.append(TrimmedSurface(surface_from_rhino(g)))
            elif isinstance(g, rh.Curve):
                model.curves.append(curve_from_rhino(g))
        except EnvshadeError as exc:
            raise EnvshadeError(f"{p}: object {oi}: {exc}") from None
    if not model.surfaces and not model.curves:
        raise EnvshadeError(f"{p}: no surfaces, Breps or curves in the file")
    return model


def _flip_u(srf: NurbsSurface, loops: list[TrimLoop]) -> tuple[NurbsSurface, list[TrimLoop]]:
    """Reverse u (flips the normal) and mirror the trim loops to match, keeping orientation."""
    (a0, a1), _ = srf.domain
    out = []
    for lp in loops:
        pieces: list[Any] = []
        for pc in reversed(lp.pieces):
            if isinstance(pc, NurbsCurve):
                rv = pc.reverse()
                cp = rv.control_points.copy()
                cp[:, 0] = a0 + a1 - cp[:, 0]
                pieces.append(
                    NurbsCurve(rv.degree, rv.knots, cp, rv.weights if rv.is_rational else None)
                )
            else:
                pts = np.asarray(pc)[::-1].copy()
                pts[:, 0] = a0 + a1 - pts[:, 0]
                pieces.append(pts)
        out.append(TrimLoop(pieces))
    return srf.reverse("u"), out


def _surface_to_rhino(rh: Any, s: NurbsSurface) -> Any:
    """A NurbsSurface as a rhino3dm NurbsSurface (homogeneous Point4d, Rhino's short knots)."""
    h = s.homogeneous
    nu, nv = h.shape[:2]
    ns = rh.NurbsSurface.Create(3, s.is_rational, s.degree_u + 1, s.degree_v + 1, nu, nv)
    for i in range(nu):
        for j in range(nv):
            ns.Points[i, j] = rh.Point4d(*(float(x) for x in h[i, j]))
    for i, k in enumerate(s.knots_u[1:-1].tolist()):
        ns.KnotsU[i] = k
    for i, k in enumerate(s.knots_v[1:-1].tolist()):
        ns.KnotsV[i] = k
    return ns


def _curve_to_rhino(rh: Any, c: NurbsCurve) -> Any:
    h = c.homogeneous
    nc = rh.NurbsCurve(3, c.is_rational, c.degree + 1, len(h))
    for i in range(len(h)):
        nc.Points[i] = rh.Point4d(*(float(x) for x in h[i]))
    for i, k in enumerate(c.knots[1:-1].tolist()):
        nc.Knots[i] = k
    return nc


def _plain(ts: TrimmedSurface | NurbsSurface) -> NurbsSurface:
    return ts.surface if isinstance(ts, TrimmedSurface) else ts


def check_3dm_export(
    path: Path, surfaces: Sequence[TrimmedSurface | NurbsSurface], curves: Sequence[NurbsCurve]
) -> None:
    """EnvshadeError unless ``write_3dm`` can write these (rhino3dm present, untrimmed, 3-D)."""
    _rhino(path)
    for i, ts in enumerate(surfaces):
        if isinstance(ts, TrimmedSurface) and ts.loops:
            raise EnvshadeError(
                f"{path}: surface {i} is trimmed; .3dm export writes untrimmed surfaces only"
            )
        if _plain(ts).dim != 3:
            raise EnvshadeError(f"{path}: surface {i} is {_plain(ts).dim}-D; .3dm needs 3-D")
    for i, c in enumerate(curves):
        if c.dim != 3:
            raise EnvshadeError(f"{path}: curve {i} is {c.dim}-D; .3dm needs 3-D")


def write_3dm(
    path: str | os.PathLike[str],
    surfaces: Sequence[TrimmedSurface | NurbsSurface] | SurfaceModel,
    curves: Sequence[NurbsCurve] = (),
) -> Path:
    """Write untrimmed 3-D NURBS surfaces (and curves) to a Rhino .3dm file, atomically.

    Each surface becomes one NurbsSurface object, each curve one NurbsCurve; trimmed surfaces
    are refused (rhino3dm's Python API cannot build a trimmed Brep from 2-D trims).
    """
    from .atomic import atomic_path

    p = Path(path)
    rh = _rhino(p)
    if isinstance(surfaces, SurfaceModel):
        srfs: Sequence[TrimmedSurface | NurbsSurface] = surfaces.surfaces
        curves = surfaces.curves
    else:
        srfs = surfaces
    check_3dm_export(p, srfs, curves)
    f = rh.File3dm()
    for ts in srfs:
        f.Objects.AddSurface(_surface_to_rhino(rh, _plain(ts)))
    for c in curves:
        f.Objects.AddCurve(_curve_to_rhino(rh, c))
    with atomic_path(p) as tmp:
        if not f.Write(str(tmp), 0):
            raise EnvshadeError(f"{p}: rhino3dm could not write the file")
    return p
