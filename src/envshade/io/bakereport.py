"""``report.png`` of ``envshade bake --report``: titled panels, heat maps and their legend.

Layout (lat-long views, ``height`` x 2 height each), three rows of two panels:

1. the input with the extracted lights (green marks) | brute-force irradiance (the reference);
2. SH irradiance | the irradiance of the method that was used (``--method``);
3. relative error of SH | relative error of that method, against brute force.

Irradiance panels share one exposure (the reference's); the heat maps run black (0) - red -
yellow - white (>= 10 %), with a legend bar under them. Titles and legend text are drawn with
Pillow's default font.
"""

from __future__ import annotations

import io
import math

import numpy as np
from numpy.typing import NDArray

from .._imaging import to_uint8, tonemap
from ..conventions import latlong_dir_to_uv
from ..envmap import EnvMap, LatLongMap
from ..light.bake import Bake
from ..light.irradiance import relative_error
from ..light.specular import cube_to_latlong

__all__ = ["report_image", "HEAT_MAX"]

#: Relative error shown as white (and above).
HEAT_MAX = 0.10
_TITLE = 18  # pixels of title band above each panel
_LEGEND = 34  # pixels of the legend band at the bottom


def _heat(x: NDArray) -> NDArray[np.float32]:
    """Relative error 0 .. HEAT_MAX (and above) -> black, red, yellow, white (display-linear)."""
    t = np.clip(np.asarray(x) / HEAT_MAX, 0.0, 1.0)[..., None]
    r = np.clip(3.0 * t, 0, 1)
    g = np.clip(3.0 * t - 1.0, 0, 1)
    b = np.clip(3.0 * t - 2.0, 0, 1)
    return np.concatenate([r, g, b], axis=-1).astype(np.float32)


def _expose(img: NDArray, ref: NDArray) -> NDArray[np.float32]:
    # Reinhard's key: map the log-average luminance of ``ref`` to 0.18.
    key = float(np.exp(np.mean(np.log(np.maximum(ref.mean(axis=-1), 0.0) + 1e-6))))
    return tonemap(img, math.log2(0.18 / max(key, 1e-6)))


def _panels(result: Bake, env: EnvMap, h: int) -> list[tuple[str, NDArray[np.float32]]]:
    w = 2 * h
    dirs = LatLongMap(np.zeros((h, w, 1), np.float32)).directions()
    src = env.sample(dirs.reshape(-1, 3)).reshape(h, w, -1)[..., :3]
    assert result.brute is not None and result.sh_map is not None
    method = result.options.method
    used = result.method_map if result.method_map is not None else result.brute
    brute = cube_to_latlong(result.brute, h).data[..., :3]
    shm = cube_to_latlong(result.sh_map, h).data[..., :3]
    usedm = cube_to_latlong(used, h).data[..., :3]
    left = _expose(src, src)
    if result.report_lights is not None:
        u, v = latlong_dir_to_uv(result.report_lights.directions)
        cx = np.minimum((u * w).astype(int), w - 1)
        cy = np.minimum((v * h).astype(int), h - 1)
        for x, y in zip(cx, cy, strict=True):
            left[max(0, y - 1) : y + 2, max(0, x - 1) : x + 2] = (0.0, 1.0, 0.0)
    e_sh, e_used = result.errors.get("sh", {}), result.errors.get(method, {})

    def pct(e: dict[str, float]) -> str:
        return f"mean {100 * e.get('mean', 0):.2f} %, max {100 * e.get('max', 0):.1f} %"

    order = result.options.sh_order
    return [
        (f"input, {len(cx) if result.report_lights is not None else 0} lights (green)", left),
        ("brute-force irradiance (reference)", _expose(brute, brute)),
        (f"SH irradiance (order {order}, window {result.options.sh_window})", _expose(shm, brute)),
        (f"{method} irradiance (the map written)", _expose(usedm, brute)),
        (f"SH error: {pct(e_sh)}", _heat(relative_error(shm, brute))),
        (f"{method} error: {pct(e_used)}", _heat(relative_error(usedm, brute))),
    ]


def report_image(result: Bake, env: EnvMap, height: int = 256) -> bytes:
    """PNG bytes of the report (see the module docstring); panels ``height`` x 2 height."""
    from PIL import Image, ImageDraw

    h, w = height, 2 * height
    panels = _panels(result, env, h)
    rows = (len(panels) + 1) // 2
    img = np.zeros((rows * (h + _TITLE) + _LEGEND, 2 * w, 3), np.uint8)
    for i, (_, px) in enumerate(panels):
        r, c = divmod(i, 2)
        y0 = r * (h + _TITLE) + _TITLE
        img[y0 : y0 + h, c * w : (c + 1) * w] = to_uint8(px)
    # Legend: the heat ramp under the error panels.
    y0 = rows * (h + _TITLE) + 4
    ramp = _heat(np.linspace(0.0, HEAT_MAX, w - 80))
    img[y0 : y0 + 12, w + 40 : 2 * w - 40] = to_uint8(np.broadcast_to(ramp, (12,) + ramp.shape))
    pil = Image.fromarray(img)
    draw = ImageDraw.Draw(pil)
    for i, (title, _) in enumerate(panels):
        r, c = divmod(i, 2)
        draw.text((c * w + 6, r * (h + _TITLE) + 3), title, fill=(235, 235, 235))
    ty = y0 + 14
    for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
        x = w + 40 + int(frac * (w - 81))
        label = (">= " if frac == 1.0 else "") + f"{100 * frac * HEAT_MAX:.1f} %"
        draw.text((min(x - 8, 2 * w - 56), ty), label, fill=(235, 235, 235))
    draw.text((6, y0), "relative error vs brute force (max over channels):", fill=(235, 235, 235))
    buf = io.BytesIO()
    pil.save(buf, format="PNG")
    return buf.getvalue()
