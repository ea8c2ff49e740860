"""The demo scene: what ``envshade demo`` renders."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .geom import teapot
from .io import load_env, write_image
from .render import get_renderer, orbit_camera

__all__ = ["render_demo", "DEMO_CAMERA"]

#: Three-quarter view of the teapot (Y-up; it spans y in [0, 3.15], spout toward +X).
DEMO_CAMERA = orbit_camera(np.radians(25.0), np.radians(18.0), 8.0, target=(0.0, 1.45, 0.0))


def render_demo(out_dir: str | Path = "out", size: tuple[int, int] = (1024, 768)) -> list[Path]:
    """Render the demo images into ``out_dir``; returns the paths written."""
    out = Path(out_dir)
    env = load_env()
    mesh = teapot(24)
    img = get_renderer(size, 4).render(mesh, env, DEMO_CAMERA, shader="mirror")
    return [write_image(out / "teapot_mirror.png", img, exposure=0.0, tonemap_op="aces")]
