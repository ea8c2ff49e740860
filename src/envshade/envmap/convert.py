"""Conversion between any two layouts, and rotation: direct, gather-based, anti-aliased resampling.

Method (mip-mapped trilinear gather, no matrix)
    Every output texel t is read at its centre direction d_t (turned by R^T when rotating)
    from the source's mip chain (2 x 2 solid-angle-weighted boxes, power-exact for lat-long
    and cube maps) by seamless bilinear filtering (:mod:`envshade.envmap.sampling`), blended
    between the two levels around lambda = log2(s_t / sigma), the footprint of t over the
    source texel size at d_t (trilinear mip-mapping, Williams 1983). s_t is the output texel's
    edge (sqrt of its solid angle; the row height for lat-long), sigma the source texel's
    (sqrt of the solid angle per texel area). A lat-long source is filtered anisotropically: its
    texels are narrower in u by sin(theta) towards the poles, so its levels form a rip-map
    (u and v halved separately) and the u-level is raised by round(lambda_u - max(lambda, 0)),
    so the polar rows are averaged in u over the output footprint, not aliased.
    Upsampling (lambda <= 0) is plain bilinear. Probes: texels outside the disc are zero and
    carry zero weight (normalised convolution), so the surround is never blended in.

Sub-samples
    Small outputs (under _SAMPLE_BUDGET = 2^19 samples in all) that downsample average ss x ss
    sub-samples per texel (ss = max(4, ceil(1.5 sqrt(texel ratio))), 16 for the disc layouts,
    whose rim texels are stretched without bound), each read trilinearly at its own footprint
    (the longer edge of its sub-texel on the sphere) and weighted by the layout's solid angle
    per texel area; big outputs read one trilinear sample per texel.

Power
    With ``antialias`` each channel is finally scaled so that the output's solid-angle-weighted
    mean radiance equals the source's (total power sum(omega L) then matches to the difference
    of the two layouts' solid-angle sums, under 1e-4); constant maps stay exact (the white
    furnace), as every output texel is a convex combination of source texels. Measured error
    of the gather alone, before this scale: at most 0.15 % for the six shared panoramas through
    lat-long 1024 x 512 <-> cube 296, 2048 x 1024 <-> cube 512 and -> cube 256 (0.0006 % in
    the bench); for tiny maps of a sun or a studio light it is larger (downsampling to 16-48
    texel maps up to 1.6 %; bilinear upsampling of a 16-texel cube face holding a light 5.2 %,
    since a point-sampled tent does not integrate a single bright texel exactly). The scale
    is skipped when it would exceed 10 % (signed or near-zero data).

Cost: a few vectorised float32 passes over the output (directions, one or two bilinear gathers
of one 16-byte word per tap) plus the source's mip chain, in chunks of _CHUNK texels; nothing is
cached between calls except the small per-shape tables of :mod:`envshade.envmap.layouts`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cubelayouts import CUBE_ARRANGEMENTS
from .layouts import ALL_LAYOUTS, POLE_N, POLE_S, Layout, Shape, get_layout
from .maps import MAP_TYPES, EnvMap

__all__ = [
    "convert",
    "rotate",
    "rotation_matrix",
    "default_size",
]

F32 = NDArray[np.float32]
#: Largest allowed correction of the final power scale (beyond it the scale is not applied).
_MAX_POWER_SCALE = 0.1
#: Scalar types as wide as 1, 2 and 4 float32 texel channels (one gather per texel).
_WORD = {1: np.float32, 2: np.float64, 4: np.complex128}
#: Output texels resampled at a time.
_CHUNK = 1 << 16
#: Most sub-samples per output texel edge, and the budget of samples per conversion.
_MAX_SUPERSAMPLE = 16
_SAMPLE_BUDGET = 1 << 19


def rotation_matrix(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """R = R_y(yaw) R_x(pitch) R_z(roll), angles in radians, right-handed.

    Yaw turns about +Y (up), pitch about +X (right), roll about +Z; a direction d moves to R d.
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, spi = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -spi], [0, spi, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def _check_rotation(rotation: ArrayLike | None) -> tuple[float, ...] | None:
    if rotation is None:
        return None
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape == (3,):
        r = rotation_matrix(*r)
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6):
        raise ValueError("rotation must be a 3x3 orthonormal matrix or (yaw, pitch, roll)")
    if np.allclose(r, np.eye(3), atol=1e-15):
        return None
    return tuple(float(v) for v in r.ravel())


def default_size(env: EnvMap, layout: str) -> int:
    """A target ``size`` with about the same angular resolution as ``env``.

    Matches the texel count: 6 N^2 (cube), 2 H^2 (lat-long, paraboloid), N^2 (square layouts);
    the disc layouts get the edge whose disc holds as many texels.
    """
    n = float(np.count_nonzero(env.solid_angles()))
    geo = get_layout(layout)
    if geo.name == "cube":
        s = math.sqrt(n / 6.0)
    elif geo.name in ("latlong", "paraboloid"):
        s = math.sqrt(n / 2.0)
    elif geo.masked:
        s = math.sqrt(4.0 * n / math.pi)
    else:
        s = math.sqrt(n)
    return max(1, int(round(s)))


