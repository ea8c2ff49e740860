"""The viewer's web server: Starlette routes under uvicorn, bound to 127.0.0.1 by default.

It serves only its own assets (the files of ``web/static`` and the ``.glsl`` sources of
``render/gl/shaders``, each looked up by exact name in a list made at start-up, so no request
path ever reaches the file system) and the scene and environments named on the command line,
by index. Environment files of a ``--env DIR`` folder are listed once, regular files directly
inside it (symbolic links are left out). Requests whose Host header is not the server's own are
refused (DNS rebinding), and responses are marked no-sniff.
"""

from __future__ import annotations

import json
import socket
import tempfile
import threading
from importlib import resources
from pathlib import Path
from typing import Any

from ...errors import EnvshadeError
from .state import ENV_EXTENSIONS, EnvEntry, ViewerState

__all__ = ["make_app", "bind", "Server", "asset_files"]

#: Largest environment file the page may drop onto the viewer.
MAX_UPLOAD = 512 << 20
_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".glsl": "text/plain; charset=utf-8",
    ".png": "image/png",
    ".txt": "text/plain; charset=utf-8",
}


def asset_files() -> tuple[dict[str, Any], dict[str, Any]]:
    """({name: file} of the page's static assets, {name: file} of the GLSL sources)."""
    static = resources.files("envshade.render.web").joinpath("static")
    shaders = resources.files("envshade.render.gl").joinpath("shaders")
    a = {f.name: f for f in static.iterdir() if f.is_file() and Path(f.name).suffix in _TYPES}
    s = {f.name: f for f in shaders.iterdir() if f.is_file() and f.name.endswith(".glsl")}
    return a, s


def _int(request: Any, name: str) -> int:
    try:
        return int(request.path_params[name])
    except (KeyError, ValueError):
        raise KeyError(name) from None


def make_app(state: ViewerState, allowed_hosts: list[str] | None = None) -> Any:
    """The Starlette application serving ``state``."""
    from starlette.applications import Starlette
    from starlette.middleware import Middleware
    from starlette.middleware.trustedhost import TrustedHostMiddleware
    from starlette.requests import Request
    from starlette.responses import JSONResponse, PlainTextResponse, Response
    from starlette.routing import Route

    assets, shaders = asset_files()
    headers = {"X-Content-Type-Options": "nosniff", "Cache-Control": "no-store"}

    def not_found() -> Response:
        return PlainTextResponse("not found", 404, headers=headers)

    def file_response(table: dict[str, Any], name: str) -> Response:
        f = table.get(name)
        if f is None:
            return not_found()
        return Response(f.read_bytes(), media_type=_TYPES[Path(name).suffix], headers=headers)

    def index(request: Request) -> Response:
        return file_response(assets, "index.html")

    def static(request: Request) -> Response:
        return file_response(assets, request.path_params["name"])

    def shader(request: Request) -> Response:
        return file_response(shaders, request.path_params["name"])

    def api_state(request: Request) -> Response:
        return JSONResponse(state.description(), headers=headers)

    def mesh(request: Request) -> Response:
        try:
            vb, ib = state.mesh_bytes(_int(request, "k"))
        except KeyError:
            return not_found()
        part = request.path_params["part"]
        if part not in ("vertices", "indices"):
            return not_found()
        body = vb if part == "vertices" else ib
        return Response(body, media_type="application/octet-stream", headers=headers)

    def env_info(request: Request) -> Response:
        try:
            return JSONResponse(state.env_info(_int(request, "k")), headers=headers)
        except KeyError:
            return not_found()
        except EnvshadeError as exc:
            return JSONResponse({"error": str(exc)}, 400, headers=headers)

    def env_data(request: Request) -> Response:
        try:
            body, extra = state.env_payload(_int(request, "k"), request.path_params["kind"])
        except KeyError:
            return not_found()
        except EnvshadeError as exc:
            return JSONResponse({"error": str(exc)}, 400, headers=headers)
        return Response(body, media_type="application/octet-stream", headers={**headers, **extra})

    async def material(request: Request) -> Response:
        from starlette.concurrency import run_in_threadpool

        try:
            doc = json.loads(await request.body())
            args = (str(doc["shader"]), dict(doc.get("params") or {}), int(doc.get("env", 0)))
            out = await run_in_threadpool(state.material, *args)
        except EnvshadeError as exc:
            return JSONResponse({"error": str(exc)}, 400, headers=headers)
        except (KeyError, ValueError, TypeError) as exc:
            return JSONResponse({"error": f"bad request ({exc})"}, 400, headers=headers)
        return JSONResponse(out, headers=headers)

    async def upload(request: Request) -> Response:
        from starlette.concurrency import run_in_threadpool

        name = Path(request.headers.get("x-filename", "dropped.hdr")).name
        if Path(name).suffix.lower() not in ENV_EXTENSIONS:
            msg = f"{name}: not an environment file ({' '.join(ENV_EXTENSIONS)})"
            return JSONResponse({"error": msg}, 400, headers=headers)
        body = await request.body()
        if len(body) > MAX_UPLOAD:
            return JSONResponse({"error": f"{name}: larger than 512 MiB"}, 413, headers=headers)
        try:
            k = await run_in_threadpool(_load_upload, state, name, body)
        except EnvshadeError as exc:
            return JSONResponse({"error": str(exc)}, 400, headers=headers)
        return JSONResponse({"id": k, "name": name, "spec": name}, headers=headers)

    routes = [
        Route("/", index),
        Route("/static/{name}", static),
        Route("/shaders/{name}", shader),
        Route("/api/state", api_state),
        Route("/api/mesh/{k}/{part}", mesh),
        Route("/api/env/{k}", env_info),
        Route("/api/env/{k}/{kind}", env_data),
        Route("/api/material", material, methods=["POST"]),
        Route("/api/upload", upload, methods=["POST"]),
    ]
    middleware = []
    if allowed_hosts:
        middleware.append(Middleware(TrustedHostMiddleware, allowed_hosts=allowed_hosts))
    return Starlette(routes=routes, middleware=middleware)


