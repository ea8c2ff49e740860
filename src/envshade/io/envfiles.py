"""Environment-map files: load any layout (detected from the aspect ratio) and save any layout.

Layouts on disk (see :mod:`envshade.envmap.layouts` and :mod:`envshade.envmap.cubelayouts`):
``latlong`` (2:1), ``hcross`` (4:3), ``vcross`` (3:4), ``hstrip`` (6:1), ``vstrip`` (1:6),
``faces`` (six files ``NAME_px.EXT`` ... ``NAME_nz.EXT``), ``mirrorball``, ``angular``,
``spheremap``, ``octahedral`` (1:1, need ``layout=``), ``paraboloid`` (2:1, needs ``layout=``).
Radiance is read and written untouched (linear float for .hdr/.exr/.tif).
"""

from __future__ import annotations

import functools
import os
from contextlib import ExitStack
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..conventions import CUBE_FACE_NAMES, CUBE_FACE_SUFFIXES
from ..envmap import CubeMap, EnvMap, LatLongMap
from ..envmap.cubelayouts import CUBE_ARRANGEMENTS, pack_cube, unpack_cube
from ..envmap.layouts import ALL_LAYOUTS, CUBE_FILE_LAYOUTS
from ..envmap.maps import MAP_TYPES
from ..errors import EnvshadeError
from .atomic import atomic_path
from .images import IMAGE_EXTENSIONS, read_image, write_image

__all__ = [
    "load_env",
    "load_env_layout",
    "save_env",
    "detect_layout",
    "face_paths",
    "default_env_path",
]

#: Aspect (width, height) -> layout for ``layout="auto"``.
AUTO_ASPECTS = {(2, 1): "latlong", (4, 3): "hcross", (3, 4): "vcross", (6, 1): "hstrip",
                (1, 6): "vstrip"}  # fmt: skip


def default_env_path() -> Path:
    """Path of the embedded default environment (Poly Haven studio, CC0, 1024 x 512)."""
    return Path(str(resources.files("envshade.data").joinpath("studio.hdr")))


@functools.lru_cache(maxsize=1)
def _default_env() -> LatLongMap:
    return LatLongMap(read_image(default_env_path()))


def _check_layout_name(layout: str) -> None:
    if layout != "auto" and layout not in ALL_LAYOUTS:
        raise EnvshadeError(
            f"unknown environment layout {layout!r}: use one of auto, {', '.join(ALL_LAYOUTS)}"
        )


def detect_layout(path: str | os.PathLike[str], width: int, height: int) -> str:
    """Layout of a width x height image from its aspect ratio (2:1, 4:3, 3:4, 6:1, 1:6)."""
    for (aw, ah), name in AUTO_ASPECTS.items():
        if width * ah == height * aw and (name == "latlong" or width % aw == 0):
            return name
    hint = (
        "name its layout (mirrorball, angular, spheremap or octahedral) with layout= in"
        " Python or --from on the command line"
        if width == height
        else ("expected 2:1 (latlong), 4:3 (hcross), 3:4 (vcross), 6:1 (hstrip) or 1:6 (vstrip)")
    )
    raise EnvshadeError(f"{path}: cannot detect the layout of a {width}x{height} image; {hint}")


def face_paths(stem: str | os.PathLike[str], ext: str = ".hdr") -> list[Path]:
    """The six file names of the ``faces`` layout: STEM_px.EXT ... STEM_nz.EXT."""
    s = Path(stem)
    return [s.with_name(f"{s.name}_{suf}{ext}") for suf in CUBE_FACE_SUFFIXES]


