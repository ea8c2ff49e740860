"""``envshade batch bake`` / ``envshade.batch.bake_all`` on a real 2-process LocalCluster.

One cluster (loopback, two worker processes: conftest.py) serves tests/batch; the test that
kills a worker runs last here (the nanny starts a new one).
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from envshade.batch import bake_all, bake_file, bake_spec
from envshade.batch.cluster import LOCAL_SETTINGS
from envshade.batch.run import sha256_file
from envshade.cli.main import main
from envshade.io import load_env, write_image

from ..conftest import HDRI
from ..light._maps import downsample

SMALL = {"sh": 2, "irradiance": 8, "specular": 16, "lut": 16}
NAMES = ["city", "forest", "night", "studio", "sunset"]


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Five 64 x 32 maps (the shared panoramas averaged down) and one corrupt .hdr."""
    folder = tmp_path_factory.mktemp("maps")
    paths = []
    for name in NAMES:
        p = folder / f"{name}.hdr"
        write_image(p, downsample(load_env(HDRI / f"{name}.hdr"), 16).data)
        paths.append(p)
    bad = folder / "broken.hdr"
    bad.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n" + b"\x02\x02" * 40)
    return [*paths[:2], bad, *paths[2:]]


def _by_name(summary: dict[str, Any]) -> dict[str, dict[str, Any]]:
    names = [it["name"] for it in summary["items"]]
    assert len(names) == len(set(names))
    return {it["name"]: it for it in summary["items"]}


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith("."))


