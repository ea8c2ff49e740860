"""display.frag.glsl (the viewer's tone map) against its twin, envshade._imaging.tonemap."""

from __future__ import annotations

import numpy as np
import pytest

from envshade._imaging import srgb_encode, tonemap

from ..conftest import requires_gl


@requires_gl
@pytest.mark.parametrize("operator", ["clamp", "reinhard", "aces"])
@pytest.mark.parametrize("exposure", [0.0, -1.5, 2.25])
def test_display_pass_is_tonemap_then_srgb(operator: str, exposure: float) -> None:
    from envshade.render.gl.context import get_context, load_shader

    ctx = get_context()
    rng = np.random.default_rng(3)
    w, h = 64, 16
    x = np.exp(rng.normal(-1.0, 3.0, (h, w, 3))).astype(np.float32)
    x[0, :8] = [[-1, 0, 0], [np.nan, 1, 2], [np.inf, 0.5, 0], [1e6, 0, 0]] * 2
    x[1, :4] = 0.0031308 / 2**exposure  # the sRGB knee
    src = ctx.texture((w, h), 4, np.dstack([x, np.ones((h, w))]).astype("f4").tobytes(), dtype="f4")
    prog = ctx.program(
        vertex_shader=load_shader("fullscreen.vert.glsl"),
        fragment_shader=load_shader("display.frag.glsl"),
    )
    src.use(0)
    prog["u_frame"].value = 0
    prog["u_exposure"].value = exposure
    prog["u_operator"].value = {"clamp": 0, "reinhard": 1, "aces": 2}[operator]
    out = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer([out])
    fbo.use()
    ctx.viewport = (0, 0, w, h)
    ctx.vertex_array(prog, []).render(vertices=3)
    got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)
    want = srgb_encode(tonemap(x, exposure, operator))
    assert np.all(np.isfinite(got))
    assert np.abs(got[..., :3] - want).max() < 2e-5
    for o in (fbo, out, src, prog):
        o.release()