def _target(layout: str) -> str:
    if layout in CUBE_ARRANGEMENTS or layout == "faces":
        return "cube"
    if layout not in MAP_TYPES:
        raise ValueError(f"unknown layout {layout!r}: use one of {', '.join(ALL_LAYOUTS)}")
    return layout


def convert(
    env: EnvMap,
    layout: str,
    size: int | None = None,
    *,
    rotation: ArrayLike | None = None,
    filter: str = "bilinear",
    antialias: bool = True,
) -> EnvMap:
    """Resample ``env`` into ``layout`` (any name in ALL_LAYOUTS) at ``size``.

    size : face edge for cube layouts, height for lat-long and paraboloid, edge for the square
        layouts; default :func:`default_size`. Cube file arrangements (hcross, vcross, hstrip,
        vstrip, faces) give a :class:`CubeMap`; :func:`envshade.io.save_env` arranges it.
    rotation : 3x3 rotation matrix or (yaw, pitch, roll) radians: radiance from d moves to R d.
    filter : ``bilinear`` (anti-aliased, power-preserving trilinear mip-mapping when
        ``antialias``; plain seamless bilinear otherwise) or ``nearest``.
    Returns a new map; converting to the same layout and size with no rotation returns ``env``.
    """
    name = _target(layout)
    if filter not in ("bilinear", "nearest"):
        raise ValueError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
    size = default_size(env, name) if size is None else int(size)
    if size < 1:
        raise ValueError(f"size must be positive, got {size}")
    geo = get_layout(name)
    dst_shape = geo.shape(size)
    rot = _check_rotation(rotation)
    if name == env.layout and dst_shape == env.plane_shape and rot is None:
        return env
    r = None if rot is None else np.asarray(rot, dtype=np.float64).reshape(3, 3)
    out = _resample(env, geo, dst_shape, r, filter, bool(antialias) and filter == "bilinear")
    data = out.reshape(geo.array_shape(dst_shape) + (env.channels,))
    return MAP_TYPES[name](data)


def rotate(env: EnvMap, rotation: ArrayLike) -> EnvMap:
    """``env`` turned by a 3x3 rotation or (yaw, pitch, roll) radians, same layout and size."""
    return convert(env, env.layout, env.size, rotation=rotation)


# -- the resampler ---------------------------------------------------------------------------
def _resample(
    env: EnvMap,
    dg: Layout,
    dst_shape: Shape,
    rot: NDArray[np.float64] | None,
    filter: str,
    antialias: bool,
) -> F32:
    C = env.channels
    n_dst = int(np.prod(dst_shape))
    rows: NDArray[np.intp] | None = None
    if dg.masked:
        rows = np.flatnonzero(dg.valid(dst_shape))
    src = _Levels(env)
    ss = _supersample(env, dg, dst_shape, rows) if antialias else 1
    if ss == 1:
        dirs = _dst_dirs(dg, dst_shape, rows)
        s_t = _dst_size(dg, dst_shape, rows) if antialias else None
        vals = _read(src, dg, dst_shape, rows, dirs, rot, filter, antialias, s_t)
    else:
        # Small outputs, and layouts whose texels can be far from square on the sphere (the rim
        # of a probe, the folds of the octahedron), average ss x ss sub-samples over each
        # texel's footprint, weighted by the layout's solid angle per texel area there.
        pc3, xc3, yc3 = dg.centres(dst_shape)
        pc, xc, yc = pc3.reshape(-1), xc3.reshape(-1), yc3.reshape(-1)
        if rows is not None:
            pc, xc, yc = pc[rows], xc[rows], yc[rows]
        acc = np.zeros((len(xc), C), np.float64)
        wsum = np.zeros(len(xc), np.float64)
        off = (np.arange(ss) + 0.5) / ss - 0.5
        for oy in off:
            for ox in off:
                xq, yq = xc + ox, yc + oy
                d, ok = dg.texel_to_dir(pc, xq, yq, dst_shape)
                jac = dg.jacobian(pc, xq, yq, dst_shape) * ok
                # The sub-sample's footprint: the longer of its two edges on the sphere (the
                # rim of a probe stretches texels tangentially by a large factor).
                h = 1.0 / ss
                ex = np.linalg.norm(dg.texel_to_dir(pc, xq + h, yq, dst_shape)[0] - d, axis=-1)
                ey = np.linalg.norm(dg.texel_to_dir(pc, xq, yq + h, dst_shape)[0] - d, axis=-1)
                s_q = np.maximum(ex, ey).astype(np.float32)
                v = _read(src, dg, dst_shape, rows, d.astype(np.float32), rot, filter, True, s_q)
                acc += v * jac[:, None]
                wsum += jac
        centre = wsum <= 0
        vals = (acc / np.where(centre, 1.0, wsum)[:, None]).astype(np.float32)
        if centre.any():
            dc = _dst_dirs(dg, dst_shape, rows)[centre]
            sub = np.flatnonzero(centre) if rows is None else rows[centre]
            s_c = _dst_size(dg, dst_shape, sub)
            vals[centre] = _read(src, dg, dst_shape, sub, dc, rot, filter, True, s_c)
    if rows is None:
        out = vals
    else:
        out = np.zeros((n_dst, C), np.float32)
        out[rows] = vals
    if antialias:
        _match_power(out, dg, dst_shape, env)
    return out


