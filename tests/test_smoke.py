import envshade


def test_version() -> None:
    assert envshade.__version__
