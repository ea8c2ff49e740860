"""Image files through OpenImageIO: float32 linear RGB in, tone-mapped sRGB or float out.

Readable and writable: .hdr (Radiance RGBE), .exr (OpenEXR, float32), .png, .jpg/.jpeg,
.tif/.tiff. 8-bit and 16-bit integer files are decoded from sRGB to linear on read; .png and .jpg
outputs are exposed, tone-mapped and sRGB-encoded on write; .hdr, .exr and float .tif keep linear
radiance untouched.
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

__all__ = ["read_image", "write_image", "pil_bytes", "IMAGE_EXTENSIONS", "FLOAT_EXTENSIONS"]

FLOAT_EXTENSIONS = (".hdr", ".exr", ".tif", ".tiff")
LDR_EXTENSIONS = (".png", ".jpg", ".jpeg")
IMAGE_EXTENSIONS = FLOAT_EXTENSIONS + LDR_EXTENSIONS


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


def write_image(
    path: str | os.PathLike[str],
    image: ArrayLike,
    exposure: float = 0.0,
    tonemap_op: str = "aces",
) -> Path:
    """Write an (H, W, C) linear image atomically; returns the path written.

    .hdr/.exr/.tif store linear float radiance (exposure and tone map are ignored); .png/.jpg
    store ``tonemap(image, exposure, tonemap_op)`` sRGB-encoded in 8 bits.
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
    if ext in LDR_EXTENSIONS:
        # libjpeg inside OpenImageIO ends the process on a write error, and neither its PNG
        # writer nor Pillow's file encoders report a failed last flush: encode in memory,
        # write with Python's checked I/O.
        fmt, opts = ("PNG", {}) if ext == ".png" else ("JPEG", {"quality": 95})
        write_bytes(p, pil_bytes([pix[..., 0] if c == 1 else pix], fmt, **opts))
        return p
    with atomic_path(p) as tmp:
        _oiio_write(oiio, tmp, spec, pix)
    return p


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