def _supersample(env: EnvMap, dg: Layout, dst_shape: Shape, rows: NDArray[np.intp] | None) -> int:
    """Sub-samples per output texel edge, within a budget of _SAMPLE_BUDGET samples in all
    (so big outputs, where one trilinear read per texel is accurate, read 1).

    When downsampling: enough to step finer than the source texels (ceil(1.5 sqrt(texel
    ratio))) and at least 4, so that the power of small bright sources lands where it belongs
    in small outputs; the disc layouts (whose rim texels are stretched without bound) 16.
    Upsampling and equal sizes read 1 (plain bilinear at the texel centres).
    """
    n_dst = float(np.prod(dst_shape) if rows is None else len(rows))
    n_src = float(np.prod(env.plane_shape))
    if env.geometry.masked:
        n_src = float(np.count_nonzero(env.valid()))
    want = 1
    if n_src > n_dst:
        want = max(4, math.ceil(1.5 * math.sqrt(n_src / max(n_dst, 1.0))))
    if dg.masked:
        want = 16
    cap = int(math.sqrt(_SAMPLE_BUDGET / max(n_dst, 1.0)))
    return max(1, min(want, cap, _MAX_SUPERSAMPLE))


def _read(
    src: _Levels,
    dg: Layout,
    dst_shape: Shape,
    rows: NDArray[np.intp] | None,
    dirs: F32,
    rot: NDArray[np.float64] | None,
    filter: str,
    antialias: bool,
    s_full: F32 | None,
) -> F32:
    """The source at output directions ``dirs``, (n, C); ``s_full`` (n,) the footprint edge
    (radians) of each, None for plain bilinear.

    Works in chunks of _CHUNK texels, so that the temporaries stay in the CPU caches (and
    the allocator reuses them instead of faulting in fresh pages for every array).
    """
    n = len(dirs)
    out = np.empty((n, src.channels), np.float32)
    r32 = None if rot is None else rot.astype(np.float32)
    for c0 in range(0, n, _CHUNK):
        d = dirs[c0 : c0 + _CHUNK]
        if r32 is not None:
            d = d @ r32  # row vectors: (R^T d)^T = d^T R
        p, x, y, sig_v, sig_u = _src_coords(src.geo, src.shape0, d, need_size=antialias)
        if filter == "nearest":
            out[c0 : c0 + _CHUNK] = src.nearest(p, x, y)
        elif s_full is None or sig_v is None:
            plain = src.sample(0, 0, p, x, y)[:, : src.width]
            out[c0 : c0 + _CHUNK] = src.finish(plain, p, x, y)
        else:
            s_t = s_full[c0 : c0 + _CHUNK]
            out[c0 : c0 + _CHUNK] = _trilinear(src, p, x, y, s_t, sig_v, sig_u)
    return out


