"""The viewer in a real headless Chromium (Selenium): its frames are `envshade render`'s.

Skipped only with ENVSHADE_SKIP_BROWSER=1 (and ENVSHADE_SKIP_GL=1, as the oracle renders
with moderngl). Chromium draws with SwiftShader on CPU-only machines: images stay small.
"""

from __future__ import annotations

import base64
import io
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from envshade.cli.main import main

from ..conftest import requires_gl

pytestmark = [
    requires_gl,
    pytest.mark.skipif(
        os.environ.get("ENVSHADE_SKIP_BROWSER") == "1", reason="ENVSHADE_SKIP_BROWSER=1"
    ),
]

SIZE = "320x240"
ENVSHADE = str(Path(sys.executable).with_name("envshade"))
CHROME_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1000,800",
]


def _chrome(tmp: Path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    assert binary and driver, "needs Debian's chromium and chromium-driver (make browser)"
    opts = webdriver.ChromeOptions()
    for flag in [*CHROME_FLAGS, f"--user-data-dir={tmp}"]:
        opts.add_argument(flag)
    opts.binary_location = binary
    return webdriver.Chrome(options=opts, service=Service(driver))


@pytest.fixture(scope="module")
def session():
    """(driver, URL): `envshade view --no-browser` of the default teapot at 320x240, started
    while Chromium starts."""
    p = subprocess.Popen(
        [ENVSHADE, "view", "--no-browser", "--size", SIZE],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    tmp = Path(tempfile.mkdtemp(prefix="envshade-chrome-"))
    try:
        d = _chrome(tmp)
        assert p.stdout is not None
        url = p.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        yield d, url
        d.quit()
    finally:
        p.terminate()
        p.wait(10)
        shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture
def browser(session):
    return session[0]


@pytest.fixture
def viewer(session):
    return session[1]


def _wait(d, script: str, timeout: float = 120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = d.execute_script(script)
        if v:
            return v
        err = d.execute_script("return window.envshade && window.envshade.error")
        assert not err, err
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {script}")


def _settled(d, after: int) -> None:
    """Wait until a frame later than ``after`` has been drawn, none is pending and the page
    is ready (its panel is built after the first frame)."""
    _wait(
        d,
        f"const v = window.envshade.viewer; return v && v.frames > {after} && !v.drawing"
        " && window.envshade.ready",
    )


def _png(url: str, mode: str = "RGB") -> np.ndarray:
    data = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(data)).convert(mode), np.float64)


def _canvas(d, mode: str = "RGB") -> np.ndarray:
    return _png(d.execute_script("return window.envshade.png()"), mode)


def _render(command: str, tmp: Path, mode: str = "RGB") -> np.ndarray:
    """Run the page's "copy command" line (its -o replaced); the image it writes."""
    args = shlex.split(command)
    assert args[:2] == ["envshade", "render"]
    k = args.index("-o")
    out = tmp / "render.png"
    args[k + 1] = str(out)
    main(args[1:])  # in this process: the GL context is made once
    return np.asarray(Image.open(out).convert(mode), np.float64)


def _mad(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape
    return float(np.abs(a - b).mean())


def test_first_frame_is_envshade_render(browser, viewer, tmp_path: Path) -> None:
    browser.get(viewer)
    _settled(browser, 0)
    shot = _canvas(browser)
    assert shot.shape == (240, 320, 3)
    want = _render(f"envshade render --size {SIZE} -o ref.png", tmp_path)
    assert _mad(shot, want) <= 3.0
    assert shot.std() > 20  # a teapot in a studio, not a blank canvas
    # Progressive anti-aliasing: under SwiftShader the first frame is drawn without
    # multisampling, then the anti-aliased one (the frame compared above) replaces it.
    marks, samples, frames = browser.execute_script(
        "const e = window.envshade; return [e.marks, e.viewer.renderer.samples, e.frames]"
    )
    assert samples > 1 and frames >= 2
    assert marks["first frame"] < marks["first anti-aliased frame"]
    # That quick first frame is itself the initial view within item 2's tolerance (it differs
    # only along edges, which multisampling smooths).
    quick = browser.execute_async_script(
        "const done = arguments[arguments.length - 1], v = window.envshade.viewer;"
        "v.env(v.envId, v.needs()).then((env) => v.renderer.draw(v.frameDesc(env), true))"
        ".then(() => done(v.png()));"
    )
    quick = _png(quick)
    assert 0 < _mad(quick, shot) and _mad(quick, want) <= 3.0
    # The panel is there, and ?ui=0 hides it: the canvas alone, at the requested size.
    assert browser.find_element("id", "shader").is_displayed()
    browser.get(viewer + "?ui=0")
    _settled(browser, 0)
    assert not browser.find_element("id", "panel").is_displayed()
    rect = browser.find_element("id", "view").rect
    assert (rect["x"], rect["y"], rect["width"], rect["height"]) == (0, 0, 320, 240)
    assert _mad(_canvas(browser), want) <= 3.0


def test_drag_orbits_as_the_camera_says(browser, viewer, tmp_path: Path) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    browser.get(viewer)
    _settled(browser, 0)
    before = browser.execute_script("return window.envshade.camera()")
    first = _canvas(browser)
    n = browser.execute_script("return window.envshade.frames")
    canvas = browser.find_element("id", "view")
    ActionChains(browser).click_and_hold(canvas).move_by_offset(60, 0).move_by_offset(
        40, -25
    ).release().perform()
    _settled(browser, n)
    after = browser.execute_script("return window.envshade.camera()")
    # 0.4 degrees per pixel: 100 px right turns the camera 40 degrees the other way round,
    # 25 px up lowers it by 10 degrees; distance and target stay.
    assert after["azimuth"] == pytest.approx(before["azimuth"] - 40.0, abs=1e-6)
    assert after["elevation"] == pytest.approx(before["elevation"] - 10.0, abs=1e-6)
    assert after["distance"] == pytest.approx(before["distance"])
    shot = _canvas(browser)
    assert _mad(shot, first) > 5.0  # the view moved
    command = browser.execute_script("return window.envshade.command()")
    assert "--camera -15," in command
    assert _mad(shot, _render(command, tmp_path)) <= 3.0
    # Keys: an arrow turns by 5 degrees, + comes 1.1 times closer.
    n = browser.execute_script("return window.envshade.frames")
    canvas.send_keys("+")
    _settled(browser, n)
    keyed = browser.execute_script("return window.envshade.camera()")
    assert keyed["distance"] == pytest.approx(after["distance"] / 1.1)
    assert keyed["azimuth"] == pytest.approx(after["azimuth"])


def test_touch_orbits_and_pinch_zooms(browser, viewer) -> None:
    from selenium.webdriver.common.actions import interaction
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    browser.get(viewer)
    _settled(browser, 0)
    before = browser.execute_script("return window.envshade.camera()")
    # Two fingers spread from 100 px apart to 200 px: the camera comes twice as close.
    ab = ActionBuilder(browser)
    f1 = ab.add_pointer_input(interaction.POINTER_TOUCH, "f1")
    f2 = ab.add_pointer_input(interaction.POINTER_TOUCH, "f2")
    f1.create_pointer_move(x=110, y=120)
    f2.create_pointer_move(x=210, y=120)
    f1.create_pointer_down()
    f2.create_pointer_down()
    for k in range(1, 6):
        f1.create_pointer_move(x=110 - 10 * k, y=120, duration=20)
        f2.create_pointer_move(x=210 + 10 * k, y=120, duration=20)
    f1.create_pointer_up(0)
    f2.create_pointer_up(0)
    # Then one finger drags 50 px to the right: 20 degrees round.
    f1.create_pointer_move(x=100, y=100)
    f1.create_pointer_down()
    f1.create_pointer_move(x=150, y=100, duration=50)
    f1.create_pointer_up(0)
    ab.perform()
    after = _wait(
        browser,
        "const c = window.envshade.camera();"
        f"return Math.abs(c.azimuth - {before['azimuth'] - 20.0!r}) < 1e-6 && c",
    )
    assert after["distance"] == pytest.approx(before["distance"] / 2)
    assert after["azimuth"] == pytest.approx(before["azimuth"] - 20.0)
    assert after["elevation"] == pytest.approx(before["elevation"])


def test_dropped_map_is_drawn(browser, viewer, tmp_path: Path) -> None:
    """A file dropped on the page becomes the environment: a uniform map of radiance 0.5
    makes the mirror and the sky one colour, ACES(0.5) sRGB-encoded."""
    from envshade._imaging import to_uint8, tonemap
    from envshade.envmap import LatLongMap
    from envshade.io import save_env

    path = tmp_path / "grey.hdr"
    save_env(LatLongMap(np.full((16, 32, 3), 0.5, np.float32)), path)
    data = base64.b64encode(path.read_bytes()).decode()
    browser.get(viewer)
    _settled(browser, 0)
    n = browser.execute_script("return window.envshade.frames")
    browser.execute_script(
        "const bytes = Uint8Array.from(atob(arguments[0]), (c) => c.charCodeAt(0));"
        "const dt = new DataTransfer();"
        "dt.items.add(new File([bytes], 'grey.hdr'));"
        "window.dispatchEvent(new DragEvent('drop', {dataTransfer: dt}));",
        data,
    )
    _wait(browser, "return window.envshade.viewer.envId === 1")
    _settled(browser, n)
    shot = _canvas(browser)
    want = to_uint8(tonemap(np.full(3, 0.5, np.float32), 0.0, "aces")).astype(np.float64)
    assert np.abs(shot - want).max() <= 1.0
    names = browser.execute_script("return window.envshade.viewer.envList.map((e) => e.name)")
    assert names == ["studio", "grey.hdr"]
    assert "--env grey.hdr" in browser.execute_script("return window.envshade.command()")


def test_panel_shader_and_ramp_stop(browser, viewer, tmp_path: Path) -> None:
    from selenium.webdriver.support.select import Select

    browser.get(viewer)
    _settled(browser, 0)
    _wait(browser, "return document.querySelectorAll('#params .row').length > 0")
    n = browser.execute_script("return window.envshade.frames")
    Select(browser.find_element("id", "shader")).select_by_value("toon")
    _wait(browser, "return document.querySelector('.ramp[data-param=diffuse_ramp]') !== null")
    _settled(browser, n)
    toon = _canvas(browser)
    command = browser.execute_script("return window.envshade.command()")
    assert "--shader toon" in command
    assert _mad(toon, _render(command, tmp_path)) <= 3.0
    # The middle band of the diffuse ramp turns green: the command carries the new ramp and the
    # frame is its render.
    n = browser.execute_script("return window.envshade.frames")
    browser.execute_script(
        "const c = document.querySelector('.ramp[data-param=diffuse_ramp] [data-stop=\"1\"]');"
        "c.value = '#00ff00'; c.dispatchEvent(new Event('input'));"
    )
    _wait(browser, "return window.envshade.command().includes('diffuse_ramp=')")
    _settled(browser, n)
    green = _canvas(browser)
    command = browser.execute_script("return window.envshade.command()")
    assert "#00ff00" in command
    changed = np.abs(green - toon).max(-1) > 30
    assert changed.mean() > 0.02
    assert (green[changed][:, 1] > green[changed][:, 0]).mean() > 0.9  # turned green
    assert _mad(green, _render(command, tmp_path)) <= 3.0


def test_browser_cannot_fetch_forbidden_paths(browser, viewer) -> None:
    browser.get(viewer)
    codes = browser.execute_async_script(
        "const done = arguments[0];"
        "Promise.all(['static/..%2F..%2Fscene.py', 'shaders/%2e%2e%2fcontext.py',"
        " 'static/%2Fetc%2Fpasswd', 'api/env/7/cube', 'static/main.js']"
        ".map((p) => fetch(p).then((r) => r.status))).then(done);"
    )
    assert codes == [404, 404, 404, 404, 200]


def test_env_rotation_is_convert_rotate(browser, viewer, tmp_path: Path) -> None:
    """The panel's env rotation draws what the map turned by `envshade convert --rotate`
    draws (the same convention as render's --env-rotate)."""

    studio = Path(__file__).parents[2] / "src/envshade/data/studio.hdr"
    turned = tmp_path / "turned.hdr"
    main(["convert", str(studio), str(turned), "--to", "latlong", "--rotate", "90,0,0", "-q"])
    browser.get(viewer)
    _settled(browser, 0)
    plain = _canvas(browser)
    n = browser.execute_script("return window.envshade.frames")
    browser.execute_script(
        "const r = document.getElementById('env-rotation');"
        "r.value = '90'; r.dispatchEvent(new Event('input'));"
    )
    _settled(browser, n)
    shot = _canvas(browser)
    command = browser.execute_script("return window.envshade.command()")
    assert "--env-rotate 90,0,0" in command
    args = shlex.split(command)
    k = args.index("--env-rotate")
    del args[k : k + 2]
    args[args.index("--env") + 1] = str(turned)
    assert _mad(shot, plain) > 5.0
    assert _mad(shot, _render(shlex.join(args), tmp_path)) <= 3.0


def _change(d, script: str, url: str | None = None) -> tuple[np.ndarray, str]:
    """Run ``script`` (an async body with ``v``, the viewer) on the page (loaded first from
    ``url`` if given); the settled frame and the page's "copy command" line."""
    if url:
        d.get(url)
        _settled(d, 0)
    n = d.execute_script("return window.envshade.frames")
    d.execute_async_script(
        "const done = arguments[arguments.length - 1], v = window.envshade.viewer;"
        f"(async () => {{ {script}; await v.redraw(); }})().then(done, (e) => done(String(e)));"
    )
    _settled(d, n)
    return _canvas(d), d.execute_script("return window.envshade.command()")


def test_edges_are_the_renderers_edge_pass(browser, viewer, tmp_path: Path) -> None:
    """Toon edges from the normal + depth pre-pass at twice the size, with coverage: the
    render of the same options, and the edges darken the teapot's rims."""
    plain, _ = _change(browser, "await v.setShader(0, 'toon')", viewer)
    shot, command = _change(browser, "await v.setParam(0, 'edges', 1.5)")
    assert "--param edges=1.5" in command
    assert _mad(shot, _render(command, tmp_path)) <= 3.0
    darker = (plain - shot).max(-1) > 60
    assert 0.005 < darker.mean() < 0.2  # lines, not a change of the whole teapot


def test_background_colour_and_none_are_render_s(browser, viewer, tmp_path: Path) -> None:
    """A background colour is laid under the tone map: #ffffff shows (255, 255, 255) as
    render writes it; 'none' gives render's RGBA PNG (coverage as alpha)."""
    shot, command = _change(browser, "v.background = [1, 1, 1]", viewer)
    assert "--background 1,1,1" in command
    assert np.all(shot[:8, :8] == 255.0)  # a corner of pure background
    assert _mad(shot, _render(command, tmp_path)) <= 3.0
    _, command = _change(browser, "v.background = 'none'")
    assert "--background none" in command
    rgba = _canvas(browser, "RGBA")
    want = _render(command, tmp_path, "RGBA")
    assert np.all(rgba[:8, :8, 3] == 0)
    assert 0.05 < (rgba[..., 3] == 255).mean() < 0.9
    assert _mad(rgba[..., 3], want[..., 3]) <= 1.0
    assert _mad(rgba, want) <= 3.0


def test_env_rotate_and_intensity_are_render_s(browser, viewer, tmp_path: Path) -> None:
    """--env-rotate YAW,PITCH,ROLL and --env-intensity: the mirror and its sky, and toon's
    light from the brightest texel, which turns with the map."""
    frame = "v.envRotate = [40, 25, -15]; v.envIntensity = 0.6"
    shot, command = _change(browser, frame, viewer)
    assert "--env-rotate 40,25,-15" in command and "--env-intensity 0.6" in command
    assert _mad(shot, _render(command, tmp_path)) <= 3.0
    shot, command = _change(browser, "await v.setShader(0, 'toon')")
    assert _mad(shot, _render(command, tmp_path)) <= 3.0


def test_two_interface_glass_and_bubble_are_render_s(browser, viewer, tmp_path: Path) -> None:
    one, _ = _change(browser, "await v.setShader(0, 'glass')", viewer)
    two, command = _change(browser, "await v.setParam(0, 'interfaces', 2)")
    assert "--param interfaces=2" in command
    assert _mad(two, one) > 3.0  # the back surface bends the light again
    assert _mad(two, _render(command, tmp_path)) <= 3.0
    shot, command = _change(browser, "await v.setShader(0, 'bubble')")
    assert "--shader bubble" in command
    assert _mad(shot, _render(command, tmp_path)) <= 3.0
