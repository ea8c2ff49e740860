"""Image files through OpenImageIO: float32 linear RGB in, tone-mapped sRGB or float out.

Readable and writable: .hdr (Radiance RGBE), .exr (OpenEXR, float32), .png, .jpg/.jpeg,
.tif/.tiff. 8-bit and 16-bit integer files are decoded from sRGB to linear on read; .png and .jpg
outputs are exposed, tone-mapped and sRGB-encoded on write; .hdr, .exr and float .tif keep linear
radiance untouched.

Layout record: :func:`write_image` can store the name of an environment layout in the file and
:func:`read_layout` reads it back. OpenEXR and PNG keep it as the string header attribute
``envshade:layout``; TIFF and JPEG as the image description ``envshade:layout=NAME``.
OpenImageIO's Radiance writer has no way to add a header line, so the ``.hdr`` file is patched
after writing: the line ``ENVSHADE_LAYOUT=NAME`` goes right after the ``#?RADIANCE`` magic,
before ``FORMAT=``: Radiance headers allow any ``VARIABLE=value`` line, but readers built on
Bruce Walter's original rgbe.c want the blank line right after ``FORMAT=``, so nothing may
follow it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._imaging import srgb_decode, to_uint8, tonemap
from ..errors import EnvshadeError
from .atomic import atomic_path, write_bytes
from .textfiles import require_file

__all__ = [
    "read_image",
    "read_layout",
    "write_image",
    "pil_bytes",
    "IMAGE_EXTENSIONS",
    "FLOAT_EXTENSIONS",
]

FLOAT_EXTENSIONS = (".hdr", ".exr", ".tif", ".tiff")
LDR_EXTENSIONS = (".png", ".jpg", ".jpeg")
IMAGE_EXTENSIONS = FLOAT_EXTENSIONS + LDR_EXTENSIONS
#: Header attribute (OpenEXR, PNG), image description prefix (TIFF, JPEG) and Radiance header
#: variable that hold the layout name (see the module docstring).
LAYOUT_ATTRIBUTE = "envshade:layout"
_DESCRIPTION_FORMATS = (".tif", ".tiff", ".jpg", ".jpeg")
HDR_LAYOUT_VARIABLE = b"ENVSHADE_LAYOUT="
_HDR_HEADER_LIMIT = 1 << 16  # bytes read to find the end of a Radiance header


def _oiio():  # type: ignore[no-untyped-def]
    import OpenImageIO as oiio

    return oiio


def read_image(path: str | os.PathLike[str], keep_alpha: bool = False) -> NDArray[np.float32]:
    """Read an image as float32 linear RGB, (H, W, 3) (or (H, W, 4) with ``keep_alpha``).

    Greyscale becomes three equal channels. Integer-valued files (8/16-bit PNG, JPEG, TIFF)
    are decoded from sRGB. Raises EnvshadeError naming the file on any read problem.
    """
    oiio = _oiio()
    p = Path(path)
    require_file(p)
    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        msg = oiio.geterror().strip().splitlines()
        raise EnvshadeError(f"{p}: not a readable image ({msg[-1] if msg else 'unknown format'})")
    try:
        spec = inp.spec()
        integer = spec.format.basetype not in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
        data = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
        err = inp.geterror()
    finally:
        inp.close()
    if data is None or err or not isinstance(data, np.ndarray):
        raise EnvshadeError(f"{p}: could not decode the image data ({err.strip() or 'truncated?'})")
    img = np.asarray(data, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    alpha = img[..., 3:4] if spec.nchannels >= 4 else None
    if spec.nchannels == 1 or spec.nchannels == 2:
        rgb = np.repeat(img[..., :1], 3, axis=-1)
    else:
        rgb = img[..., :3]
    if integer:
        rgb = srgb_decode(rgb)
    if keep_alpha:
        a = alpha if alpha is not None else np.ones(rgb.shape[:2] + (1,), np.float32)
        rgb = np.concatenate([rgb, a], axis=-1)
    return np.ascontiguousarray(rgb, dtype=np.float32)


def read_layout(path: str | os.PathLike[str]) -> str | None:
    """The environment layout recorded in an image file's header, or None (no record).

    Reads the header only. None also for files that cannot be read (:func:`read_image` then
    reports the problem).
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in IMAGE_EXTENSIONS or not p.is_file():
        return None
    if ext == ".hdr":
        return _read_hdr_layout(p)
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        oiio.geterror()  # clear it; read_image reports the problem
        return None
    try:
        spec = inp.spec()
        if ext in _DESCRIPTION_FORMATS:
            text = spec.getattribute("ImageDescription")
            prefix = LAYOUT_ATTRIBUTE + "="
            ours = isinstance(text, str) and text.startswith(prefix)
            value = text[len(prefix) :] if ours else None
        else:
            value = spec.getattribute(LAYOUT_ATTRIBUTE)
    finally:
        inp.close()
    return value.strip() if isinstance(value, str) and value.strip() else None


