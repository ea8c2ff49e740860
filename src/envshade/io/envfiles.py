"""Environment-map files: save any layout with a record of it, load any layout.

Layouts on disk (see :mod:`envshade.envmap`): ``latlong`` (2:1), ``hcross`` (4:3), ``vcross``
(3:4), ``hstrip`` (6:1), ``vstrip`` (1:6), ``faces`` (six files ``NAME_px.EXT`` ...
``NAME_nz.EXT``), ``mirrorball``, ``angular``, ``spheremap``, ``octahedral`` (1:1),
``paraboloid`` (2:1). Radiance is read and written untouched (linear float for .hdr/.exr/.tif).

Which layout a file is read as, in order: the layout the file records (:func:`save_env` writes
it: header attribute or Radiance header line, :mod:`envshade.io.images`); the face names of
``faces``; the caller's hint (``layout=``, ``--layout`` on the command line, ``layout`` in a
scene's ``[environment]``); the aspect ratio. A hint that contradicts a record is an error.
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..conventions import CUBE_FACE_NAMES, CUBE_FACE_SUFFIXES
from ..envmap import (
    ALL_LAYOUTS,
    CUBE_ARRANGEMENTS,
    CUBE_FILE_LAYOUTS,
    CubeMap,
    EnvMap,
    LatLongMap,
    make_env,
    pack_cube,
)
from ..errors import EnvshadeError
from .atomic import atomic_paths
from .images import IMAGE_EXTENSIONS, read_image, read_layout, write_image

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


def _given(option: str, value: str) -> str:
    """How the hint reads in a message: ``layout='x'``, ``--layout x``, ``layout = "x"``."""
    if option.endswith("="):
        return f"{option}{value!r}"
    if option.startswith("-"):
        return f"{option} {value}"
    return f'{option} = "{value}"'


def _check_layout_name(layout: object, option: str) -> str:
    names = [n for n in ALL_LAYOUTS if n != "cube"]
    if layout == "cube":
        raise EnvshadeError(
            f"{_given(option, layout)}: 'cube' is the in-memory layout; a cube file is "
            f"{', '.join(CUBE_FILE_LAYOUTS)}"
        )
    if not isinstance(layout, str) or (layout != "auto" and layout not in names):
        shown = _given(option, layout) if isinstance(layout, str) else f"{option} {layout!r}"
        raise EnvshadeError(f"{shown} is not a layout; use one of auto, {', '.join(names)}")
    return layout


def detect_layout(
    path: str | os.PathLike[str], width: int, height: int, *, option: str = "layout="
) -> str:
    """Layout of a width x height image from its aspect ratio (2:1, 4:3, 3:4, 6:1, 1:6).

    option : how the error message names the layout hint (the CLI passes ``--layout``).
    """
    for (aw, ah), name in AUTO_ASPECTS.items():
        if width * ah == height * aw and (name == "latlong" or width % aw == 0):
            return name
    hint = (
        f"name its layout (mirrorball, angular, spheremap or octahedral) with {option}"
        if width == height
        else "expected 2:1 (latlong), 4:3 (hcross), 3:4 (vcross), 6:1 (hstrip) or 1:6 (vstrip),"
        f" or name the layout with {option}"
    )
    raise EnvshadeError(f"{path}: cannot detect the layout of a {width}x{height} image; {hint}")


def face_paths(stem: str | os.PathLike[str], ext: str = ".hdr") -> list[Path]:
    """The six file names of the ``faces`` layout: STEM_px.EXT ... STEM_nz.EXT."""
    s = Path(stem)
    return [s.with_name(f"{s.name}_{suf}{ext}") for suf in CUBE_FACE_SUFFIXES]


def _face_stem(path: Path) -> tuple[Path, bool]:
    """(stem, True if ``path`` names one face): "sky", "sky.hdr" and "sky_px.hdr" give "sky"."""
    stem = path.with_suffix("") if path.suffix.lower() in IMAGE_EXTENSIONS else path
    for suf in CUBE_FACE_SUFFIXES:
        if stem.name.endswith("_" + suf):
            return stem.with_name(stem.name[: -len(suf) - 1]), True
    return stem, False


def _find_faces(path: Path) -> list[Path] | None:
    # PATH may be the stem ("sky"), a stem with extension ("sky.hdr") or one face ("sky_px.hdr").
    ext = path.suffix
    stem, _ = _face_stem(path)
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
    texels: NDArray[np.bool_] = np.asarray(bad.any(axis=-1))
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


def _recorded_layout(p: Path, hint: str, option: str) -> tuple[str, str]:
    """(layout to read ``p`` as, or "auto"; why), from the file's own record, else the hint.

    A hint that contradicts the record is an error; without a record the hint rules.
    """
    recorded = read_layout(p) if p.is_file() else None
    if recorded is None:
        return hint, f"{_given(option, hint)} asked for it"
    if recorded not in ALL_LAYOUTS or recorded == "cube":
        raise EnvshadeError(f"{p}: the file records an unknown layout {recorded!r}")
    if hint not in ("auto", recorded):
        raise EnvshadeError(
            f"{p}: {_given(option, hint)} contradicts the layout the file records "
            f"({recorded}); drop the hint or pass {_given(option, recorded)}"
        )
    return recorded, "the file records it"


def _load_faces(paths: list[Path], nonfinite: str, negative: str) -> CubeMap:
    faces: list[NDArray[np.float32]] = []
    for q, fname in zip(paths, CUBE_FACE_NAMES, strict=True):
        recorded = read_layout(q)
        if recorded not in (None, "faces"):
            raise EnvshadeError(f"{q}: records the layout {recorded}, not a face of a cube")
        img = read_image(q)
        if img.shape[0] != img.shape[1] or (faces and img.shape != faces[0].shape):
            raise EnvshadeError(
                f"{q}: face {fname} is {img.shape[1]}x{img.shape[0]}; the six faces must be "
                "equal squares"
            )
        faces.append(_check_finite(q, img, nonfinite, negative))
    return CubeMap(np.stack(faces))


def load_env_layout(
    path: str | os.PathLike[str] | None = None,
    layout: str = "auto",
    fix_nonfinite: bool = False,
    *,
    option: str = "layout=",
    nonfinite: str | None = None,
    negative: str = "error",
) -> tuple[EnvMap, str]:
    """Like :func:`load_env`, also returning the layout name the file was read as."""
    from ..checks import mark_finite

    policies = _policies(fix_nonfinite, nonfinite, negative)
    env, name = _load_env_layout(path, layout, option, *policies)
    mark_finite(env)  # checked here: public functions need not scan it again
    return env, name


def _load_env_layout(
    path: str | os.PathLike[str] | None, layout: str, option: str, nonfinite: str, negative: str
) -> tuple[EnvMap, str]:
    if path is None:
        return _default_env(), "latlong"
    hint = _check_layout_name(layout, option)
    p = Path(path)
    found, why = _recorded_layout(p, hint, option)
    if found == "faces" or (found == "auto" and (not p.is_file() or _face_stem(p)[1])):
        paths = _find_faces(p)
        if paths is not None:
            return _load_faces(paths, nonfinite, negative), "faces"
        if found == "faces":
            stem = _face_stem(p)[0].name
            raise EnvshadeError(
                f"{p}: the faces layout needs six files {stem}_px.EXT ... {stem}_nz.EXT"
            )
    img = read_image(p)
    h, w = img.shape[:2]
    if found == "auto":
        found = detect_layout(p, w, h, option=option)
        why = "from its aspect ratio"
    img = _check_finite(p, img, nonfinite, negative)
    try:
        return make_env(found, img), found
    except ValueError as exc:
        raise EnvshadeError(f"{p}: cannot read a {w}x{h} image as {found} ({why}): {exc}") from exc


def load_env(
    path: str | os.PathLike[str] | None = None,
    layout: str = "auto",
    fix_nonfinite: bool = False,
    *,
    option: str = "layout=",
    nonfinite: str | None = None,
    negative: str = "error",
) -> EnvMap:
    """Load an environment map in any layout; with no path, the embedded ``studio.hdr``.

    The layout a file records (written by :func:`save_env`: a header attribute, a Radiance
    header line, or the face names of ``faces``) is used first.
    layout : a hint for files with no record. ``auto`` detects it from the aspect ratio (2:1
        latlong, 4:3 hcross, 3:4 vcross, 6:1 hstrip, 1:6 vstrip; ``PATH_px.EXT`` ... six files
        are ``faces``); 1:1 probes and the 2:1 paraboloid need the name. A hint that
        contradicts the record is an error. Cube arrangements load as a :class:`CubeMap`.
    option : how error messages name the hint (``layout=``; the CLI passes ``--layout``).
    nonfinite : ``"error"`` (default): NaN/Inf texels are an error naming how many and where;
        ``"zero"`` replaces them with 0, with a warning saying so (``fix_nonfinite=True`` is
        the same as ``"zero"``).
    negative : the same for texels with a negative channel (radiance is never negative).
    """
    return load_env_layout(
        path, layout, fix_nonfinite, option=option, nonfinite=nonfinite, negative=negative
    )[0]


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

    The file records its layout (.exr, .png: header attribute ``envshade:layout``; .hdr: the
    header line ``ENVSHADE_LAYOUT=``; .tif, .jpg: the image description; see
    :mod:`envshade.io.images`), so :func:`load_env` reads it back as written with no hint.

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
        with atomic_paths(paths) as tmps:  # all six written before the first is renamed
            for tmp, face in zip(tmps, out.data, strict=True):
                write_image(tmp, face, layout="faces")
        return paths
    img = pack_cube(out.data, layout) if layout in CUBE_ARRANGEMENTS else out.data
    return [write_image(p, img, layout=layout)]