def _find_faces(path: Path) -> list[Path] | None:
    # PATH may be the stem ("sky"), a stem with extension ("sky.hdr") or one face ("sky_px.hdr").
    ext = path.suffix
    stem = path.with_suffix("") if ext.lower() in IMAGE_EXTENSIONS else path
    for suf in CUBE_FACE_SUFFIXES:
        if stem.name.endswith("_" + suf):
            stem = stem.with_name(stem.name[: -len(suf) - 1])
            break
    exts = [ext] if ext.lower() in IMAGE_EXTENSIONS else list(IMAGE_EXTENSIONS)
    for e in exts:
        paths = face_paths(stem, e)
        if all(p.is_file() for p in paths):
            return paths
    return None


#: What to do with a non-finite or a negative texel: refuse the file, or set the texel to 0.
TEXEL_POLICIES = ("error", "zero")


def _repair(
    p: Path,
    img: NDArray[np.float32],
    bad: NDArray[np.bool_],
    what: str,
    option: str,
    fix: bool,
    kind: str = "",
) -> NDArray[np.float32]:
    """Refuse (count and first row/column) or zero the texels with a ``bad`` channel."""
    if not bad.any():
        return img
    texels = bad.any(axis=-1)
    loc = np.argwhere(texels)[0]
    at = ", ".join(f"{k} {v}" for k, v in zip(("row", "column"), loc[-2:], strict=True))
    if not fix:
        raise EnvshadeError(
            f"{p}: {int(texels.sum())} {what} texels ({kind}first at {at}); "
            f"pass {option}='zero' (--{option} zero) to replace them with 0"
        )
    import warnings

    warnings.warn(f"{p}: replaced {int(texels.sum())} {what} texels with 0 (first at {at})",
                  stacklevel=4)  # fmt: skip
    return np.where(texels[..., None], np.float32(0.0), img).astype(np.float32)


def _check_finite(
    p: Path, img: NDArray[np.float32], nonfinite: str, negative: str = "zero"
) -> NDArray[np.float32]:
    """Non-finite texels (NaN or Inf), then negative radiance, each refused or zeroed."""
    img = _repair(p, img, ~np.isfinite(img), "non-finite", "nonfinite", nonfinite == "zero",
                  "NaN or Inf; ")  # fmt: skip
    with np.errstate(invalid="ignore"):
        neg = img < 0
    return _repair(p, img, neg, "negative", "negative", negative == "zero")


def _policies(fix_nonfinite: bool, nonfinite: str | None, negative: str) -> tuple[str, str]:
    from ..checks import as_choice

    nf = as_choice("nonfinite", nonfinite, TEXEL_POLICIES) if nonfinite is not None else None
    if nf is None:
        nf = "zero" if fix_nonfinite else "error"
    return nf, as_choice("negative", negative, TEXEL_POLICIES)


def load_env_layout(
    path: str | os.PathLike[str] | None = None,
    layout: str = "auto",
    fix_nonfinite: bool = False,
    *,
    nonfinite: str | None = None,
    negative: str = "error",
) -> tuple[EnvMap, str]:
    """Like :func:`load_env`, also returning the layout name the file was read as."""
    from ..checks import mark_finite

    env, name = _load_env_layout(path, layout, *_policies(fix_nonfinite, nonfinite, negative))
    mark_finite(env)  # checked here: public functions need not scan it again
    return env, name


def _load_env_layout(
    path: str | os.PathLike[str] | None, layout: str, nonfinite: str, negative: str
) -> tuple[EnvMap, str]:
    if path is None:
        return _default_env(), "latlong"
    _check_layout_name(layout)
    p = Path(path)
    if layout == "faces" or (layout == "auto" and not p.is_file() and _find_faces(p)):
        paths = _find_faces(p)
        if paths is None:
            raise EnvshadeError(
                f"{p}: the faces layout needs six files {p.name}_px.EXT ... {p.name}_nz.EXT"
            )
        faces = []
        for q, fname in zip(paths, CUBE_FACE_NAMES, strict=True):
            img = read_image(q)
            if img.shape[0] != img.shape[1] or (faces and img.shape != faces[0].shape):
                raise EnvshadeError(
                    f"{q}: face {fname} is {img.shape[1]}x{img.shape[0]}; the six faces must be "
                    "equal squares"
                )
            faces.append(_check_finite(q, img, nonfinite, negative))
        return CubeMap(np.stack(faces)), "faces"
    img = read_image(p)
    h, w = img.shape[:2]
    if layout == "auto":
        layout = detect_layout(p, w, h)
    img = _check_finite(p, img, nonfinite, negative)
    try:
        if layout in CUBE_ARRANGEMENTS:
            return CubeMap(unpack_cube(img, layout)), layout
        if layout == "cube":
            raise EnvshadeError(
                f"{p}: 'cube' is the in-memory layout; a cube file is hcross, vcross, hstrip, "
                "vstrip or faces"
            )
        return MAP_TYPES[layout](img), layout
    except ValueError as exc:
        if isinstance(exc, EnvshadeError) and str(p) in str(exc):  # names the file already
            raise
        raise EnvshadeError(f"{p}: {exc}") from exc