def test_corrupt_map_fails_alone(client: Any, maps: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "probes"
    s = bake_all(maps, out, client=client, **SMALL)
    items = _by_name(s)
    assert s["counts"] == {"ok": 5, "skipped": 0, "failed": 1, "pending": 0}
    bad = items["broken"]
    assert bad["status"] == "failed" and "broken.hdr" in bad["error"]
    assert "\n" not in bad["error"] and not (out / "broken").exists()
    assert json.loads((out / "batch.json").read_text()) == json.loads(json.dumps(s))
    assert {it["worker"] for it in s["items"]} <= set(client.scheduler_info()["workers"])
    spec = bake_spec(**SMALL)
    for path in maps[:2] + maps[3:]:
        rec = items[path.stem]
        assert rec["status"] == "ok" and rec["seconds"] > 0
        man = json.loads((out / path.stem / "manifest.json").read_text())
        assert man["input_sha256"] == sha256_file(path)
        assert sorted(rec["outputs"]) == sorted(
            [f["path"] for f in man["files"]] + ["manifest.json"]
        )
    # the worker's bake is the in-process one (sunset: its sun makes the SH distinctive)
    bake_file(maps[-1], tmp_path / "direct", spec)
    got = json.loads((out / "sunset" / "sh.json").read_text())
    want = json.loads((tmp_path / "direct" / "sh.json").read_text())
    assert got == want
    assert _leftovers(out) == []


def test_rerun_skips_what_is_done(client: Any, maps: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "probes"
    good = maps[:2] + maps[3:]
    bake_all(good, out, client=client, **SMALL)
    stamp = {p: p.stat().st_mtime_ns for p in out.glob("*/*")}
    s = bake_all(good, out, client=client, **SMALL)
    assert s["counts"]["skipped"] == 5 and s["counts"]["ok"] == 0
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/*")} == stamp
    # a changed input and changed options are redone; --force redoes everything
    env = load_env(good[0])
    write_image(good[0], np.asarray(env.data) * 2.0)
    s = bake_all(good, out, client=client, **SMALL)
    assert [it["name"] for it in s["items"] if it["status"] == "ok"] == [good[0].stem]
    s = bake_all(good[:2], out, client=client, **{**SMALL, "sh": 3})
    assert s["counts"]["ok"] == 2
    s = bake_all(good[:2], out, client=client, force=True, **{**SMALL, "sh": 3})
    assert s["counts"]["ok"] == 2


def _cli(args: list[str]) -> int:
    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def test_cli_on_a_scheduler_and_bad_inputs(
    client: Any, maps: list[Path], tmp_path: Path, capsys
) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "cli"
    pattern = str(maps[0].parent / "*.hdr")
    small = ["--sh", "2", "--irradiance", "8", "--specular", "16", "--lut", "16"]
    addr = client.scheduler.address
    rc = _cli(["batch", "bake", pattern, "-o", str(out), "--scheduler", addr, "--json", *small])
    cap = capsys.readouterr()
    assert rc == 2  # the corrupt map
    summary = json.loads(cap.out)
    assert summary["counts"]["ok"] == 5 and summary["counts"]["failed"] == 1
    assert cap.err.count("envshade: error: broken:") == 1
    file_out = tmp_path / "a-file"
    file_out.write_text("x")
    cases = [
        ([str(tmp_path / "none" / "*.hdr"), "-o", str(tmp_path / "o1")], "matches no file"),
        ([pattern, "-o", str(file_out)], "exists and is not a folder"),
        (
            [pattern, "-o", str(tmp_path / "o2"), "--scheduler", "tcp://127.0.0.1:9"]
            + ["--connect-timeout", "1"],
            "no Dask scheduler answered within 1 s",
        ),
        ([pattern, "-o", str(tmp_path / "o3"), "--specular", "12"], "--specular"),
    ]
    for args, message in cases:
        assert _cli(["batch", "bake", *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "cli"]
    assert file_out.read_text() == "x"


def _worker_state(dask_worker: Any) -> dict[str, Any]:
    import dask

    from envshade.threads import thread_count

    return {
        "callbacks": {k: pc.callback_time for k, pc in dask_worker.periodic_callbacks.items()},
        "malloc": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
        "threads": thread_count(),
        "config": {k: dask.config.get(k) for k in LOCAL_SETTINGS},
    }


def test_local_cluster_settings_reach_the_workers(client: Any) -> None:
    """The settings set in the parent before the cluster starts are those of each worker
    process: no stack profiler, no Dask malloc variable, one envshade thread, the slower
    monitors."""
    states = client.run(_worker_state)
    assert len(states) == 2
    for state in states.values():
        assert state["config"] == LOCAL_SETTINGS
        assert state["malloc"] is None
        assert state["threads"] == 1  # (ENVSHADE_THREADS=1: one item per worker, one thread)
        every = state["callbacks"]  # ms
        assert "profile" not in every and "profile-cycle" not in every and "heartbeat" in every
        assert every["tick"] == 500 and every["monitor"] == 5000
        assert every["memory_monitor"] == 1000


def test_killed_worker_item_is_retried(client: Any, maps: list[Path], tmp_path: Path) -> None:
    """SIGKILL the worker writing an item: the item runs again elsewhere, once, whole."""
    out = tmp_path / "probes"
    good = maps[:2] + maps[3:]
    slow = sorted(client.scheduler_info()["workers"])[0]
    pid = client.run(os.getpid, workers=[slow])[slow]
    # the writers' test pause (io/atomic.py), on that worker only: 2 s after every file
    client.run(os.environ.__setitem__, "ENVSHADE_TEST_WRITE_PAUSE", "2", workers=[slow])
    result: dict[str, Any] = {}
    run = threading.Thread(
        target=lambda: result.update(bake_all(good, out, client=client, **SMALL))
    )
    run.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and time.monotonic() < deadline:
        if out.is_dir():
            for p in out.iterdir():  # atomic_dir's staging folder: .NAME.tmp-PID-XXXX
                if p.name.startswith(".") and f".tmp-{pid}-" in p.name:
                    os.kill(pid, signal.SIGKILL)
                    killed = p.name.split(".tmp-")[0][1:]
                    break
        time.sleep(0.02)
    run.join(120)
    assert killed in NAMES and not run.is_alive()
    items = _by_name(result)
    assert result["counts"]["ok"] == 5 and len(items) == 5
    assert items[killed]["pid"] != pid and items[killed]["status"] == "ok"
    assert _leftovers(out) == []
    assert sorted(p.name for p in out.iterdir()) == sorted([*NAMES, "batch.json"])
    man = json.loads((out / killed / "manifest.json").read_text())
    assert sorted(os.listdir(out / killed)) == sorted(
        [f["path"] for f in man["files"]] + ["manifest.json"]
    )
