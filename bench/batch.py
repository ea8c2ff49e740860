"""Benchmark of envshade.batch: the cluster's own CPU, and bakes on 1 vs 2 Dask workers against a
plain loop of the same bakes in one process, for tiny and for realistic items.

1. **Background**: a LocalCluster of one worker with Dask's default configuration and with
   ``envshade.batch.cluster.LOCAL_SETTINGS``: the CPU seconds per wall second of all its
   processes (this one, which hosts the scheduler, the nanny and the client, and the worker's)
   while idle and while the worker runs a NumPy loop of a fixed CPU time (minus that time).
   Also checks that the settings reached the worker process.
2. **Items**: ``tiny``: ``--maps`` maps (the six shared panoramas averaged down to 512 x 256,
   and each turned by half a turn: different bytes, the same work) with
   ``--specular 16 --irradiance 32 --lut 64`` (~0.3 s of CPU each: the fixed costs of an item
   weigh most); ``real``: ``--real-maps`` of the six shared 1024 x 512 panoramas with the
   default options of ``envshade bake`` (~2-2.5 s each: what a probe library bakes). Each is
   baked by a plain loop of ``envshade.batch.bake_file`` (read, ``envshade.light.bake``, write
   the set) in this process with one BLAS/OpenMP thread and ``ENVSHADE_THREADS=1`` (what each worker
   gets), and by
   ``bake_all`` on a new LocalCluster of 1 and of 2 workers. Each run of a case is preceded by
   one untimed bake of its first map in the loop's process and on every worker (imports,
   caches, first touches of fresh memory): the numbers are per item in a steady state; the
   first item of a worker and the cluster's start-up are a cost per batch, printed apart.
3. **Rounds**: ``--rounds`` rounds of (loop, 1 worker, 2 workers), the order turned by one
   each round. The same bakes vary by 10-25 % of CPU from one minute to the next on a shared
   machine, so one loop and one batch run minutes apart cannot resolve a 10 % goal; each
   round's ratios pair runs next to each other in time, and the medians and ranges over the
   rounds are the result.

CPU is process time of every process of the run (psutil, this process and its children), so
a busy machine does not hide the batch's own cost; wall times and the 2-vs-1 speed-up need an
idle machine (the load average is printed, and "cores" is CPU / wall: a 2-worker run that got
two cores shows ~2). Also per map: system CPU and minor page faults (of every process), and
the CPU of the bake's own thread in a task against the loop's. The worker processes inherit
this process's environment: ``MALLOC_ARENA_MAX=1 .venv/bin/python bench/batch.py`` runs the
same with one malloc arena everywhere. About 3 minutes on an idle 2-core machine.

    .venv/bin/python bench/batch.py [--maps 12] [--real-maps 4] [--cases tiny,real]
        [--rounds 3] [--no-background]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import statistics as st
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import dask
import numpy as np
import psutil
from threadpoolctl import threadpool_limits

from envshade.batch import bake_all, bake_file, bake_spec
from envshade.batch.bake import bake_item
from envshade.batch.cluster import LOCAL_SETTINGS, batch_client, local_cluster
from envshade.batch.run import Item
from envshade.io import load_env, write_image

# The plain loop bakes on one thread, as every worker does (LOCAL_SETTINGS): envshade.threads
# reads this at each call, and the workers inherit it too.
os.environ["ENVSHADE_THREADS"] = "1"

HDRI = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "hdri"
CASES: dict[str, dict[str, Any]] = {
    "tiny": {"specular": 16, "irradiance": 32, "lut": 64},
    "real": {},  # envshade bake's defaults
}


def make_maps(folder: Path, case: str, count: int) -> list[Path]:
    """The maps of ``case``: the panoramas at 512 x 256 and turned 180 deg, or as they are."""
    if case == "real":
        return sorted(HDRI.glob("*.hdr"))[:count]
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for src in sorted(HDRI.glob("*.hdr")):
        data = np.asarray(load_env(src).data, np.float32)
        small = data.reshape(data.shape[0] // 2, 2, data.shape[1] // 2, 2, 3).mean(axis=(1, 3))
        for turn, img in (("", small), ("_turned", np.roll(small, small.shape[1] // 2, axis=1))):
            p = folder / f"{src.stem}{turn}.hdr"
            write_image(p, img)
            paths.append(p)
    return paths[:count]


def spin(cpu: float) -> float:
    """Matrix products for ``cpu`` seconds of this thread's CPU; returns the CPU used."""
    a = np.random.default_rng(0).random((160, 160))
    c0 = time.thread_time()
    while time.thread_time() - c0 < cpu:
        a = (a @ a) / 160.0
    return time.thread_time() - c0