def _trilinear(
    src: _Levels,
    p: NDArray[np.intp],
    x: F32,
    y: F32,
    s_t: F32,
    sig_v: F32,
    sig_u: F32 | None,
) -> F32:
    """Blend of two mip (rip) levels per output texel, lambda = log2(footprint / texel)."""
    lam = np.log2(np.maximum(s_t / np.maximum(sig_v, 1e-30), 1e-30))
    lam0 = np.maximum(lam, 0.0)
    lo = np.floor(lam0)
    t = (lam0 - lo).astype(np.float32)
    lo_i = lo.astype(np.int32)
    top = src.max_v
    capped = lo_i >= top
    lo_i = np.minimum(lo_i, top)
    t[capped] = 0.0
    if sig_u is None:
        a_lo = lo_i
        delta = None
    else:
        lam_u = np.log2(np.maximum(s_t / np.maximum(sig_u, 1e-30), 1e-30))
        delta = np.maximum(np.rint(lam_u - lam0), 0).astype(np.int32)
        a_lo = np.minimum(lo_i + delta, src.max_u)
    acc = np.zeros((len(x), src.stride), np.float32)
    w_lo = np.float32(1.0) - t
    for (a, b), idx in _groups(a_lo, lo_i):
        if isinstance(idx, slice):
            src.sample(a, b, p, x, y, w_lo, acc)
        else:
            acc[idx] = src.sample(a, b, p[idx], x[idx], y[idx], w_lo[idx])
    hi = t > 0
    n_hi = int(np.count_nonzero(hi))
    if n_hi > len(t) // 2:
        # Most texels blend in the next level: read it for all (weight 0 where t = 0).
        b_hi = np.minimum(lo_i + 1, top)
        a_hi = b_hi if delta is None else np.minimum(b_hi + delta, src.max_u)
        for (a, b), idx in _groups(a_hi, b_hi):
            if isinstance(idx, slice):
                src.sample(a, b, p, x, y, t, acc)
            else:
                acc[idx] += src.sample(a, b, p[idx], x[idx], y[idx], t[idx])
    elif n_hi:
        hi_i = np.flatnonzero(hi)
        b_hi = lo_i[hi_i] + 1
        a_hi = b_hi if delta is None else np.minimum(b_hi + delta[hi_i], src.max_u)
        for (a, b), sub in _groups(a_hi, b_hi):
            idx = hi_i[sub]
            acc[idx] += src.sample(a, b, p[idx], x[idx], y[idx], t[idx])
    return src.finish(acc[:, : src.width], p, x, y)


