"""Sweeps on Dask (cluster.py): rows computed on workers equal a serial run's to the bit, one scene's block runs on
one machine and says which, an interrupted run resumes, and a worker killed mid-run costs nothing but time."""

import json
import os
import signal
from pathlib import Path

import pytest

from sphere_tools import ours, sweep

TOOLS = Path(__file__).resolve().parents[1]
GRID = {
    "engines": ["simd"],
    "cullings": ["bounded"],
    "precisions": ["f32", "f64"],
    "steppings": ["floor", "naive"],
    "epsilons": [1e-3, 1e-4],
    "max_steps": None,
    "spps": [1],
}


def _scores(rows):
    return sorted(
        (
            r.config.scene,
            r.config.precision,
            r.config.stepping,
            r.config.epsilon,
            r.flip,
            r.psnr,
            r.iou_min,
            r.frac_gt1,
            r.steps,
            r.stalls,
            r.default,
        )
        for r in rows
    )


@pytest.fixture
def local_cluster():
    from distributed import Client, LocalCluster

    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TOOLS), os.environ.get("PYTHONPATH", "")) if p)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
    client = Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


def test_workers_compute_the_serial_rows_to_the_bit(sphere_bin, tmp_path):
    renderer = ours.Binary(sphere_bin)
    scenes = ["sphere", "plane"]
    serial = sweep.sweep(scenes, **GRID, reps=1, log=lambda _: None, renderer=renderer)
    parts = tmp_path / "s.parts.jsonl"
    lines = []
    parallel = sweep.sweep(scenes, **GRID, reps=1, log=lines.append, renderer=renderer, workers=2, parts=parts)
    assert _scores(parallel) == _scores(serial) and len(parallel) == 2 * 8
    assert all(r.machine and r.machine == parallel[0].machine for r in parallel)  # one machine here
    assert "cluster: 2 local worker processes" in lines
    # A rerun finds both blocks done and renders nothing.
    lines = []
    again = sweep.sweep(scenes, **GRID, reps=1, log=lines.append, renderer=renderer, workers=2, parts=parts)
    assert _scores(again) == _scores(serial)
    assert any("resuming: 2 of 2 scene blocks" in line for line in lines) and not any("cluster:" in x for x in lines)
    # Another grid is other work: nothing of it is taken from the file.
    other = dict(GRID, epsilons=[1e-2])
    lines = []
    sweep.sweep(["sphere"], **other, reps=1, log=lines.append, renderer=renderer, parts=parts)
    assert not any("resuming" in line for line in lines)


def test_a_worker_killed_mid_run_costs_nothing_but_time(sphere_bin, tmp_path, local_cluster):
    cluster, client = local_cluster
    renderer = ours.Binary(sphere_bin)
    scenes = ["sphere", "plane", "torus", "box"]
    pids = list(client.run(os.getpid).values())
    killed = []

    def log(line):
        if line.endswith(tuple(f"on {h}" for h in [ours.machine()["host"]])) and not killed:
            os.kill(pids[0], signal.SIGKILL)  # one block is done; the others are running or queued
            killed.append(pids[0])

    parts = tmp_path / "k.parts.jsonl"
    rows = sweep.sweep(
        scenes, **GRID, reps=3, log=log, renderer=renderer, scheduler=cluster.scheduler_address, parts=parts
    )
    assert killed and killed[0] not in client.run(os.getpid).values()  # gone (its nanny started another)
    assert sorted({r.config.scene for r in rows}) == sorted(scenes) and len(rows) == 4 * 8
    assert len({(r.config.scene, r.config.precision, r.config.stepping, r.config.epsilon) for r in rows}) == 32
    lines = [json.loads(line) for line in parts.read_text().splitlines()]
    assert sorted(p["scene"] for p in lines) == sorted(scenes)  # each block written once, whole
    serial = sweep.sweep(["torus"], **GRID, reps=1, log=lambda _: None, renderer=renderer)
    assert _scores([r for r in rows if r.config.scene == "torus"]) == _scores(serial)
