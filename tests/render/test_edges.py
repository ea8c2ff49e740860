"""Screen-space edges are continuous along the teapot's lid crease at every size.

The crease where the lid sits in the body's rim is a shallow occlusion step (the normals
bend by 18 degrees and the depth jumps by 4 % only where it faces the viewer); a depth-ratio
test drew it as a broken line. The plane-distance test finds it at any resolution: every
point of the rim's front half has an edge pixel of coverage >= 0.5 next to its projection.
"""

from __future__ import annotations

import numpy as np
import pytest

from envshade.envmap import CubeMap
from envshade.render.gl import Renderer
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA

WHITE_TOON = {
    "edges": 1,
    "outline": 0,
    "edge_color": "black",
    "diffuse_ramp": "white",
    "specular_ramp": "black",
    "edge_ramp": "white",
    "light": "0,1,0",
}
#: The body's rim, where the lid sits: radius 1.4 at height 2.45 (the Newell teapot).
RIM_RADIUS, RIM_Y = 1.4, 2.45


def _coverage(pot, size: tuple[int, int], params: dict) -> np.ndarray:  # type: ignore[no-untyped-def, type-arg]
    one = CubeMap(np.ones((6, 8, 8, 3), np.float32))
    r = Renderer(size, msaa=0)
    try:
        img = r.render(pot, one, CAMERA, shader="toon", params=params, background=(1, 1, 1))
    finally:
        r.release()
    return 1.0 - img[..., 1]  # black over white


def _along_rim(alpha: np.ndarray) -> np.ndarray:
    """Largest coverage within 2 % of the height of each projected rim point (front half)."""
    h, w = alpha.shape
    vp = CAMERA.projection(w / h) @ CAMERA.view()
    phi = np.radians(np.linspace(-60.0, 60.0, 121) + 25.0)  # facing the camera's azimuth
    pts = np.stack([RIM_RADIUS * np.sin(phi), np.full_like(phi, RIM_Y), RIM_RADIUS * np.cos(phi)])
    clip = vp @ np.vstack([pts, np.ones_like(phi)])
    col = ((clip[0] / clip[3] + 1) / 2 * w).astype(int)
    row = ((1 - clip[1] / clip[3]) / 2 * h).astype(int)
    win = max(2, int(0.02 * h))
    return np.array(
        [alpha[max(r - win, 0) : r + win, c].max() for r, c in zip(row, col, strict=True)]
    )


@requires_gl
@pytest.mark.parametrize("width", [256, 640, 1280])
def test_lid_crease_is_continuous(pot, width: int) -> None:  # type: ignore[no-untyped-def]
    alpha = _coverage(pot, (width, width * 3 // 4), WHITE_TOON)
    along = _along_rim(alpha)
    assert along.min() >= 0.5, f"{int((along < 0.5).sum())} of {along.size} rim points bare"
    soft = (alpha > 0.02) & (alpha < 0.98)
    assert soft.sum() > 0.2 * (alpha > 0.02).sum()  # anti-aliased: partial coverage


@requires_gl
def test_crease_needs_the_plane_test(pot) -> None:  # type: ignore[no-untyped-def]
    """The oracle can fail: without the step test (normal bends only) the crease breaks."""
    alpha = _coverage(pot, (256, 192), dict(WHITE_TOON, edge_depth=1.0))
    assert (_along_rim(alpha) < 0.5).mean() > 0.5
