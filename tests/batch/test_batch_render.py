"""``envshade batch render`` / ``envshade.batch.render_all``: one task per turntable frame."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from envshade.batch import render_all
from envshade.cli.main import main
from envshade.render.job import render_job

from ..conftest import requires_gl

SMALL = {"size": "48x32", "msaa": 0, "shader": "diffuse"}


@requires_gl
def test_frames_of_a_turntable(client: Any, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    client.wait_for_workers(2, timeout=60)  # a worker killed by the bake tests comes back
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nf 1 2 3\n")
    out = tmp_path / "frames"
    s = render_all(["teapot", broken], out, client=client, turntable=4, frames="1:4:2", **SMALL)
    items = {it["name"]: it for it in s["items"]}
    assert sorted(items) == ["broken/0001", "broken/0003", "teapot/0001", "teapot/0003"]
    assert s["counts"]["ok"] == 2 and s["counts"]["failed"] == 2
    assert "broken.obj" in items["broken/0003"]["error"]
    assert sorted(p.name for p in (out / "teapot").iterdir()) == [
        "frame_0001.json", "frame_0001.png", "frame_0003.json", "frame_0003.png",
    ]  # fmt: skip
    # the worker's frame 3 is the one drawn here (azimuth 25 + 270 degrees)
    job = render_job(".png", 4, hold=False, model="teapot", **SMALL)
    want = job.display(job.frame(3, 4))
    got = np.asarray(Image.open(out / "teapot" / "frame_0003.png"))
    assert got.shape == want.shape
    assert np.abs(got.astype(int) - want.astype(int)).max() <= 1
    one = np.asarray(Image.open(out / "teapot" / "frame_0001.png"))
    assert np.abs(one.astype(int) - got.astype(int)).max() > 50  # another view
    again = render_all(["teapot"], out, client=client, turntable=4, frames="1:4:2", **SMALL)
    assert again["counts"]["skipped"] == 2
    # the command, on the same cluster by its address; a bad --frames is one line, exit 2
    args = ["batch", "render", "teapot", "-o", str(out), "--turntable", "4", "--size", "48x32"]
    args += ["--msaa", "0", "--shader", "diffuse", "--scheduler", client.scheduler.address]
    for extra, rc in (["--frames", "0:4:2", "--json"], 0), (["--frames", "5:9"], 2):
        try:
            main([*args, *extra])
            code = 0
        except SystemExit as exc:
            code = int(exc.code or 0)
        assert code == rc
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert [it["status"] for it in summary["items"]] == ["ok", "ok"]  # frames 0 and 2
    assert cap.err.strip().splitlines()[-1].startswith("envshade: error: --frames '5:9'")


def test_transfer_is_not_a_batch_option(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A transfer file holds one mesh; batch render draws the models it is given: the option
    does not exist there (one line, exit 2, nothing written)."""
    out = tmp_path / "frames"
    try:
        main(["batch", "render", "teapot", "-o", str(out), "--transfer", "t.npz"])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--transfer" in err[0]
    assert not out.exists()
