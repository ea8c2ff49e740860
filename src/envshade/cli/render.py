"""``envshade render``: one model or a scene file, any shader, stills and turntables."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import EnvshadeError

STILL_EXTENSIONS = (".png", ".jpg", ".jpeg", ".exr", ".hdr", ".tif", ".tiff")
MOVIE_EXTENSIONS = (".gif", ".mp4")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise EnvshadeError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1024x768") from None
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise EnvshadeError(f"--size {text!r}: width and height must lie in 1..8192")
    return w, h


def _floats(text: str, n: tuple[int, ...], what: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise EnvshadeError(f"{what} {text!r}: expected comma-separated numbers") from None
    if len(vals) not in n:
        raise EnvshadeError(f"{what} {text!r}: expected {' or '.join(map(str, n))} numbers")
    return vals


def _write_movie(path: Path, frames: list[Any], fps: float) -> None:
    from ..io import atomic_path

    ext = path.suffix.lower()
    if ext == ".gif":
        from PIL import Image

        ims = [Image.fromarray(f) for f in frames]
        with atomic_path(path) as tmp:
            ims[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=ims[1:],
                duration=int(round(1000 / fps)),
                loop=0,
                optimize=False,
            )
        return
    try:
        import imageio_ffmpeg
    except ImportError:
        raise EnvshadeError(
            f"{path}: writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg)"
        ) from None
    h, w = frames[0].shape[:2]
    with atomic_path(path) as tmp:
        gen = imageio_ffmpeg.write_frames(
            str(tmp),
            (w - w % 2, h - h % 2),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=2,
            output_params=["-f", "mp4"],
        )
        gen.send(None)
        for f in frames:
            gen.send(f[: h - h % 2, : w - w % 2].copy(order="C"))
        gen.close()


def register(app: typer.Typer) -> None:
    @app.command()
    def render(
        out: Annotated[
            Path, typer.Option("-o", "--out", help="Output .png .jpg .exr .hdr .gif .mp4")
        ],
        model: Annotated[
            str, typer.Option(help="teapot, sphere, torus or a .obj .ply .gltf .glb file")
        ] = "teapot",
        env: Annotated[str, typer.Option(help="Environment: a file, 'studio' or 'sky'")] = (
            "studio"
        ),
        shader: Annotated[
            str, typer.Option(help="mirror glass diffuse sh lights pbr toon")
        ] = "mirror",
        scene: Annotated[
            Path | None, typer.Option(help="Scene TOML file (overrides --model/--shader)")
        ] = None,
        size: Annotated[str, typer.Option(help="Image size WxH")] = "1024x768",
        camera: Annotated[
            str | None,
            typer.Option(help="AZ,EL[,DIST]: degrees around the target; default frames it"),
        ] = None,
        target: Annotated[
            str | None, typer.Option(help="X,Y,Z the camera orbits (default: scene centre)")
        ] = None,
        fov: Annotated[float, typer.Option(help="Vertical field of view, degrees")] = 40.0,
        exposure: Annotated[float, typer.Option(help="Exposure in stops (LDR output)")] = 0.0,
        tonemap: Annotated[str, typer.Option(help="aces, reinhard or clamp")] = "aces",
        msaa: Annotated[int, typer.Option(help="MSAA samples (0: off)")] = 4,
        background: Annotated[
            str, typer.Option(help="'env' or a colour (#rrggbb, r,g,b, a name)")
        ] = "env",
        turntable: Annotated[
            int, typer.Option(help="Frames of a turntable (.gif/.mp4; default 36)")
        ] = 0,
        fps: Annotated[float, typer.Option(help="Frames per second of a turntable")] = 24.0,
        param: Annotated[
            list[str] | None, typer.Option("--param", help="Shader parameter name=value")
        ] = None,
        detail: Annotated[int, typer.Option(help="Tessellation of the built-in models")] = 16,
        supersample: Annotated[
            int, typer.Option(help="Toon only: off-line CPU shading at N x N supersampling")
        ] = 0,
        allow_outside_paths: Annotated[
            bool,
            typer.Option(
                "--allow-outside-paths",
                help="Let a scene file name files outside its own folder",
            ),
        ] = False,
    ) -> None:
        """Render a model (or a scene file) with one of the GLSL shaders."""
        import numpy as np

        from .._imaging import TONEMAPS
        from ..io import to_uint8, write_image
        from ..io import tonemap as tonemap_fn
        from ..render import SHADERS, get_renderer
        from ..render.params import parse_color, parse_param_args
        from ..render.scene import Scene, load_environment, load_model, load_scene

        t0 = time.perf_counter()
        ext = out.suffix.lower()
        if ext not in STILL_EXTENSIONS + MOVIE_EXTENSIONS:
            raise EnvshadeError(
                f"{out}: unsupported output {ext or '(none)'}; use "
                + " ".join(STILL_EXTENSIONS + MOVIE_EXTENSIONS)
            )
        if tonemap not in TONEMAPS:
            raise EnvshadeError(f"--tonemap {tonemap!r}: use one of {', '.join(TONEMAPS)}")
        if ext in MOVIE_EXTENSIONS:
            frames_n = turntable or 36
        elif turntable:
            raise EnvshadeError(f"--turntable needs a .gif or .mp4 output, not {ext}")
        else:
            frames_n = 0
        if not 0 <= frames_n <= 3600 or fps <= 0:
            raise EnvshadeError("--turntable must lie in 0..3600 and --fps be positive")
        if ext == ".mp4":
            try:
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise EnvshadeError(
                    f"{out}: writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg)"
                ) from None
        if not 0 < fov < 179:
            raise EnvshadeError(f"--fov {fov}: must lie in (0, 179) degrees")
        if msaa < 0 or msaa > 64 or supersample < 0 or supersample > 16:
            raise EnvshadeError("--msaa must lie in 0..64 and --supersample in 0..16")
        w, h = _size(size)
        bg: Any = "env"
        if background.strip().lower() != "env":
            bg = parse_color(background, "--background")
        if scene is not None:
            sc = load_scene(scene, detail, allow_outside_paths=allow_outside_paths)
            env_map = load_environment(env) if env != "studio" else sc.env
        else:
            if shader not in SHADERS:
                raise EnvshadeError(f"unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
            params = parse_param_args(list(param or []))
            mesh = load_model(model, detail)
            env_map = load_environment(env)
            sc = Scene(env=env_map)
            sc.add(mesh, shader, params)
        if scene is not None and param:
            raise EnvshadeError("--param applies to --model; put parameters in the scene file")
        assert env_map is not None
        if supersample and any(o.material.shader != "toon" for o in sc.objects):
            raise EnvshadeError("--supersample (off-line rendering) is for the toon shader")
        tgt = _floats(target, (3,), "--target") if target else None
        az, el, dist = 25.0, 18.0, None
        if camera is not None:
            c = _floats(camera, (2, 3), "--camera")
            az, el = c[0], c[1]
            dist = c[2] if len(c) == 3 else None
            if dist is not None and dist <= 0:
                raise EnvshadeError(f"--camera {camera!r}: the distance must be positive")

        def cam_at(azimuth: float) -> Any:
            if camera is None and sc.camera is not None and frames_n == 0:
                return sc.camera
            return sc.framing_camera(
                np.radians(azimuth), np.radians(el), dist, np.radians(fov), tgt, aspect=w / h
            )

        def frame(azimuth: float) -> Any:
            cam = cam_at(azimuth)
            if supersample:
                from ..render.offline import render_toon_offline

                return render_toon_offline(sc, env_map, cam, (w, h), supersample, bg)
            return get_renderer((w, h), msaa).render(sc, env_map, cam, background=bg)

        if frames_n:
            frames = []
            for k in range(frames_n):  # one GL frame each; uploads are reused
                img = frame(az + 360.0 * k / frames_n)
                frames.append(to_uint8(tonemap_fn(img, exposure, tonemap)))
            _write_movie(out, frames, fps)
            typer.echo(f"wrote {out} ({frames_n} frames, {time.perf_counter() - t0:.2f} s)")
            return
        img = frame(az)
        write_image(out, img, exposure=exposure, tonemap_op=tonemap)
        typer.echo(f"wrote {out} ({w}x{h}, {time.perf_counter() - t0:.2f} s)")