def _load_upload(state: ViewerState, name: str, body: bytes) -> int:
    from ...io import load_env

    suffix = Path(name).suffix.lower()
    with tempfile.TemporaryDirectory(prefix="envshade-drop-") as tmp:
        path = Path(tmp) / f"dropped{suffix}"
        path.write_bytes(body)
        try:
            env = load_env(path)
        except EnvshadeError as exc:
            raise EnvshadeError(str(exc).replace(str(path), name)) from None
        except Exception as exc:  # image readers raise assorted errors on damaged files
            raise EnvshadeError(f"{name}: not a readable environment map ({exc})") from None
    return state.add_env(EnvEntry(name, None, "auto", env, spec=name))


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on host:port (port 0: a free one); EnvshadeError if it cannot."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise EnvshadeError(f"--host {host!r}: cannot resolve ({exc.strerror})") from None
    family, _, _, _, addr = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.bind(addr)
        sock.listen(64)
    except OSError as exc:
        sock.close()
        raise EnvshadeError(f"cannot listen on {host}:{port} ({exc.strerror})") from None
    sock.set_inheritable(True)
    return sock


class Server:
    """uvicorn serving ``make_app(state)`` on a socket from :func:`bind`.

    ``url`` is the page's address; :meth:`run` blocks, :meth:`start` runs it in a daemon
    thread (Jupyter) and returns once it accepts connections.
    """

    def __init__(self, state: ViewerState, host: str = "127.0.0.1", port: int = 0) -> None:
        import uvicorn

        self.sock = bind(host, port)
        h, p = self.sock.getsockname()[:2]
        shown = f"[{h}]" if ":" in h else h
        self.url = f"http://{shown}:{p}/"
        hosts = [h, shown, "localhost", "127.0.0.1", "[::1]"] if host != "0.0.0.0" else None
        app = make_app(state, hosts)
        config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
        self.server = uvicorn.Server(config)
        self.thread: threading.Thread | None = None
        threading.Thread(target=self._warm, args=(state,), daemon=True).start()

    @staticmethod
    def _warm(state: ViewerState) -> None:
        try:
            state.warm()
        except EnvshadeError:  # the page will ask again and show the message
            pass

    def run(self) -> None:
        self.server.run(sockets=[self.sock])

    def start(self) -> Server:
        import time

        self.thread = threading.Thread(target=self.run, daemon=True, name="envshade-view")
        self.thread.start()
        t0 = time.monotonic()
        while not self.server.started and time.monotonic() - t0 < 10:
            time.sleep(0.01)
        return self

    def stop(self) -> None:
        self.server.should_exit = True
        if self.thread is not None:
            self.thread.join(5)
