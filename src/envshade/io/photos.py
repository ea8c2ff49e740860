"""Photos of a bracket (8-bit JPEG/PNG/TIFF through Pillow) with their EXIF exposure data, and
camera response files (JSON or CSV). File formats only; the computation is in envshade.capture.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError
from .atomic import atomic_path

__all__ = ["Photo", "read_photo", "read_photos", "read_response", "write_response"]

_EXIF_IFD = 0x8769
_EXPOSURE_TIME, _FNUMBER, _ISO = 33434, 33437, 34855


@dataclass(frozen=True)
class Photo:
    """One photo: ``pixels`` (H, W, 3) uint8 as stored (not decoded), EXIF numbers or None."""

    path: Path
    pixels: NDArray[np.uint8]
    exposure_time: float | None
    f_number: float | None
    iso: float | None


def _number(v: Any) -> float | None:
    if isinstance(v, tuple | list):
        v = v[0] if v else None
    try:
        x = float(v)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return x if np.isfinite(x) and x > 0 else None


def read_photo(path: str | os.PathLike[str]) -> Photo:
    """Read an 8-bit photo and its EXIF ExposureTime, FNumber and ISO (None when absent)."""
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise EnvshadeError(f"{p}: no such file")
    try:
        with Image.open(p) as im:
            mode = im.mode
            if mode not in ("RGB", "RGBA", "L", "P", "LA", "CMYK", "YCbCr"):
                raise EnvshadeError(f"{p}: {mode} photos are not supported; use 8-bit photos")
            pixels = np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
            exif = im.getexif()
    except UnidentifiedImageError as exc:
        raise EnvshadeError(f"{p}: not a readable photo") from exc
    sub = exif.get_ifd(_EXIF_IFD) if exif else {}
    iso = sub.get(_ISO, exif.get(_ISO) if exif else None)
    return Photo(
        p,
        pixels,
        _number(sub.get(_EXPOSURE_TIME, exif.get(_EXPOSURE_TIME) if exif else None)),
        _number(sub.get(_FNUMBER, exif.get(_FNUMBER) if exif else None)),
        _number(iso),
    )


def read_photos(
    paths: list[str | os.PathLike[str]], exposures: list[float] | None = None
) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """Photos (P, H, W, 3) uint8 and relative exposures (P,) of a bracket.

    Without ``exposures``, each photo's EXIF ExposureTime t is used, times ISO / N^2 relative
    to the first photo when the aperture N or the ISO vary (so the unit stays seconds at the
    first photo's settings). Raises EnvshadeError for photos of different sizes and for a
    photo without ExposureTime.
    """
    photos = [read_photo(p) for p in paths]
    if not photos:
        raise EnvshadeError("no photos given")
    shape = photos[0].pixels.shape
    for ph in photos[1:]:
        if ph.pixels.shape != shape:
            raise EnvshadeError(
                f"{ph.path}: {ph.pixels.shape[1]}x{ph.pixels.shape[0]} but {photos[0].path} is "
                f"{shape[1]}x{shape[0]}; a bracket needs photos of one size"
            )
    if exposures is not None:
        if len(exposures) != len(photos):
            raise EnvshadeError(f"{len(photos)} photos but {len(exposures)} --exposures")
        t = np.asarray(exposures, dtype=np.float64)
    else:
        missing = [ph.path for ph in photos if ph.exposure_time is None]
        if missing:
            raise EnvshadeError(
                f"{missing[0]}: no EXIF ExposureTime; give the exposures with --exposures T1,T2,..."
            )
        t = np.array([ph.exposure_time for ph in photos], dtype=np.float64)
        f0, iso0 = photos[0].f_number, photos[0].iso
        for k, ph in enumerate(photos):
            if f0 and ph.f_number:
                t[k] *= (f0 / ph.f_number) ** 2
            if iso0 and ph.iso:
                t[k] *= ph.iso / iso0
    return np.stack([ph.pixels for ph in photos]), t


def write_response(path: str | os.PathLike[str], record: dict[str, Any]) -> Path:
    """Write a response record (:func:`envshade.capture.response_record`) as .json or .csv.

    CSV: a header ``value,g0,g1,...`` and one row per pixel value (ln exposure per channel).
    """
    p = Path(path)
    g = np.asarray(record["log_exposure"], dtype=np.float64).T  # (256, C)
    if p.suffix.lower() == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["value", *[f"g{c}" for c in range(g.shape[1])]])
        for z in range(g.shape[0]):
            w.writerow([z, *[repr(float(v)) for v in g[z]]])
        text = buf.getvalue()
    elif p.suffix.lower() == ".json":
        text = json.dumps(record, indent=1) + "\n"
    else:
        raise EnvshadeError(f"{p}: a response file is .json or .csv")
    with atomic_path(p) as tmp:
        tmp.write_text(text)
    return p


def read_response(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """Read a response file (.json written by :func:`write_response`, or .csv): g (256, C)."""
    p = Path(path)
    if not p.is_file():
        raise EnvshadeError(f"{p}: no such response file")
    try:
        if p.suffix.lower() == ".csv":
            rows = list(csv.reader(p.read_text().splitlines()))
            body = rows[1:] if rows and not _numeric(rows[0][0]) else rows
            g = np.array([[float(v) for v in r[1:]] for r in body if r], dtype=np.float64)
        else:
            rec = json.loads(p.read_text())
            g = np.asarray(rec["log_exposure"], dtype=np.float64).T
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise EnvshadeError(f"{p}: not a response file ({exc})") from exc
    if g.ndim != 2 or g.shape[0] != 256 or g.shape[1] < 1 or not np.all(np.isfinite(g)):
        raise EnvshadeError(f"{p}: a response has 256 finite values per channel")
    return g


def _numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True