@contextmanager
def plain_cluster(settings: dict[str, object]) -> Iterator[Any]:
    """A client on a 1-worker LocalCluster as batch_client makes it, but with ``settings``."""
    from distributed import Client

    with local_cluster(1, settings) as cluster, Client(cluster, set_as_default=False) as c:
        yield c


def background(idle_s: float = 3.0, busy_cpu: float = 2.0) -> None:
    """Print the cluster's own CPU per wall second, Dask's defaults vs LOCAL_SETTINGS."""
    print("## background: the cluster's own CPU (1 worker), ms of CPU per wall second")
    print("| configuration | idle | while the worker computes | worker's profile on |")
    print("| --- | --- | --- | --- |")
    keep: dict[str, object] = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
    for label, settings in (("Dask defaults", keep), ("LOCAL_SETTINGS", LOCAL_SETTINGS)):
        with plain_cluster(settings) as c:
            c.submit(spin, 0.1, pure=False).result()  # imports
            time.sleep(1.0)
            t0, c0 = time.perf_counter(), usage()[0]
            time.sleep(idle_s)
            idle = (usage()[0] - c0) / (time.perf_counter() - t0)
            t0, c0 = time.perf_counter(), usage()[0]
            used = c.submit(spin, busy_cpu, pure=False).result()
            busy = (usage()[0] - c0 - used) / (time.perf_counter() - t0)
            prof = c.run(lambda: dask.config.get("distributed.worker.profile.enabled"))
        print(f"| {label} | {idle * 1e3:.1f} | {busy * 1e3:.1f} | {sorted(set(prof.values()))} |")


def usage(skip: int | None = None) -> tuple[float, float, int]:
    """(CPU s, of it system s, minor page faults) of this process and its live descendants,
    but the process ``skip``."""
    cpu = sys_ = 0.0
    faults = 0
    me = psutil.Process()
    for p in [me, *me.children(recursive=True)]:
        if p.pid == skip:
            continue
        try:
            t = p.cpu_times()
            with open(f"/proc/{p.pid}/stat") as f:  # field 10: minflt (psutil has no getter)
                faults += int(f.read().rsplit(")", 1)[1].split()[7])
        except (psutil.Error, OSError):  # a process that ended meanwhile
            continue
        cpu, sys_ = cpu + t.user + t.system, sys_ + t.system
    return cpu, sys_, faults


#: One timed run of a case: wall s, CPU s of every process, CPU s of the bakes' own threads
#: (the loop's calling thread, or the tasks'), system CPU s, minor page faults; all in total.
Run = tuple[float, float, float, float, int]


def loop(paths: list[Path], out: Path, options: dict[str, Any]) -> Run:
    """The plain loop in this process (no cluster alive), after one bake of the first map (the
    warm-up each worker gets too); its bakes' own thread is this one."""
    spec = bake_spec(**options)
    with threadpool_limits(1):
        bake_file(paths[0], out / "warm", spec)
        t0, (c0, s0, f0), h0 = time.perf_counter(), usage(), time.thread_time()
        for p in paths:
            bake_file(p, out / p.stem, spec)
        h, (c, s, f) = time.thread_time() - h0, usage()
    return time.perf_counter() - t0, c - c0, h, s - s0, f - f0


def warm_each(client: Any, path: Path, out: Path, options: dict[str, Any]) -> None:
    """One bake of ``path`` on every worker (pinned there): imports, caches, first touches."""
    spec = bake_spec(**options)
    futs = [
        client.submit(bake_item, Item(f"w{k}", str(path), str(out / f"w{k}")), spec, True,
                      workers=[addr], allow_other_workers=False, pure=False)
        for k, addr in enumerate(sorted(client.scheduler_info()["workers"]))
    ]  # fmt: skip
    assert all(r["status"] == "ok" for r in client.gather(futs))


def on_cluster(maps: dict[str, list[Path]], out: Path, workers: int) -> dict[str, Any]:
    """Per case a :data:`Run` of ``bake_all`` on a new LocalCluster of ``workers`` processes,
    each warmed on that case first; and the start-up seconds."""
    t0 = time.perf_counter()
    res: dict[str, Any] = {}
    with batch_client(workers=workers) as client:
        res["start-up"] = time.perf_counter() - t0
        for case, paths in maps.items():
            warm_each(client, paths[0], out / f"warm-{case}", CASES[case])
            t0, (c0, s0, f0) = time.perf_counter(), usage()
            s = bake_all(paths, out / case, client=client, **CASES[case])
            wall, (c, sy, f) = time.perf_counter() - t0, usage()
            assert s["counts"]["ok"] == len(paths), s["counts"]
            tasks = sum(it["cpu_seconds"] for it in s["items"])
            res[case] = (wall, c - c0, tasks, sy - s0, f - f0)
    return res