def _read_hdr_layout(p: Path) -> str | None:
    with open(p, "rb") as f:
        head = f.read(_HDR_HEADER_LIMIT)
    if not head.startswith(b"#?"):
        return None
    end = head.find(b"\n\n")
    for line in head[: end if end >= 0 else len(head)].split(b"\n")[1:]:
        if line.startswith(HDR_LAYOUT_VARIABLE):
            return line[len(HDR_LAYOUT_VARIABLE) :].strip().decode("ascii", "replace") or None
    return None


def _patch_hdr_layout(p: Path, layout: str) -> None:
    """Insert ``ENVSHADE_LAYOUT=layout`` after the magic line of the Radiance file ``p``."""
    if not layout.isascii() or not layout.replace("-", "_").isidentifier():
        raise EnvshadeError(f"{p}: layout record {layout!r} must be a plain name")
    data = p.read_bytes()
    first = data.find(b"\n")
    if not data.startswith(b"#?") or first < 0:
        raise EnvshadeError(f"{p}: the Radiance writer gave no header to record the layout in")
    line = HDR_LAYOUT_VARIABLE + layout.encode("ascii") + b"\n"
    p.write_bytes(data[: first + 1] + line + data[first + 1 :])


def write_image(
    path: str | os.PathLike[str],
    image: ArrayLike,
    exposure: float = 0.0,
    tonemap_op: str = "aces",
    layout: str | None = None,
) -> Path:
    """Write an (H, W, C) linear image atomically; returns the path written.

    .hdr/.exr/.tif store linear float radiance (exposure and tone map are ignored); .png/.jpg
    store ``tonemap(image, exposure, tonemap_op)`` sRGB-encoded in 8 bits. ``layout``, an
    environment layout name, is recorded in the file's header (see the module docstring;
    :func:`read_layout` reads it).
    """
    oiio = _oiio()
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in IMAGE_EXTENSIONS:
        raise EnvshadeError(
            f"{p}: unsupported image extension {ext or '(none)'}; use one of "
            + ", ".join(IMAGE_EXTENSIONS)
        )
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if ext == ".hdr" and img.shape[-1] != 3:
        img = np.repeat(img[..., :1], 3, -1) if img.shape[-1] == 1 else img[..., :3]
    h, w, c = img.shape
    if ext in LDR_EXTENSIONS:
        if ext != ".png" and c == 4:
            img, c = img[..., :3], 3
        pix = to_uint8(tonemap(img, exposure, tonemap_op))
        spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    else:
        pix = np.ascontiguousarray(img)
        spec = oiio.ImageSpec(w, h, c, oiio.FLOAT)
    if ext in (".exr",):
        spec.attribute("compression", "zip")
    if ext in (".tif", ".tiff"):
        # libtiff's EXIF directory write fails on close (OpenImageIO 3.2) and sets the error
        # state that _oiio_write checks; an environment map carries no EXIF.
        spec.attribute("tiff:write_exif", 0)
    if ext in LDR_EXTENSIONS:
        # libjpeg inside OpenImageIO ends the process on a write error, and neither its PNG
        # writer nor Pillow's file encoders report a failed last flush: encode in memory,
        # write with Python's checked I/O.
        fmt, opts = ("PNG", {}) if ext == ".png" else ("JPEG", {"quality": 95})
        if layout is not None:
            opts.update(_pil_layout_record(fmt, layout))
        write_bytes(p, pil_bytes([pix[..., 0] if c == 1 else pix], fmt, **opts))
        return p
    if layout is not None and ext in _DESCRIPTION_FORMATS:
        spec.attribute("ImageDescription", f"{LAYOUT_ATTRIBUTE}={layout}")
    elif layout is not None and ext != ".hdr":
        spec.attribute(LAYOUT_ATTRIBUTE, layout)
    with atomic_path(p) as tmp:
        _oiio_write(oiio, tmp, spec, pix)
        if layout is not None and ext == ".hdr":
            _patch_hdr_layout(tmp, layout)
    return p