def _groups(a: NDArray[np.int32], b: NDArray[np.int32]):  # type: ignore[no-untyped-def]
    """Yield ((a, b), indices) for every distinct pair of levels."""
    key = a.astype(np.int32) * 64 + b
    k0 = int(key[0]) if len(key) else 0
    if len(key) == 0 or (key == k0).all():
        if len(key):
            yield (k0 // 64, k0 % 64), slice(None)
        return
    order = np.argsort(key.astype(np.int16), kind="stable")
    ks = key[order]
    cut = np.flatnonzero(ks[1:] != ks[:-1]) + 1
    for s, e in zip(np.r_[0, cut], np.r_[cut, len(ks)], strict=True):
        k = int(ks[s])
        yield (k // 64, k % 64), order[s:e]


def _match_power(out: F32, dg: Layout, dst_shape: Shape, env: EnvMap) -> None:
    """Scale each channel so the output's mean radiance (solid-angle weighted) is the source's."""
    mean_src = _mean_radiance(env.geometry, env.plane_shape, env.flat())
    mean_dst = _mean_radiance(dg, dst_shape, out)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = mean_src / mean_dst
    ok = np.isfinite(scale) & (np.abs(scale - 1.0) < _MAX_POWER_SCALE)
    if ok.any():
        out *= np.where(ok, scale, 1.0).astype(np.float32)


def _mean_radiance(geo: Layout, shape: Shape, flat: F32) -> NDArray[np.float64]:
    """sum(omega L) / sum(omega) per channel, float64 (cube faces and lat-long rows share
    their solid angles, so those sum first)."""
    P, H, W = shape
    C = flat.shape[-1]
    w = _compact_weights(geo, shape)
    if geo.name == "latlong":
        row = w[0, :, 0].astype(np.float32)
        cols = (row @ flat.reshape(H, W * C)).reshape(W, C).sum(axis=0, dtype=np.float64)
        return np.asarray(cols / (float(w.sum()) * W))
    if geo.name == "cube":
        faces = flat.reshape(6, H * W * C).sum(axis=0)
        face = w[0].reshape(-1).astype(np.float32) @ faces.reshape(H * W, C)
        return np.asarray(face.astype(np.float64) / (6.0 * float(w.sum())))
    wf = w.reshape(-1)
    return np.asarray(wf @ flat.astype(np.float64) / wf.sum())


def _compact_weights(geo: Layout, shape: Shape) -> NDArray[np.float64]:
    """Texel solid angles in a broadcastable shape: (1, H, 1) for lat-long (rows share them),
    (1, N, N) for the cube (faces share them), (P, H, W) for the rest."""
    P, H, W = shape
    if geo.name == "latlong":
        ct = np.cos(np.pi * np.arange(H + 1) / H)
        return ((2.0 * np.pi / W) * (ct[:-1] - ct[1:]))[None, :, None]
    if geo.name == "cube":
        # The closed form of cube_solid_angles, for one face.
        e = np.linspace(-1.0, 1.0, H + 1)
        area = np.arctan2(e[:, None] * e[None, :], np.sqrt(e[:, None] ** 2 + e[None, :] ** 2 + 1))
        return (area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]).T[None]
    return geo.solid_angles(shape)


# -- geometry in float32 -------------------------------------------------------------------------
def _dst_dirs(geo: Layout, shape: Shape, rows: NDArray[np.intp] | None) -> F32:
    """Unit directions of the output texel centres, (n, 3) float32 (only ``rows`` if given)."""
    P, H, W = shape
    if geo.name == "cube":
        c = (np.arange(H, dtype=np.float32) + 0.5) * np.float32(2.0 / H) - 1.0
        sc = c[None, :]
        tc = c[:, None]
        inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
        a, b = sc * inv, tc * inv
        d = np.empty((6, H, H, 3), np.float32)
        # Faces +X, -X, +Y, -Y, +Z, -Z: (sc, tc) -> direction, the OpenGL table inverted.
        for f, (ex, ey, ez) in enumerate(_CUBE_FACE_EXPR):
            for k, e in enumerate((ex, ey, ez)):
                d[f, :, :, k] = _face_term(e, a, b, inv)
        out = d.reshape(-1, 3)
    elif geo.name == "latlong":
        phi = (np.arange(W, dtype=np.float64) + 0.5) * (2.0 * np.pi / W)
        th = (np.arange(H, dtype=np.float64) + 0.5) * (np.pi / H)
        st, ct = np.sin(th).astype(np.float32), np.cos(th).astype(np.float32)
        sp, cp = np.sin(phi).astype(np.float32), np.cos(phi).astype(np.float32)
        d = np.empty((H, W, 3), np.float32)
        d[..., 0] = -sp[None, :] * st[:, None]
        d[..., 1] = ct[:, None]
        d[..., 2] = cp[None, :] * st[:, None]
        out = d.reshape(-1, 3)
    else:
        out = np.asarray(geo.texel_directions(shape).reshape(-1, 3), np.float32)
    return out if rows is None else out[rows]


# For each face, each direction component as (term, sign): term 0 = sc, 1 = tc, 2 = 1.
_CUBE_FACE_EXPR = (
    ((2, 1), (1, -1), (0, -1)),  # +X: ( 1, -tc, -sc)
    ((2, -1), (1, -1), (0, 1)),  # -X: (-1, -tc,  sc)
    ((0, 1), (2, 1), (1, 1)),  # +Y: (sc,  1,  tc)
    ((0, 1), (2, -1), (1, -1)),  # -Y: (sc, -1, -tc)
    ((0, 1), (1, -1), (2, 1)),  # +Z: (sc, -tc,  1)
    ((0, -1), (1, -1), (2, -1)),  # -Z: (-sc, -tc, -1)
)


def _face_term(
    e: tuple[int, int], a: NDArray[np.floating], b: NDArray[np.floating], inv: NDArray[np.floating]
) -> NDArray[np.floating]:
    term, sign = e
    v = a if term == 0 else (b if term == 1 else inv)
    return v if sign > 0 else -v


def _src_coords(
    geo: Layout, shape: Shape, d: F32, need_size: bool
) -> tuple[NDArray[np.intp], F32, F32, F32 | None, F32 | None]:
    """Source plane and texel coordinates of unit directions d (n, 3), level 0.

    Also (when ``need_size``) the source texel edge sigma (radians) there: along v and u for
    lat-long (sigma_u = sigma_v sin(theta) W' / W'), isotropic for the others (sigma_u None).
    """
    P, H, W = shape
    x_, y_, z_ = d[:, 0], d[:, 1], d[:, 2]
    if geo.name == "latlong":
        rho = np.sqrt(x_ * x_ + z_ * z_)
        u = np.arctan2(-x_, z_) * np.float32(1.0 / (2.0 * np.pi))
        u = np.where(u < 0, u + np.float32(1.0), u)
        v = np.float32(0.5) - np.arctan2(y_, rho) * np.float32(1.0 / np.pi)
        px = np.zeros(len(d), np.intp)
        xs = (u * np.float32(W)).astype(np.float32)
        ys = (v * np.float32(H)).astype(np.float32)
        if not need_size:
            return px, xs, ys, None, None
        sig_v = np.full(len(d), np.pi / H, np.float32)
        sig_u = (rho / np.sqrt(rho * rho + y_ * y_)) * np.float32(2.0 * np.pi / W)
        return px, xs, ys, sig_v, sig_u.astype(np.float32)
    if geo.name == "cube":
        ax, ay, az = np.abs(x_), np.abs(y_), np.abs(z_)
        isx = (ax >= ay) & (ax >= az)
        isy = ~isx & (ay >= az)
        ma = np.where(isx, x_, np.where(isy, y_, z_))
        neg = ma < 0
        sgn = np.where(neg, np.float32(-1.0), np.float32(1.0))
        sc = np.where(isx, -sgn * z_, np.where(isy, x_, sgn * x_))
        tc = np.where(isy, sgn * z_, -y_)
        am = np.abs(ma)
        inv = np.float32(1.0) / np.where(am > 0, am, np.float32(1.0))
        sc *= inv
        tc *= inv
        axis = np.where(isx, 0, np.where(isy, 1, 2))
        face = (2 * axis + neg).astype(np.intp)
        n = np.float32(H)
        xs = (sc + np.float32(1.0)) * (np.float32(0.5) * n)
        ys = (tc + np.float32(1.0)) * (np.float32(0.5) * n)
        if not need_size:
            return face, xs, ys, None, None
        sig = np.float32(2.0 / H) * (np.float32(1.0) + sc * sc + tc * tc) ** np.float32(-0.75)
        return face, xs, ys, sig.astype(np.float32), None
    d64 = d.astype(np.float64)
    pp, x64, y64 = geo.dir_to_texel(d64, shape)
    pp = np.asarray(pp, np.intp)
    xs, ys = x64.astype(np.float32), y64.astype(np.float32)
    if not need_size:
        return pp, xs, ys, None, None
    sig = np.sqrt(np.maximum(geo.jacobian(pp, x64, y64, shape), 0.0)).astype(np.float32)
    return pp, xs, ys, sig, None


def _dst_size(geo: Layout, shape: Shape, rows: NDArray[np.intp] | None) -> F32:
    """Edge (radians) of each output texel: sqrt(solid angle); lat-long: its longer side."""
    P, H, W = shape
    if geo.name == "latlong":
        th = (np.arange(H) + 0.5) * (np.pi / H)
        side = np.maximum(np.pi / H, (2.0 * np.pi / W) * np.sin(th)).astype(np.float32)
        s = np.repeat(side, W)
    elif geo.name == "cube":
        s = np.tile(np.sqrt(_compact_weights(geo, shape)[0]).astype(np.float32).reshape(-1), 6)
    else:
        s = np.sqrt(geo.solid_angles(shape)).astype(np.float32).reshape(-1)
    return s if rows is None else s[rows]


# -- the source's levels -------------------------------------------------------------------------
class _Levels:
    """The source's mip (lat-long: rip) levels, padded for seamless bilinear filtering.

    Level (a, b) has its columns halved a times and its rows b times (a == b except for
    lat-long), by solid-angle-weighted 2-box means, built on demand. Each level is stored as
    a (P * (H + 2) * (W + 2), C') float32 array with the layout's seamless borders filled in
    (cube corners: the mean of the three texels that meet there; lat-long: the pole values);
    masked layouts carry an extra channel, the validity, and zero radiance where invalid.
    """

    def __init__(self, env: EnvMap) -> None:
        self.geo = env.geometry
        self.shape0 = env.plane_shape
        self.channels = env.channels
        self.masked = self.geo.masked
        self.latlong = self.geo.name == "latlong"
        #: Channels of a sample: the radiance, and the validity for masked layouts.
        self.width = self.channels + (1 if self.masked else 0)
        # Texels are stored 1, 2 or 4 floats wide so that one gather moves one machine word
        # (float32, float64 or complex128 view): much quicker than a row gather.
        self._stride = {1: 1, 2: 2, 3: 4, 4: 4}.get(self.width, self.width)
        self.stride = self._stride
        P, H, W = self.shape0
        C = self.channels
        self._buf: dict[tuple[int, int], F32] = {}
        self._lv: dict[tuple[int, int], tuple[F32, NDArray[np.float64]]] = {}
        self._pad: dict[tuple[int, int], tuple[F32, Shape]] = {}
        w = _compact_weights(self.geo, self.shape0)
        inner = self._new((0, 0), self.shape0, w)[..., :C]
        data = env.data.reshape(self.shape0 + (C,))
        if self.masked:
            np.copyto(inner, data, where=self.geo.valid(self.shape0)[..., None])
        else:
            inner[...] = data
        self.max_v = _halvings(H) if self.latlong else min(_halvings(H), _halvings(W))
        self.max_u = _halvings(W) if self.latlong else self.max_v

    def _new(self, key: tuple[int, int], shape: Shape, w: NDArray[np.float64]) -> F32:
        # A zeroed padded buffer for a level; returns the view of its interior, all of the
        # stored channels (the spare ones hold zeros, or the validity of masked layouts, and
        # ride along: whole rows of a level are then contiguous, so numpy's loops are long).
        P, H, W = shape
        buf = np.zeros((P, H + 2, W + 2, self._stride), np.float32)
        self._buf[key] = buf
        inner = buf[:, 1:-1, 1:-1]
        self._lv[key] = (inner, w)
        return inner

    def level(self, a: int, b: int) -> tuple[F32, NDArray[np.float64]]:
        """Level (a, b): its (P, H, W, C') texels (a view) and broadcastable solid angles."""
        key = (a, b)
        if key in self._lv:
            return self._lv[key]
        if self.latlong:
            if a > 0:
                data, w = self.level(a - 1, b)
                P, H, W, C = data.shape
                ws = 2.0 * w  # (1, H, 1): the rows' solid angles
                nxt = self._new(key, (P, H, W // 2), ws)
                aspect = self.shape0[2] / (2.0 * self.shape0[1])
                for rs in _polar_bands(H, a - b, aspect):
                    np.add(data[:, rs, 0::2], data[:, rs, 1::2], out=nxt[:, rs])
                    nxt[:, rs] *= np.float32(0.5)
                return nxt, ws
            data, w = self.level(0, b - 1)
            rows, cols = True, False
        else:
            data, w = self.level(a - 1, b - 1)
            rows, cols = True, True
        P, H, W, C = data.shape
        shape = (P, H // 2 if rows else H, W // 2 if cols else W)
        ws = _halve_weights(w, rows, cols)
        nxt = self._new(key, shape, ws)
        _weighted_halve(data, w, ws, rows, cols, nxt)
        return nxt, ws

    def padded(self, a: int, b: int) -> tuple[F32, Shape]:
        """Level (a, b) with its seamless border, as (P * (H+2) * (W+2), C') and (P, H, W)."""
        key = (a, b)
        if key not in self._pad:
            data, w = self.level(a, b)
            pad = self._buf[key]
            P, H, W, _ = data.shape
            shape = (P, H, W)
            c2 = self._stride
            if self.masked:
                pad[:, 1:-1, 1:-1, self.channels] = w > 0
            inner = pad[:, 1:-1, 1:-1]
            ext = np.zeros((3, c2), np.float32)  # "no data", north pole, south pole
            if self.latlong:
                # Wrap in u; beyond the first (last) row lies the pole (see LatLongLayout._pad).
                ext[1] = inner[0, 0].mean(axis=0)
                ext[2] = inner[0, -1].mean(axis=0)
                pad[:, 0, :] = ext[1]
                pad[:, -1, :] = ext[2]
                pad[:, 1:-1, 0] = pad[:, 1:-1, W]
                pad[:, 1:-1, -1] = pad[:, 1:-1, 1]
            else:
                # The interior of a pad table is the texel itself (or "no data", where the
                # texels are zero already); only the border ring needs filling.
                flat = inner.reshape(-1, c2)
                n = len(flat)
                table = self.geo.pad_table(shape)
                for sl in (np.s_[:, 0], np.s_[:, -1], np.s_[:, 1:-1, 0], np.s_[:, 1:-1, -1]):
                    pad[sl] = _ext_take(flat, ext, n, table[sl])
            if self.geo.name == "cube":
                # GL_TEXTURE_CUBE_MAP_SEAMLESS: the missing corner is the mean of the other 3.
                for j, dj in ((0, 1), (H + 1, -1)):
                    for i, di in ((0, 1), (W + 1, -1)):
                        pad[:, j, i] = (
                            pad[:, j + dj, i] + pad[:, j, i + di] + pad[:, j + dj, i + di]
                        ) / np.float32(3.0)
            self._pad[key] = (pad.reshape(-1, c2), shape)
        return self._pad[key]

    def sample(
        self,
        a: int,
        b: int,
        p: NDArray[np.intp],
        x: F32,
        y: F32,
        scale: F32 | None = None,
        out: F32 | None = None,
    ) -> F32:
        """Seamless bilinear samples of level (a, b) at level-0 coordinates, (n, stride),
        times ``scale`` (n,) if given; added into ``out`` if given (and returned)."""
        pad, (P, H, W) = self.padded(a, b)
        xs = x * np.float32(1.0 / (1 << a)) - np.float32(0.5)
        ys = y * np.float32(1.0 / (1 << b)) - np.float32(0.5)
        x0 = np.floor(xs)
        np.clip(x0, -1, W - 1, out=x0)
        y0 = np.floor(ys)
        np.clip(y0, -1, H - 1, out=y0)
        fx = np.subtract(xs, x0, out=xs)
        np.clip(fx, 0.0, 1.0, out=fx)
        fy = np.subtract(ys, y0, out=ys)
        np.clip(fy, 0.0, 1.0, out=fy)
        if self.latlong:
            # Between the first row's centres and the pole (half a texel) interpolate towards
            # the pole value; likewise at the bottom.
            top, bot = y0 < 0, y0 >= H - 1
            if top.any():
                fy[top] = np.clip(2.0 * fy[top] - 1.0, 0.0, 1.0)
            if bot.any():
                fy[bot] = np.clip(2.0 * fy[bot], 0.0, 1.0)
        row = W + 2
        base = y0.astype(np.intp)
        base *= row
        base += x0.astype(np.intp)
        base += row + 1
        if P > 1:
            base += p * ((H + 2) * row)
        gx = np.float32(1.0) - fx
        gy = np.float32(1.0) - fy
        if scale is not None:
            gy *= scale
            fy *= scale
        k = self._stride
        weights = (gx * gy, fx * gy, gx * fy, fx * fy)
        incs = (0, 1, row - 1, 1)  # base increments to the four taps
        if out is None:
            out = np.zeros((len(base), k), np.float32)
        if k not in _WORD:
            for inc, wk in zip(incs, weights, strict=True):
                base += inc
                out += np.take(pad, base, axis=0) * wk[:, None]
            return out
        view = pad.view(_WORD[k]).reshape(-1)
        tap = np.empty((len(base), k), np.float32)
        tv = tap.view(_WORD[k]).reshape(-1)
        for inc, wk in zip(incs, weights, strict=True):
            base += inc
            np.take(view, base, out=tv, mode="clip")
            tap *= wk[:, None]
            out += tap
        return out

    def finish(self, acc: F32, p: NDArray[np.intp], x: F32, y: F32) -> F32:
        """Divide out the validity channel of a masked source (normalised convolution)."""
        if not self.masked:
            return acc
        C = self.channels
        wsum = acc[:, C]
        good = wsum > 1e-6
        den = np.where(good, wsum, np.float32(1.0))[:, None]
        out = (acc[:, :C] / den).astype(np.float32, copy=False)
        if not good.all():
            bad = np.flatnonzero(~good)
            out[bad] = self.nearest(p[bad], x[bad], y[bad])
        return out

    def nearest(self, p: NDArray[np.intp], x: F32, y: F32) -> F32:
        """The level-0 texel holding each point (the nearest one with data if masked)."""
        P, H, W = self.shape0
        i = np.clip(np.floor(x).astype(np.intp), 0, W - 1)
        j = np.clip(np.floor(y).astype(np.intp), 0, H - 1)
        near = self.geo.nearest_valid(self.shape0)[p, j + 1, i + 1]
        data = self._lv[(0, 0)][0][..., : self.channels].reshape(-1, self.channels)
        return np.asarray(data[near], np.float32)


def _polar_bands(H: int, k: int, aspect: float) -> tuple[slice, ...]:
    """Rows of a lat-long level whose u-level can exceed its v-level by k (the rest is never
    read, so it is not computed): the anisotropy step round(lambda_u - max(lambda, 0)) is at
    most round(log2(aspect / sin(theta))), aspect = W / 2H of level 0, so k needs
    sin(theta) <= aspect 2^(0.5 - k); two rows spare."""
    if k <= 0:
        return (slice(0, H),)
    theta = math.asin(min(1.0, aspect * 2.0 ** (0.6 - k)))
    j = min(H, int(math.ceil(theta / math.pi * H)) + 2)
    if 2 * j >= H:
        return (slice(0, H),)
    return (slice(0, j), slice(H - j, H))


def _halvings(n: int) -> int:
    k = 0
    while n % 2 == 0 and n >= 2:
        n //= 2
        k += 1
    return k


def _halve_weights(w: NDArray[np.float64], rows: bool, cols: bool) -> NDArray[np.float64]:
    """Summed solid angles of the pairs of rows and/or columns (broadcastable shapes kept)."""
    if rows and w.shape[1] > 1:
        w = w[:, 0::2] + w[:, 1::2]
    if cols and w.shape[2] > 1:
        w = w[:, :, 0::2] + w[:, :, 1::2]
    return w


def _pick(w: NDArray[np.float64], axis: int, k: int) -> NDArray[np.float64]:
    # Every other row (axis 1) or column (axis 2) from k, unless broadcast along that axis.
    if w.shape[axis] == 1:
        return w
    return w[:, k::2] if axis == 1 else w[:, :, k::2]


def _weighted_halve(
    data: F32, w: NDArray[np.float64], ws: NDArray[np.float64], rows: bool, cols: bool, out: F32
) -> None:
    """Solid-angle-weighted mean over pairs of rows and/or columns of data, into out."""
    parts = [(data, w)]
    if rows:
        parts = [
            (d[:, k::2], ww[:, k::2] if ww.shape[1] > 1 else ww) for d, ww in parts for k in (0, 1)
        ]
    if cols:
        parts = [
            (d[:, :, k::2], ww[:, :, k::2] if ww.shape[2] > 1 else ww)
            for d, ww in parts
            for k in (0, 1)
        ]
    out[...] = 0.0
    for d, ww in parts:
        out += d * ww.astype(np.float32)[..., None]
    ws32 = ws.astype(np.float32)
    out /= np.where(ws32 > 0, ws32, np.float32(1.0))[..., None]


def _ext_take(flat: F32, ext: F32, n: int, table: NDArray[np.int64]) -> F32:
    """Texels named by a pad table: >= 0 a texel of ``flat``, else one of the 3 rows of ``ext``
    (no data, POLE_N, POLE_S)."""
    idx = np.where(table == POLE_N, 1, np.where(table == POLE_S, 2, 0))
    out = np.take(ext, idx, axis=0)
    inner = table >= 0
    out[inner] = np.take(flat, table[inner], axis=0)
    return out