def ratios(n: int, plain: Run, one: Run, two: Run) -> dict[str, float]:
    """The numbers of one round: overheads of 1 worker vs the loop (%), the batch's own CPU per
    map (ms; all processes minus the bakes' threads minus the loop's helper threads), the bake
    in a task vs in the loop (thread CPU, %), the speed-up and the 2-worker batch's cores."""
    helpers = plain[1] - plain[2]  # the bake's helper threads (EXR writer), as in the loop
    return {
        "wall": 100 * (one[0] / plain[0] - 1),
        "cpu": 100 * (one[1] / plain[1] - 1),
        "own1": 1e3 * (one[1] - one[2] - helpers) / n,
        "own2": 1e3 * (two[1] - two[2] - helpers) / n,
        "task": 100 * (one[2] / plain[2] - 1),
        "speed-up": one[0] / two[0],
        "cores": two[1] / two[0],
    }


def report(case: str, n: int, rounds: list[dict[Any, Any]]) -> None:
    """Print one case's table (a row per round) and the medians and ranges."""
    print(f"## {case}: {n} maps, options {CASES[case] or 'the defaults of envshade bake'}")
    print(
        "| round | load | loop wall / CPU per map s | 1 worker | 2 workers | sys ms / minor "
        "faults per map, loop; 1 worker | bake's thread CPU, task vs loop | batch's own CPU "
        "per map, 1 / 2 workers | overhead 1 worker vs loop, wall / CPU | speed-up | cores |"
    )
    print("| --- " * 11 + "|")
    rows = []
    for k, r in enumerate(rounds):
        p, one, two = r["loop"][case], r[1][case], r[2][case]
        q = ratios(n, p, one, two)
        rows.append(q)
        wc = " | ".join(f"{x[0] / n:.3f} / {x[1] / n:.3f}" for x in (p, one, two))
        sf = "; ".join(f"{1e3 * x[3] / n:.0f} / {x[4] / n:.0f}" for x in (p, one))
        print(
            f"| {k} | {r['load']:.1f} | {wc} | {sf} | {q['task']:+.1f} % | {q['own1']:.0f} / "
            f"{q['own2']:.0f} ms | {q['wall']:+.1f} / {q['cpu']:+.1f} % | "
            f"{q['speed-up']:.2f}x | {q['cores']:.2f} |"
        )

    def med(key: str, fmt: str) -> str:
        v = sorted(q[key] for q in rows)
        return f"{st.median(v):{fmt}} ({v[0]:{fmt}} to {v[-1]:{fmt}})"

    print(
        f"median (range) over {len(rows)} rounds: overhead of 1 worker vs the loop, wall "
        f"{med('wall', '+.1f')} %, CPU {med('cpu', '+.1f')} % (goal <= 10 %); the batch's own "
        f"CPU {med('own1', '.0f')} ms per map; the bake's own thread in a task vs in the loop "
        f"{med('task', '+.1f')} %; speed-up 2 workers vs 1 {med('speed-up', '.2f')}x "
        f"(goal >= 1.6x) on {med('cores', '.2f')} cores"
    )


def rounds_of(maps: dict[str, list[Path]], tmp: Path, count: int) -> list[dict[Any, Any]]:
    """``count`` rounds of the loop, 1 worker and 2 workers, the order turned by one each
    round (loop-1-2, 1-2-loop, 2-loop-1), so that a slow minute of the machine does not fall on
    one of them only."""
    out: list[dict[Any, Any]] = []
    for k in range(count):
        r: dict[Any, Any] = {"load": os.getloadavg()[0]}
        here = tmp / f"round{k}"
        order: list[Any] = ["loop", 1, 2]
        for what in order[k % 3 :] + order[: k % 3]:
            if what == "loop":
                r["loop"] = {c: loop(ps, here / f"loop-{c}", CASES[c]) for c, ps in maps.items()}
            else:
                r[what] = on_cluster(maps, here / f"w{what}", what)
        out.append(r)
        shutil.rmtree(here, ignore_errors=True)
        print(
            f"round {k}: load {r['load']:.2f} -> {os.getloadavg()[0]:.2f}, cluster start-up "
            f"{r[1]['start-up']:.1f} s / {r[2]['start-up']:.1f} s (not timed)",
            flush=True,
        )
    return out