def load_env(
    path: str | os.PathLike[str] | None = None,
    layout: str = "auto",
    fix_nonfinite: bool = False,
    *,
    nonfinite: str | None = None,
    negative: str = "error",
) -> EnvMap:
    """Load an environment map in any layout; with no path, the embedded ``studio.hdr``.

    layout : ``auto`` detects it from the aspect ratio (2:1 latlong, 4:3 hcross, 3:4 vcross,
        6:1 hstrip, 1:6 vstrip; six ``PATH_px.EXT`` ... files are ``faces``); 1:1 probes and
        the 2:1 paraboloid need the name. Cube arrangements load as a :class:`CubeMap`.
    nonfinite : ``"error"`` (default): NaN/Inf texels are an error naming how many and where;
        ``"zero"`` replaces them with 0, with a warning saying so (``fix_nonfinite=True`` is
        the same as ``"zero"``).
    negative : the same for texels with a negative channel (radiance is never negative).
    """
    return load_env_layout(path, layout, fix_nonfinite, nonfinite=nonfinite, negative=negative)[0]


def _layout_image(env: EnvMap, layout: str, size: int | None) -> EnvMap:
    from ..envmap import convert

    target = "cube" if layout in CUBE_FILE_LAYOUTS else layout
    if size is None and env.layout == target:
        return env
    return convert(env, target, size)


def save_env(
    env: EnvMap,
    path: str | os.PathLike[str],
    layout: str | None = None,
    size: int | None = None,
) -> list[Path]:
    """Write ``env`` to ``path`` in ``layout`` (default: its own; cubes default to hcross).

    Converts first when the layout or ``size`` differs (:func:`envshade.envmap.convert`). For
    ``faces``, ``path`` is a name stem (an image extension on it picks the format, default
    .hdr) and six files are written. All files are written atomically: on any error none is
    left behind. Returns the paths written.
    """
    from ..checks import as_instance

    as_instance("env", env, EnvMap, "e.g. envshade.envmap.LatLongMap(array)")
    p = Path(path)
    if layout is None:
        layout = "hcross" if env.layout == "cube" else env.layout
    if layout == "cube":
        layout = "hcross"
    if layout not in ALL_LAYOUTS:
        raise EnvshadeError(
            f"unknown environment layout {layout!r}: use one of {', '.join(ALL_LAYOUTS)}"
        )
    out = _layout_image(env, layout, size)
    if layout == "faces":
        ext = p.suffix if p.suffix.lower() in IMAGE_EXTENSIONS else ".hdr"
        stem = p.with_suffix("") if p.suffix.lower() in IMAGE_EXTENSIONS else p
        paths = face_paths(stem, ext)
        with ExitStack() as stack:
            tmps = [stack.enter_context(atomic_path(q)) for q in paths]
            for tmp, face in zip(tmps, out.data, strict=True):
                write_image(tmp, face)
        return paths
    img = pack_cube(out.data, layout) if layout in CUBE_ARRANGEMENTS else out.data
    return [write_image(p, img)]
