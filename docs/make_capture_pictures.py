"""Make the README's capture pictures: PYTHONPATH=. .venv/bin/python docs/make_capture_pictures.py

A synthetic bracket of a mirror ball (tests/capture/synth.py, from the CC0 panorama venice.hdr),
the ball found by envshade.capture.find_ball, and the probe unwrapped to lat-long.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from envshade import capture
from envshade.envmap import convert, make_env
from envshade.io import write_image
from tests.capture import synth

HERE = Path(__file__).resolve().parent / "images"


def main() -> None:
    sc = synth.scene("venice")
    imgs = synth.photos(sc)
    t = np.array([float(x) for x in synth.TIMES])
    thumbs = [Image.fromarray(im).resize((160, 120), Image.LANCZOS) for im in imgs]
    strip = Image.new("RGB", (160 * len(thumbs) + 4 * (len(thumbs) - 1), 120), "white")
    for k, th in enumerate(thumbs):
        strip.paste(th, (k * 164, 0))
    strip.save(HERE / "capture_bracket.png", optimize=True)

    g = capture.recover_response(imgs, t)
    rad = capture.merge_exposures(imgs, t, g)
    cx, cy, r = capture.find_ball(rad)
    shot = Image.fromarray(imgs[3]).convert("RGB")
    draw = ImageDraw.Draw(shot)
    draw.ellipse((cx - r, cy - r, cx + r, cy + r), outline=(255, 0, 200), width=2)
    draw.line((cx - 6, cy, cx + 6, cy), fill=(255, 0, 200), width=2)
    draw.line((cx, cy - 6, cx, cy + 6), fill=(255, 0, 200), width=2)
    shot.save(HERE / "capture_ball.png", optimize=True)

    probe = capture.unwrap_ball(rad, (cx, cy, r))
    ll = convert(make_env("mirrorball", probe), "latlong", 128)
    lum = ll.data[..., :3].mean(axis=-1)
    exposure = float(np.log2(0.18 / np.median(lum[lum > 0])))
    write_image(HERE / "capture_latlong.png", ll.data, exposure=exposure)


if __name__ == "__main__":
    main()
