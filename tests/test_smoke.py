import subprocess
import sys

import envshade
import envshade.io


def test_version() -> None:
    assert envshade.__version__


def test_every_public_name_resolves() -> None:
    # The package and envshade.io import their names on first use (PEP 562).
    for module in (envshade, envshade.io):
        assert set(module.__all__) <= set(dir(module))
        for name in module.__all__:
            assert getattr(module, name) is not None, name
    assert callable(envshade.render)
    assert envshade.load_env is envshade.io.load_env
    try:
        envshade.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("unknown names must raise AttributeError")


def test_converting_a_map_loads_neither_renderer_nor_surfaces() -> None:
    # What `envshade convert` / `envshade info` import: start-up stays short.
    code = (
        "import sys, envshade, envshade.io, envshade.envmap, envshade.cli.main\n"
        "from envshade.io import load_env, save_env\n"
        "heavy = [m for m in ('envshade.render.scene', 'envshade.render.gl', 'envshade.geom',"
        " 'envshade.subdiv', 'envshade.light', 'moderngl', 'scipy.spatial') if m in sys.modules]\n"
        "print(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