def plain_process(conn: Any) -> None:
    """The plain process of :func:`side_by_side`: runs :func:`loop` on each job it is sent and
    answers its CPU per map (s): the loop's thread's, and the whole process's."""
    while (job := conn.recv()) is not None:
        run = loop(*job)
        conn.send((run[2] / len(job[0]), run[1] / len(job[0])))


def side_by_side(maps: dict[str, list[Path]], tmp: Path, rounds: int) -> None:
    """A plain process and a 1-worker batch bake the same maps at the same time (each after one
    untimed bake), so that the machine's minute-to-minute changes fall on both: the CPU per map
    of the bake's own thread in each, and of all processes of each (the batch: all but the
    plain one), on a new cluster each round."""
    ctx = multiprocessing.get_context("spawn")
    mine, theirs = ctx.Pipe()
    proc = ctx.Process(target=plain_process, args=(theirs,), daemon=True)
    proc.start()
    print("## side by side: CPU per map of a plain process and a 1-worker batch at the same time")
    print(
        "| round | case | load | bake's thread, plain / task s | task vs plain | all processes, "
        "plain / batch s | overhead, batch vs plain |"
    )
    print("| --- " * 7 + "|")
    diffs: dict[str, list[tuple[float, float]]] = {c: [] for c in maps}
    for k in range(rounds):
        with batch_client(workers=1) as client:
            for case, paths in maps.items():
                out = tmp / f"side{k}"
                mine.send((paths, out / "plain", CASES[case]))
                warm_each(client, paths[0], out / "warm", CASES[case])
                c0 = usage(skip=proc.pid)[0]
                s = bake_all(paths, out / "batch", client=client, **CASES[case])
                cpu = (usage(skip=proc.pid)[0] - c0) / len(paths)
                (plain, plain_cpu), task = mine.recv(), sum(it["cpu_seconds"] for it in s["items"])
                task /= len(paths)
                diffs[case].append((100 * (task / plain - 1), 100 * (cpu / plain_cpu - 1)))
                print(
                    f"| {k} | {case} | {os.getloadavg()[0]:.1f} | {plain:.3f} / {task:.3f} | "
                    f"{diffs[case][-1][0]:+.1f} % | {plain_cpu:.3f} / {cpu:.3f} | "
                    f"{diffs[case][-1][1]:+.1f} % |",
                    flush=True,
                )
                shutil.rmtree(out, ignore_errors=True)
    mine.send(None)
    proc.join()
    for case, d in diffs.items():
        t, o = sorted(x[0] for x in d), sorted(x[1] for x in d)
        print(
            f"{case}: the bake's thread in a task vs in the plain process, median "
            f"{st.median(t):+.1f} % ({t[0]:+.1f} to {t[-1]:+.1f}); overhead of the batch by CPU "
            f"of all its processes, median {st.median(o):+.1f} % ({o[0]:+.1f} to {o[-1]:+.1f}; "
            "goal <= 10 %)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", type=int, default=12, help="maps of the tiny case (at most 12)")
    ap.add_argument("--real-maps", type=int, default=4, help="maps of the real case (at most 6)")
    ap.add_argument("--cases", default="tiny,real", help="comma-separated: tiny, real")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of loop, 1 and 2 workers")
    ap.add_argument("--no-background", action="store_true")
    ap.add_argument("--side-rounds", type=int, default=2, help="rounds side by side (0: none)")
    args = ap.parse_args()
    cases = [c for c in args.cases.split(",") if c]
    assert set(cases) <= set(CASES), cases
    tmp = Path(tempfile.mkdtemp(prefix="envshade-bench-batch-"))
    t_start = time.perf_counter()
    try:
        print(f"load average before: {os.getloadavg()[0]:.2f}  cpus: {os.cpu_count()}")
        if not args.no_background:
            background()
        maps = {
            c: make_maps(tmp / c, c, args.maps if c == "tiny" else args.real_maps) for c in cases
        }
        if args.side_rounds > 0:
            side_by_side(maps, tmp, args.side_rounds)
        rounds = rounds_of(maps, tmp, args.rounds)
        for c in cases if rounds else []:
            report(c, len(maps[c]), rounds)
        print(
            f"load average after: {os.getloadavg()[0]:.2f}; "
            f"bench took {time.perf_counter() - t_start:.0f} s"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