def _pil_layout_record(fmt: str, layout: str) -> dict[str, Any]:
    """Pillow save options that record ``layout`` where :func:`read_layout` looks for it: a PNG
    text chunk named LAYOUT_ATTRIBUTE, a JPEG's EXIF ImageDescription."""
    from PIL import Image, PngImagePlugin

    if fmt == "PNG":
        info = PngImagePlugin.PngInfo()
        info.add_text(LAYOUT_ATTRIBUTE, layout)
        return {"pnginfo": info}
    exif = Image.Exif()
    exif[0x010E] = f"{LAYOUT_ATTRIBUTE}={layout}"  # ImageDescription
    return {"exif": exif.tobytes()}


def pil_bytes(frames: Sequence[ArrayLike], fmt: str, **params: Any) -> bytes:
    """Encode 8-bit frames ((H, W) or (H, W, 3|4) uint8) with Pillow in memory (several frames:
    an animation, e.g. GIF with ``duration`` and ``loop``). Write the result with
    :func:`envshade.io.atomic.write_bytes`: Pillow's file encoders ignore short writes."""
    import io

    from PIL import Image

    ims = [Image.fromarray(np.asarray(f)) for f in frames]
    buf = io.BytesIO()
    if len(ims) > 1:
        params = {"save_all": True, "append_images": ims[1:], **params}
    ims[0].save(buf, format=fmt, **params)
    return buf.getvalue()


def _oiio_write(oiio, tmp: Path, spec, pix: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    """Write ``pix`` with OpenImageIO; its error state (some writers return True) raises."""
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise EnvshadeError(f"{tmp}: cannot write ({oiio.geterror().strip()})")
    ok = out.open(str(tmp), spec) and out.write_image(pix)
    err = out.geterror()
    ok = out.close() and ok
    err = (err + "\n" + out.geterror()).strip()
    if ok and not err:  # a failed last flush goes unreported on close: read the file back
        err = _unreadable(oiio, tmp, spec)
    if not ok or err:
        first = err.splitlines()[0] if err else "unknown error"
        raise EnvshadeError(f"{tmp}: cannot write (OpenImageIO: {first}); nothing was written")


def _unreadable(oiio, tmp: Path, spec) -> str:  # type: ignore[no-untyped-def]
    """'' if ``tmp`` decodes whole with ``spec``'s size, else what is wrong with it."""
    inp = oiio.ImageInput.open(str(tmp))
    if inp is None:
        return oiio.geterror().strip() or "the file written cannot be read back"
    try:
        got = inp.spec()
        data = inp.read_image(0, 0, 0, got.nchannels, oiio.FLOAT)
        err = inp.geterror().strip()
    finally:
        inp.close()
    if data is None or err or (got.width, got.height) != (spec.width, spec.height):
        return f"the file written reads back broken, is the disk full? ({err or 'truncated'})"
    return ""
